//! Where the tensile failure of the four PSA networks comes from: each sample's micro box
//! (the network of `cases/psa/adN-saos.toml`, formed at rest) in sustained planar extension
//! at the film's micro rate 0.0625 (pull speed 0.25 over length 2, tau_m = 2) to Hencky
//! strain 3, in a box turned by the Kraynik–Reinelt angle so that it extends without end.
//!
//! The paper's reading of r_c (the onset of network degradation, AD3 1.4 r0 < AD1 1.8 r0 <
//! AD4 2.4 r0) shows at this scale: AD3's network reaches its largest first normal stress
//! difference at the smallest strain and then loses most of what it carries beyond the
//! medium while over half its bonds break; AD1 and AD4 peak later and keep a sustained
//! level; AD2 carries no more than its medium (its few bonds break at once).

mod common;

use std::path::{Path, PathBuf};

/// Micro rate of the quick tensile films [1/time].
const RATE: f64 = 0.0625;
/// Hencky strain of the run.
const HENCKY: f64 = 3.0;
/// Micro medium viscosity (sdpd.eta of the PSA cases): its N1 is 4 eta RATE.
const ETA_MEDIUM: f64 = 5.0;

/// (Hencky strain, N1 = syy - sxx, broken-bond fraction) in bins of 0.1.
fn extension(sample: &str, out: &Path) -> Vec<(f64, f64, f64)> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let saos = std::fs::read_to_string(root.join(format!("cases/psa/{sample}-saos.toml"))).unwrap();
    // The SAOS case's network and medium, driven in extension instead.
    let start = saos.find("[saos]").expect("a [saos] table");
    let end = saos[start + 1..]
        .find("\n[")
        .map_or(saos.len(), |k| start + 2 + k);
    let text = format!(
        "{}{}\n[flow]\ngradient = [[-{RATE}, 0.0], [0.0, {RATE}]]\n[time]\nt_end = {}\n\
         [output]\nstress_every = 4\n",
        saos[..start].replace("scene = \"saos\"", "scene = \"shear\""),
        &saos[end..],
        HENCKY / RATE
    )
    .replace("replicas = 5", "replicas = 3")
    .replace(
        "[box]\ncells = [20, 20]\n",
        "[box]\ncells = [20, 20]\norientation = \"kraynik_reinelt\"\n",
    );
    assert!(text.contains("kraynik_reinelt") && text.contains("replicas = 3"));
    std::fs::create_dir_all(out).unwrap();
    let case = out.join("case-in.toml");
    std::fs::write(&case, text).unwrap();
    common::run_single_ok(&case, &out.join("run"), &[]);
    let csv = std::fs::read_to_string(out.join("run/stress.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (t, sxx, syy, b) = (
        col("time"),
        col("sxx"),
        col("syy"),
        col("broken_bond_fraction"),
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let bins = (HENCKY / 0.1).round() as usize;
    (0..bins)
        .filter_map(|k| {
            let sel: Vec<&Vec<f64>> = rows
                .iter()
                .filter(|r| ((r[t] * RATE) / 0.1).floor() as usize == k)
                .collect();
            let n1 = sel.iter().map(|r| r[syy] - r[sxx]).sum::<f64>() / sel.len() as f64;
            Some((0.1 * (k as f64 + 0.5), n1, sel.last()?[b]))
        })
        .collect()
}

/// What a sample's box does: the strain of its largest N1 (running mean over 3 bins), that
/// N1's excess over the medium, the excess left at Hencky 2.5-3 over it, and the bonds
/// broken at the end.
#[derive(Debug)]
struct Response {
    strain_at_peak: f64,
    peak_excess: f64,
    end_over_peak: f64,
    broken_at_end: f64,
    mean_n1: f64,
}

fn response(bins: &[(f64, f64, f64)]) -> Response {
    let medium = 4.0 * ETA_MEDIUM * RATE;
    let n = bins.len();
    let smooth: Vec<f64> = (0..n)
        .map(|k| {
            let w = &bins[k.saturating_sub(1)..(k + 2).min(n)];
            w.iter().map(|b| b.1).sum::<f64>() / w.len() as f64
        })
        .collect();
    let k = (0..n)
        .max_by(|&a, &b| smooth[a].total_cmp(&smooth[b]))
        .unwrap();
    let tail: Vec<f64> = bins.iter().filter(|b| b.0 > 2.5).map(|b| b.1).collect();
    let end = tail.iter().sum::<f64>() / tail.len() as f64;
    Response {
        strain_at_peak: bins[k].0,
        peak_excess: smooth[k] - medium,
        end_over_peak: (end - medium) / (smooth[k] - medium),
        broken_at_end: bins[n - 1].2,
        mean_n1: bins.iter().map(|b| b.1).sum::<f64>() / n as f64,
    }
}

#[test]
fn the_networks_fail_in_extension_in_the_order_of_their_r_c() {
    let tmp = std::env::temp_dir().join(format!("lhmm-net-ext-{}", std::process::id()));
    let samples = ["ad1", "ad2", "ad3", "ad4"];
    let runs: Vec<Vec<(f64, f64, f64)>> = std::thread::scope(|scope| {
        let handles: Vec<_> = samples
            .iter()
            .map(|s| {
                let out = tmp.join(s);
                scope.spawn(move || extension(s, &out))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let r: Vec<Response> = runs.iter().map(|b| response(b)).collect();
    for (s, x) in samples.iter().zip(&r) {
        eprintln!("{s}: {x:?}");
    }
    let [ad1, ad2, ad3, ad4] = [&r[0], &r[1], &r[2], &r[3]];
    // AD3 peaks first.
    for (s, o) in [("ad1", ad1), ("ad4", ad4)] {
        assert!(
            ad3.strain_at_peak < o.strain_at_peak,
            "AD3 peaks at {} not before {s} at {}",
            ad3.strain_at_peak,
            o.strain_at_peak
        );
    }
    // AD3 loses most of its network stress as over half its bonds break; AD1 and AD4 keep a
    // sustained level with few bonds broken.
    assert!(
        ad3.end_over_peak < 0.3 && ad3.broken_at_end > 0.5,
        "AD3: {ad3:?}"
    );
    for (s, o) in [("ad1", ad1), ("ad4", ad4)] {
        assert!(
            o.end_over_peak > 0.3 && o.broken_at_end < 0.2 && o.peak_excess > 2.0,
            "{s}: {o:?}"
        );
    }
    // AD2 is its medium: N1 = 4 eta RATE = 1.25 on average, every bond broken.
    let medium = 4.0 * ETA_MEDIUM * RATE;
    assert!(
        (ad2.mean_n1 / medium - 1.0).abs() < 0.2 && ad2.broken_at_end > 0.95,
        "AD2: {ad2:?} against the medium's {medium}"
    );
    std::fs::remove_dir_all(&tmp).ok();
}
