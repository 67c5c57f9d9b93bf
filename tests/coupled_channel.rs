//! The LHMM coupling on the start-up channel (issue 5): every fluid particle of the
//! macroscale carries its own micro model, driven by its velocity gradient every coupling
//! interval.
//!
//! - `oldroyd_b` micro models reproduce the Waters–King closed form of start-up Poiseuille
//!   flow of an Oldroyd-B fluid, overshoot included, within 2% of the steady maximum at two
//!   elasticity numbers;
//! - Hookean dumbbells (whose average is Oldroyd-B) agree with the `oldroyd_b` run within
//!   their statistical error;
//! - model `none` through the coupling path is the Newtonian channel;
//! - a dumbbell channel is bit-identical on 1, 2 and 3 ranks;
//! - a micro simulation failing on a worker rank stops the whole job (no rank left waiting),
//!   naming the rank, the macro particle, the time and the cause, and leaves no outputs.

mod common;

use lhmm::reference::waters_king::{centreline_peak, OldroydBPoiseuille};
use std::path::{Path, PathBuf};

/// Solvent and polymer viscosities (beta = 8/9 polymer), gap 1, rho 1, body force 0.8:
/// steady centre-line speed u_s = g H^2/(8 nu_0) = 0.1.
const ETA_S: f64 = 1.0 / 9.0;
const ETA_P: f64 = 8.0 / 9.0;
const G: f64 = 0.8;
const U_S: f64 = 0.1;

fn micro_oldroyd_b(lambda: f64) -> String {
    format!(
        "[micro]\nmodel = \"oldroyd_b\"\n[micro.oldroyd_b]\neta_p = {ETA_P}\nlambda = {lambda}\n"
    )
}

fn micro_dumbbells(lambda: f64) -> String {
    format!(
        "[micro]\nmodel = \"dumbbell\"\n[micro.dumbbell]\ncount = 200\neta_p = {ETA_P}\n\
         lambda = {lambda}\nspring = \"hookean\"\n"
    )
}

/// A coupled Poiseuille channel case (alpha = 1: the micro eta_p is the macro one).
fn case(micro: &str, ny: usize, c: f64, times: &[f64], t_coupling: f64) -> String {
    format!(
        "scene = \"channel\"\ndim = 2\nseed = 7\n[box]\ncells = [8, 8]\n[sdpd]\n\
         kernel = \"wendland_c2\"\neta = {ETA_S}\nc = {c}\n[channel]\nheight = 1.0\nny = {ny}\n\
         body_force = {G}\ntimes = {times:?}\n{micro}[coupling]\nt_coupling = {t_coupling}\n\
         alpha = 1.0\n"
    )
}

fn dir(tag: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("coupled-{}-{tag}", std::process::id()))
}

/// Run `text` on `ranks` ranks; the rows (time, y, vx, vx_exact) of profile.csv.
fn run(text: &str, ranks: usize, tag: &str) -> Vec<[f64; 4]> {
    let d = dir(tag);
    std::fs::create_dir_all(&d).unwrap();
    let file = d.join("case.in.toml");
    std::fs::write(&file, text).unwrap();
    common::mpirun_ok(ranks, &file, &d.join("out"), &[]);
    profile(&d.join("out/profile.csv"))
}

fn profile(path: &Path) -> Vec<[f64; 4]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}

/// Largest |vx - reference| over all rows, relative to the steady maximum.
fn max_error(rows: &[[f64; 4]], reference: impl Fn(&[f64; 4]) -> f64) -> f64 {
    rows.iter()
        .map(|r| (r[2] - reference(r)).abs() / U_S)
        .fold(0.0, f64::max)
}

#[test]
fn oldroyd_b_micro_models_follow_waters_king_at_two_elasticity_numbers() {
    // E = lambda nu_0/H^2 = lambda here. 32 layers and t_coupling = 0.001: at 16 layers the
    // E = 0.5 history is off by 3-4% (the error halves with the spacing), and the coupling's
    // first-order lag adds ~1% at t_coupling = 0.005.
    for (lambda, c, times) in [
        (0.1, 1.0, vec![0.05, 0.1, 0.2, 0.24, 0.3, 0.5, 1.0, 2.0]),
        (
            0.5,
            2.0,
            vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0],
        ),
    ] {
        let rows = run(
            &case(&micro_oldroyd_b(lambda), 32, c, &times, 0.001),
            1,
            &format!("wk{lambda}"),
        );
        let err = max_error(&rows, |r| r[3]);
        // The overshoot is there, in the series and in the run.
        let wk = OldroydBPoiseuille {
            height: 1.0,
            g: G,
            rho: 1.0,
            eta_s: ETA_S,
            eta_p: ETA_P,
            lambda,
        };
        let (t_peak, u_peak) = centreline_peak(&wk).expect("an overshoot");
        let run_peak = rows.iter().map(|r| r[2]).fold(0.0, f64::max);
        eprintln!(
            "E = {lambda}: max |vx - Waters-King| = {:.2}% of u_s; series peak {:.4} u_s at t = \
             {t_peak:.3}, largest sampled vx {:.4} u_s",
            100.0 * err,
            u_peak / U_S,
            run_peak / U_S
        );
        assert!(err < 0.02, "E = {lambda}: error {err}");
        assert!(run_peak > 1.1 * U_S, "no overshoot in the run: {run_peak}");
        // The reference column is the Waters–King series, not the Newtonian one.
        let newtonian_gap = rows
            .iter()
            .map(|r| {
                let nu = 1.0;
                (r[3] - lhmm::reference::newtonian::poiseuille_startup(r[1], r[0], 1.0, G, nu))
                    .abs()
            })
            .fold(0.0, f64::max);
        assert!(newtonian_gap > 0.1 * U_S, "{newtonian_gap}");
    }
}

