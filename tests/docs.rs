//! The committed study tables are what their scripts wrote, and the README quotes them.

mod common;

use std::path::Path;

fn read(path: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(path))
        .unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The table rows of a markdown file whose first cell is a `code` setting name.
fn settings(md: &str) -> Vec<Vec<String>> {
    md.lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| l.split('|').map(|c| c.trim().to_string()).collect())
        .collect()
}

#[test]
fn the_trade_table_has_a_reference_and_at_least_8_settings_and_the_readme_quotes_it() {
    let md = read("docs/tradeoff.md");
    let rows = settings(&md);
    assert_eq!(rows[0][1], "`reference`");
    // The reference and scripts/tradeoff's grid (box, interval, film, surrogate).
    assert!(rows.len() >= 9, "{} rows", rows.len());
    assert!(Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs/tradeoff-pareto.png")
        .exists());
    // Each recommendation names a setting of the table, and the README cites its figures.
    let readme = read("README.md");
    for line in md
        .lines()
        .filter(|l| l.starts_with("- screening") || l.starts_with("- publication"))
    {
        if line.ends_with("none of the settings qualifies.") {
            let kind = line.split(' ').nth(1).unwrap();
            assert!(
                readme.contains(&format!("for {kind} no setting qualifies")),
                "README does not say that no setting qualifies for {kind}"
            );
            continue;
        }
        let name = line.split('`').nth(1).expect("a setting in backquotes");
        let row = rows
            .iter()
            .find(|r| r[1] == format!("`{name}`"))
            .unwrap_or_else(|| panic!("{name} is not in the table"));
        let l2 = row[6].split(' ').next().unwrap();
        assert!(
            readme.contains(&format!("L2 {l2}%")),
            "README does not cite {name}'s L2 {l2}%"
        );
    }
}

/// A resolved-study row (docs/resolved-study.csv) by column name.
type Row = std::collections::BTreeMap<String, String>;

/// The margin of "HI over LO in `figure`" over the seeds of the resolved study: the higher
/// sample's lowest value minus the lower's highest (no failure counts as the final strain).
fn margin(rows: &[Row], figure: &str, hi: &str, lo: &str) -> f64 {
    let values = |s: &str| -> Vec<f64> {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| r["sample"].eq_ignore_ascii_case(s))
            .map(|r| {
                r[figure].parse().unwrap_or_else(|_| {
                    // No failure: the run's end, to 1e-9 (it ends within round-off of it).
                    let e: f64 = r["final_strain"].parse().unwrap();
                    (e * 1e9).round() / 1e9
                })
            })
            .collect();
        assert!(v.len() >= 3, "{s}: {} seeds, the spread needs 3", v.len());
        v
    };
    let h = values(hi).into_iter().fold(f64::INFINITY, f64::min);
    let l = values(lo).into_iter().fold(f64::NEG_INFINITY, f64::max);
    h - l
}

#[test]
fn the_resolved_study_table_is_its_csv_and_separates_the_samples_by_the_seed_spread() {
    let rows = common::csv_rows(&format!(
        "{}/docs/resolved-study.csv",
        env!("CARGO_MANIFEST_DIR")
    ));
    let md = read("docs/resolved-study.md");
    // Each ordering row of the table ("| text: figure HI a-b against LO c-d | margin |
    // yes/no |") says what the csv gives.
    let mut checked = Vec::new();
    for line in md.lines().filter(|l| l.contains(" against ")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let what: Vec<&str> = cells[1].rsplit(": ").next().unwrap().split(' ').collect();
        let (fig, hi, lo) = (what[0], what[1], what[4]);
        let m = margin(&rows, fig, hi, lo);
        let said: f64 = cells[2].parse().unwrap();
        assert!(
            (m - said).abs() <= 1e-3 * m.abs().max(1e-3),
            "{line}: margin {m}"
        );
        assert_eq!(cells[3], if m > 0.0 { "yes" } else { "no" }, "{line}");
        checked.push((fig.to_string(), hi.to_string(), lo.to_string(), m));
    }
    // What the README claims from it: the peaks in the SAOS order, AD1's plateau the most
    // sustained and AD2 the least, AD3's network the one that degrades, each separated by the
    // seed spread (positive margin).
    let claims = [
        ("peak_stress", "AD3", "AD1"),
        ("peak_stress", "AD1", "AD4"),
        ("peak_stress", "AD4", "AD2"),
        ("level_ratio", "AD1", "AD4"),
        ("level_ratio", "AD3", "AD2"),
        ("broken_at_end", "AD3", "AD1"),
        ("broken_at_end", "AD3", "AD4"),
    ];
    for (fig, hi, lo) in claims {
        let m = checked
            .iter()
            .find(|c| (c.0.as_str(), c.1.as_str(), c.2.as_str()) == (fig, hi, lo))
            .unwrap_or_else(|| panic!("no ordering {fig} {hi} > {lo} in the table"))
            .3;
        assert!(
            m > 0.0,
            "{fig}: {hi} over {lo} is not separated (margin {m})"
        );
    }
    // And nothing fails before strain 1.4: on the resolved film the networks soften. AD3's
    // failures are its network's, with over a fifth of its bonds broken on every seed; AD2 and
    // AD4 do not fail by 1.5 (README, "What failure is in this model").
    for r in &rows {
        let s = r["sample"].as_str();
        if s == "ad3" {
            let broken: f64 = r["broken_at_end"].parse().unwrap();
            assert!(broken > 0.2, "AD3 seed {}: {broken} broken", r["seed"]);
        }
        let Ok(f) = r["failure_strain"].parse::<f64>() else {
            continue;
        };
        assert!(f > 1.4 && s != "ad2" && s != "ad4", "{r:?}");
        assert!(s != "ad3" || r["failure_mode"] == "network", "{r:?}");
    }
    assert!(read("README.md").contains("docs/resolved-study.md"));
}
