//! The committed study tables are what their scripts wrote, and the README quotes them.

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
fn the_trade_table_has_a_reference_and_at_least_12_settings_and_the_readme_quotes_it() {
    let md = read("docs/tradeoff.md");
    let rows = settings(&md);
    assert_eq!(rows[0][1], "`reference`");
    assert!(rows.len() >= 13, "{} rows", rows.len());
    assert!(Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs/tradeoff-pareto.png")
        .exists());
    // Each recommendation names a setting of the table, and the README cites its figures.
    let readme = read("README.md");
    for line in md
        .lines()
        .filter(|l| l.starts_with("- screening") || l.starts_with("- publication"))
    {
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