#[test]
fn hookean_dumbbells_agree_with_oldroyd_b_within_their_noise() {
    // E = 0.5: a large viscoelastic signal (the overshoot doubles the speed) and a modest
    // modulus G = eta_p/lambda, whose dumbbell noise ~ G/sqrt(count) it is.
    let times = [0.2, 0.4, 0.6, 0.8, 1.0, 1.5];
    let ob = run(
        &case(&micro_oldroyd_b(0.5), 16, 2.0, &times, 0.005),
        1,
        "ob",
    );
    let db = |seed: u64| {
        let text = case(&micro_dumbbells(0.5), 16, 2.0, &times, 0.005)
            .replace("seed = 7", &format!("seed = {seed}"))
            .replace("count = 200", "count = 800");
        run(&text, 1, &format!("db{seed}"))
    };
    let (a, b) = (db(1), db(2));
    let rms = |f: &dyn Fn(usize) -> f64| {
        ((0..ob.len()).map(|k| f(k).powi(2)).sum::<f64>() / ob.len() as f64).sqrt()
    };
    // sigma of one run from two seeds; the mean of two has sigma/sqrt(2).
    let sigma = rms(&|k| a[k][2] - b[k][2]) / 2f64.sqrt();
    let off = rms(&|k| 0.5 * (a[k][2] + b[k][2]) - ob[k][2]);
    let elastic = rms(&|k| {
        ob[k][2] - lhmm::reference::newtonian::poiseuille_startup(ob[k][1], ob[k][0], 1.0, G, 1.0)
    });
    eprintln!(
        "dumbbells vs Oldroyd-B: rms offset {off:.3e}, noise of one run {sigma:.3e}, \
         viscoelastic signal {elastic:.3e}"
    );
    assert!(sigma > 0.0, "dumbbells are stochastic");
    assert!(
        off < 3.0 * sigma / 2f64.sqrt(),
        "offset {off} vs sigma {sigma}"
    );
    assert!(
        elastic > 10.0 * sigma,
        "the comparison must resolve the elasticity"
    );
}

#[test]
fn model_none_through_the_coupling_is_the_newtonian_channel() {
    let times = [0.05, 0.2, 1.5];
    let micro = "[micro]\nmodel = \"none\"\n";
    let coupled = run(
        &case(micro, 16, 1.0, &times, 0.01).replace(&format!("eta = {ETA_S}"), "eta = 1.0"),
        1,
        "none",
    );
    let plain = case("", 16, 1.0, &times, 0.01)
        .replace(&format!("eta = {ETA_S}"), "eta = 1.0")
        .replace("[coupling]\nt_coupling = 0.01\nalpha = 1.0\n", "");
    let plain = run(&plain, 1, "plain");
    assert_eq!(coupled.len(), plain.len());
    let diff = coupled
        .iter()
        .zip(&plain)
        .map(|(a, b)| (a[2] - b[2]).abs() / U_S)
        .fold(0.0, f64::max);
    let err = max_error(&coupled, |r| r[3]);
    eprintln!(
        "none: coupled vs plain {diff:.2e}, vs series {:.2}%",
        100.0 * err
    );
    // The coupled run also stops at every interval end, so the steps differ slightly.
    assert!(diff < 1e-3, "{diff}");
    assert!(err < 0.02, "{err}");
}

#[test]
fn dumbbell_channel_is_bit_identical_on_1_2_and_3_ranks() {
    let text = case(&micro_dumbbells(0.1), 8, 1.0, &[0.05, 0.1], 0.005)
        .replace("count = 200", "count = 20");
    let runs: Vec<Vec<u8>> = [1, 2, 3]
        .iter()
        .map(|&n| {
            run(&text, n, &format!("ranks{n}"));
            std::fs::read(dir(&format!("ranks{n}")).join("out/profile.csv")).unwrap()
        })
        .collect();
    assert_eq!(runs[0], runs[1], "1 vs 2 ranks");
    assert_eq!(runs[0], runs[2], "1 vs 3 ranks");
}

