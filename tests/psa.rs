//! The PSA study at quick sizes (`cases/psa/`): the linear moduli of the four formulations
//! of the paper, AD1 (blank), AD2 (+CTA), AD3 (+AMA) and AD4 (+CTA+AMA), by SAOS of their
//! gel/sol networks. The paper's ordering at the top frequency, G'(AD3) > G'(AD1) >
//! G'(AD4) > G'(AD2), and AD2 liquid-like (G'' > G' at low frequency), each judged beyond
//! the standard errors of the realizations.

mod common;

use std::path::{Path, PathBuf};

/// (omega, G', G'', stderr G', stderr G'') rows of a `saos.csv`.
fn moduli(out: &Path) -> Vec<[f64; 5]> {
    let text = std::fs::read_to_string(out.join("saos.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let cols = [
        col("omega"),
        col("g_storage"),
        col("g_loss"),
        col("g_storage_err"),
        col("g_loss_err"),
    ];
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            cols.map(|c| v[c])
        })
        .collect()
}

#[test]
fn linear_moduli_of_ad1_to_ad4_are_ordered_as_measured() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let tmp = std::env::temp_dir().join(format!("lhmm-psa-{}", std::process::id()));
    let mut top = Vec::new();
    for s in ["ad1", "ad2", "ad3", "ad4"] {
        let out = tmp.join(s);
        let case = root.join(format!("cases/psa/{s}-saos.toml"));
        common::mpirun_ok(2, &case, &out, &[]);
        let m = moduli(&out);
        let last = *m.last().unwrap();
        eprintln!(
            "{s}: G'(omega = {}) = {:.3} +- {:.3}, G'' = {:.3}; lowest omega {}: G' {:.3}, G'' {:.3}",
            last[0], last[1], last[3], last[2], m[0][0], m[0][1], m[0][2]
        );
        top.push((s, last[1], last[3]));
        if s == "ad2" {
            assert!(
                m[0][2] - m[0][1] > 3.0 * (m[0][3] + m[0][4]),
                "AD2 liquid-like at omega {}: G'' {} vs G' {}",
                m[0][0],
                m[0][2],
                m[0][1]
            );
        }
    }
    let g = |s: &str| *top.iter().find(|t| t.0 == s).unwrap();
    for (hi, lo) in [("ad3", "ad1"), ("ad1", "ad4"), ("ad4", "ad2")] {
        let (a, b) = (g(hi), g(lo));
        assert!(
            a.1 - b.1 > 2.0 * (a.2 + b.2),
            "G'({hi}) = {} +- {} not above G'({lo}) = {} +- {}",
            a.1,
            a.2,
            b.1,
            b.2
        );
    }
}