#[test]
fn a_failing_micro_simulation_on_a_worker_stops_the_job_and_names_it() {
    // Equal costs are placed round robin: macro particle 2 lives on rank 2, a worker-only
    // rank (one macro rank).
    let text = case(&micro_oldroyd_b(0.1), 8, 1.0, &[0.05, 0.1], 0.005)
        + "fail_particle = 2\nfail_time = 0.02\n";
    let d = dir("fail");
    std::fs::create_dir_all(&d).unwrap();
    let file = d.join("case.in.toml");
    std::fs::write(&file, text).unwrap();
    let (status, log) = mpirun_or_hang(3, &file, &d.join("out"), &["--set", "run.macro_ranks=1"]);
    assert!(!status.success(), "the job must fail\n{log}");
    for needle in ["rank 2", "macro particle 2", "t = 0.02", "injected failure"] {
        assert!(log.contains(needle), "`{needle}` missing from\n{log}");
    }
    for name in ["profile.csv", "summary.json"] {
        assert!(!d.join("out").join(name).exists(), "{name} left behind");
    }
}

/// Like `common::mpirun`, but a job that does not end within a generous limit is killed
/// and the test fails: the limit only tells a hang (a rank waiting for a stopped one) from
/// an exit, so the outcome does not depend on the machine's speed. Exit status and log.
fn mpirun_or_hang(
    ranks: usize,
    case: &Path,
    out: &Path,
    extra: &[&str],
) -> (std::process::ExitStatus, String) {
    use std::io::Read;
    let limit = std::time::Duration::from_secs(300);
    let _ = std::fs::remove_dir_all(out);
    let mut child = common::mpirun_command(ranks, case, out)
        .args(extra)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("could not start mpirun: run scripts/setup to install OpenMPI");
    // Drained on a thread, so a long log cannot block the job on a full pipe.
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut log = String::new();
        let _ = stderr.read_to_string(&mut log);
        log
    });
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("the job did not end within {limit:?}: a rank is waiting");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    (status, reader.join().unwrap_or_default())
}

/// Rows (strain, stress, estimate) of a tensile run's tables.
fn tensile_rows(out: &Path) -> Vec<[f64; 3]> {
    let read = |name: &str| -> Vec<Vec<f64>> {
        std::fs::read_to_string(out.join(name))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect()
    };
    let (t, d) = (read("tensile.csv"), read("tensile-diagnostics.csv"));
    t.iter().zip(&d).map(|(a, b)| [a[1], a[2], b[2]]).collect()
}

#[test]
fn coupled_tensile_film_with_fast_relaxing_polymer_is_newtonian_on_any_rank_count() {
    let case =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/validation/tensile-oldroyd-b.toml");
    let set = [
        "--set",
        "tensile.final_strain=0.3",
        "--set",
        "tensile.snapshot_strains=[0.3]",
    ];
    let one = dir("tensile1").join("out");
    common::mpirun_ok(1, &case, &one, &set);
    let rows = tensile_rows(&one);
    let worst = rows
        .iter()
        .filter(|r| r[0] >= 0.1 - 1e-9)
        .map(|r| (r[1] / r[2] - 1.0).abs())
        .fold(0.0, f64::max);
    eprintln!("coupled tensile: max |stress/estimate - 1| from strain 0.1: {worst:.3}");
    assert!(worst < 0.1, "{worst}");
    // Two ranks, one macro rank and the micro simulations spread over both: the same bits.
    let two = dir("tensile2").join("out");
    let mut set2 = set.to_vec();
    set2.extend(["--set", "run.macro_ranks=1"]);
    common::mpirun_ok(2, &case, &two, &set2);
    for name in ["tensile.csv", "fields-0000.h5", "fields.xdmf"] {
        assert_eq!(
            std::fs::read(one.join(name)).unwrap(),
            std::fs::read(two.join(name)).unwrap(),
            "{name} differs between 1 and 2 ranks"
        );
    }
}

#[test]
fn network_channel_with_shared_realizations_is_bit_identical_on_1_and_3_ranks() {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/validation/channel-network.toml");
    let mut tables = Vec::new();
    for ranks in [1, 3] {
        let out = dir(&format!("net{ranks}")).join("out");
        let log = common::mpirun_ok(ranks, &case, &out, &[]);
        assert!(log.contains("2 network realization(s) formed"), "{log}");
        tables.push(std::fs::read(out.join("profile.csv")).unwrap());
    }
    assert_eq!(tables[0], tables[1], "1 vs 3 ranks");
}

/// The Oldroyd-B channel of the Waters–King test with `coupling.scheme = semi_implicit` and
/// the extra coupling lines `extra`.
fn semi(lambda: f64, c: f64, t_coupling: f64, extra: &str) -> String {
    let times = [0.05, 0.1, 0.2, 0.24, 0.3, 0.5, 1.0, 2.0];
    case(&micro_oldroyd_b(lambda), 32, c, &times, t_coupling)
        + "scheme = \"semi_implicit\"\n"
        + extra
}

#[test]
fn semi_implicit_coupling_follows_waters_king_at_intervals_the_explicit_one_refuses() {
    // E = 0.1. The explicit scheme refuses 8x the Waters–King test's interval (0.001)...
    let text = case(
        &micro_oldroyd_b(0.1),
        32,
        1.0,
        &[0.05, 0.1, 0.2, 0.3, 0.5, 1.0, 2.0],
        0.008,
    );
    let d = dir("explicit-8x");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("case.in.toml"), &text).unwrap();
    let o = common::mpirun(1, &d.join("case.in.toml"), &d.join("out"), &[]);
    let log = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{log}");
    assert!(
        log.contains("coupling.t_coupling") && log.contains("semi_implicit"),
        "{log}"
    );
    // ... which the semi-implicit one runs: its Maxwell element is the micro model's linear
    // response (eta_p, lambda), so the micro remainder is what that element does not
    // describe and the interval does not enter (measured 0.785% at 1x to 32x; the rest is
    // the spatial error of 32 layers).
    let wk = |r: &[f64; 4]| r[3];
    let mut errs = Vec::new();
    for t_c in [0.004, 0.008, 0.032] {
        let rows = run(&semi(0.1, 1.0, t_c, ""), 1, &format!("semi-{t_c}"));
        errs.push(max_error(&rows, wk));
    }
    eprintln!("semi-implicit, exact element: errors {errs:?} at 4x, 8x, 32x");
    assert!(errs.iter().all(|&e| e < 0.02), "{errs:?}");
    assert!(
        (errs[2] - errs[0]).abs() < 0.001,
        "the interval enters: {errs:?}"
    );
    // An element three times too slow (lambda_micro = 0.3): the micro remainder then carries
    // the difference, held over the interval, so the error grows with it (measured 0.91%,
    // 1.57%, 6.9%) but the run stays stable at 32x.
    let mut mis = Vec::new();
    for t_c in [0.004, 0.008, 0.032] {
        let rows = run(
            &semi(0.1, 1.0, t_c, "lambda_micro = 0.3\n"),
            1,
            &format!("mis-{t_c}"),
        );
        mis.push(max_error(&rows, wk));
    }
    eprintln!("semi-implicit, lambda_micro = 3 lambda: errors {mis:?} at 4x, 8x, 32x");
    assert!(
        mis[0] < 0.02 && mis[0] < mis[1] && mis[1] < mis[2] && mis[2] < 0.1,
        "{mis:?}"
    );
}

#[test]
fn a_viscous_element_must_carry_at_least_half_the_polymer_viscosity() {
    // E = 0.01 at an interval of 20 lambda, the element in its viscous limit
    // (lambda_micro = 0) with a viscosity kappa alpha eta'_p (eta_p_micro = kappa eta_p,
    // alpha = 1): the held remainder is then an explicit (1 - kappa) eta_p against the
    // implicit kappa eta_p, and one interval maps a mode's velocity by (kappa - 1)/kappa
    // where the polymer relaxes within it: stable for kappa >= 1/2. Compared with kappa = 1
    // (no remainder but noise-free round-off).
    let times = [0.05, 0.1, 0.2, 0.3, 0.5, 1.0, 2.0];
    let text = |kappa: f64| {
        case(&micro_oldroyd_b(0.01), 32, 1.0, &times, 0.2)
            + &format!(
                "scheme = \"semi_implicit\"\nlambda_micro = 0.0\neta_p_micro = {}\n",
                kappa * ETA_P
            )
    };
    let reference = run(&text(1.0), 1, "kappa-1");
    let gap = |rows: &[[f64; 4]]| {
        rows.iter()
            .zip(&reference)
            .map(|(a, b)| (a[2] - b[2]).abs())
            .fold(0.0, f64::max)
            / U_S
    };
    let stable = gap(&run(&text(0.6), 1, "kappa-0.6"));
    let unstable = gap(&run(&text(0.3), 1, "kappa-0.3"));
    eprintln!("kappa 0.6: max gap {stable:.3} u_s; kappa 0.3: {unstable:.3} u_s");
    assert!(stable < 0.3, "kappa 0.6: {stable}");
    assert!(unstable > 1.0, "kappa 0.3 should grow: {unstable}");
}
