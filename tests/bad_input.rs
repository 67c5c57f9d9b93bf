//! Malformed and out-of-range input: the binary exits with code 2 (never 101 = panic,
//! never 0), names the offending key on stderr and does not panic.

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

const BIN: &str = env!("CARGO_BIN_EXE_lhmm-mpi");

const BASE: &str = r#"scene = "equilibrium"
dim = 2
[box]
cells = [8, 8]
[sdpd]
h = 3.0
[time]
steps = 10
dt = 0.01
"#;

/// Write `text` to a fresh temporary case file.
fn case_file(text: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("lhmm-bad-input-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("create temp dir");
    let path = dir.join(format!("case{n}.toml"));
    std::fs::write(&path, text).expect("write temp case");
    path
}

/// Run the binary (singleton MPI, no mpirun) with these arguments.
fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .current_dir(std::env::temp_dir())
        .output()
        .expect("run lhmm-mpi")
}

fn run_case(text: &str, extra: &[&str]) -> Output {
    let path = case_file(text);
    let path = path.to_str().expect("utf-8 temp path").to_string();
    let mut args = vec![path.as_str(), "--check"];
    args.extend_from_slice(extra);
    let out = run(&args);
    std::fs::remove_file(&path).ok();
    out
}

/// Assert exit code 2, no panic, and that stderr names every one of `needles`.
fn assert_rejected(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked"),
        "the program panicked:\n{stderr}"
    );
    assert_eq!(
        out.status.code(),
        Some(2),
        "expected exit code 2 (bad input); stderr:\n{stderr}"
    );
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "stderr does not mention `{needle}`:\n{stderr}"
        );
    }
}

/// The base case with `from` replaced by `to` (which must occur).
fn base_with(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "fixture: `{from}` not in base case");
    BASE.replacen(from, to, 1)
}

#[test]
fn valid_case_checks_ok() {
    let out = run_case(BASE, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
}

#[test]
fn keys_prints_the_reference() {
    let out = run(&["--keys"]);
    assert_eq!(out.status.code(), Some(0));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("| `sdpd.eta`"), "{stdout}");
    assert!(stdout.contains("| `box.cells`"), "{stdout}");
}

#[test]
fn help_and_version_exit_zero() {
    for flag in ["--help", "--version"] {
        let out = run(&[flag]);
        assert_eq!(out.status.code(), Some(0), "{flag}");
        assert!(!out.stdout.is_empty(), "{flag} printed nothing");
    }
}

#[test]
fn unknown_top_level_key() {
    let out = run_case(&format!("viscosity = 3\n{BASE}"), &[]);
    assert_rejected(&out, &["viscosity", "allowed top-level keys", "sdpd"]);
}

#[test]
fn unknown_nested_key() {
    let out = run_case(&base_with("h = 3.0", "h = 3.0\netaa = 2"), &[]);
    assert_rejected(&out, &["`sdpd.etaa`", "allowed keys in [sdpd]", "eta"]);
}

#[test]
fn negative_viscosity() {
    let out = run_case(&base_with("h = 3.0", "h = 3.0\neta = -1"), &[]);
    assert_rejected(&out, &["sdpd.eta", "-1", "> 0"]);
}

#[test]
fn zero_sound_speed() {
    let out = run_case(&base_with("h = 3.0", "h = 3.0\nc = 0"), &[]);
    assert_rejected(&out, &["sdpd.c", "> 0"]);
}

#[test]
fn box_thinner_than_two_cutoffs() {
    let out = run_case(&base_with("cells = [8, 8]", "cells = [8, 5]"), &[]);
    assert_rejected(&out, &["box.cells", "axis 1", "2 cutoffs"]);
}

#[test]
fn wrong_type() {
    let out = run_case(&base_with("h = 3.0", "h = 3.0\neta = \"big\""), &[]);
    assert_rejected(&out, &["sdpd.eta", "expected a number, found a string"]);
}

#[test]
fn missing_case_file() {
    let path = std::env::temp_dir().join("lhmm-no-such-dir/no-such-case.toml");
    let path = path.to_str().unwrap();
    let out = run(&[path, "--check"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    let code = out.status.code();
    assert!(
        code.is_some() && code != Some(0) && code != Some(101),
        "exit code {code:?}; stderr:\n{stderr}"
    );
    assert!(
        stderr.contains(path),
        "stderr does not name the path:\n{stderr}"
    );
}

#[test]
fn both_steps_and_t_end() {
    let out = run_case(&base_with("steps = 10", "steps = 10\nt_end = 1.0"), &[]);
    assert_rejected(&out, &["time.steps", "t_end", "not both"]);
}

#[test]
fn neither_steps_nor_t_end() {
    let out = run_case(&base_with("steps = 10\n", ""), &[]);
    assert_rejected(&out, &["time.steps", "t_end"]);
}

#[test]
fn zero_steps() {
    let out = run_case(&base_with("steps = 10", "steps = 0"), &[]);
    assert_rejected(&out, &["time.steps", ">= 1"]);
}

#[test]
fn dim_four() {
    let out = run_case(&base_with("dim = 2", "dim = 4"), &[]);
    assert_rejected(&out, &["`dim`", "4", "between 2 and 3"]);
}

#[test]
fn cells_with_wrong_length() {
    let out = run_case(&base_with("cells = [8, 8]", "cells = [8, 8, 8]"), &[]);
    assert_rejected(&out, &["box.cells", "dim = 2"]);
}

#[test]
fn negative_cell_count() {
    let out = run_case(&base_with("cells = [8, 8]", "cells = [8, -8]"), &[]);
    assert_rejected(&out, &["box.cells[1]", "non-negative integer"]);
}

#[test]
fn non_traceless_gradient() {
    let text = base_with("equilibrium", "shear") + "[flow]\ngradient = [[0.1, 0.1], [0.0, 0.0]]\n";
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["flow.gradient", "traceless", "volume preserved"]);
}

#[test]
fn gradient_of_wrong_shape() {
    let text = base_with("equilibrium", "shear")
        + "[[flow.segments]]\nduration = 1.0\ngradient = [[0.0, 0.1, 0.0], [0.0, 0.0, 0.0]]\n";
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["flow.segments[0].gradient", "2 x 2"]);
}

#[test]
fn two_flows_at_once() {
    let text = base_with("equilibrium", "shear")
        + "[flow]\nshear_rate = 0.1\ngradient = [[0, 1], [0, 0]]\n";
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["flow.gradient", "at most one"]);
}

#[test]
fn shear_without_flow() {
    let out = run_case(&base_with("equilibrium", "shear"), &[]);
    assert_rejected(&out, &["flow", "shear_rate"]);
}

#[test]
fn unknown_scene_name() {
    let out = run_case(&base_with("equilibrium", "tensile_test"), &[]);
    assert_rejected(&out, &["`scene`", "tensile_test", "equilibrium, shear"]);
}

#[test]
fn unknown_kernel_name() {
    let out = run_case(&base_with("h = 3.0", "h = 3.0\nkernel = \"gauss\""), &[]);
    assert_rejected(&out, &["sdpd.kernel", "gauss", "lucy, wendland_c2"]);
}

#[test]
fn missing_box_table() {
    let out = run_case(&base_with("[box]\ncells = [8, 8]\n", ""), &[]);
    assert_rejected(&out, &["box", "box.cells"]);
}

#[test]
fn too_many_replicas() {
    let out = run_case(&format!("{BASE}[run]\nreplicas = 20000\n"), &[]);
    assert_rejected(&out, &["run.replicas", "10000"]);
}

#[test]
fn t_average_from_after_end() {
    let out = run_case(
        &base_with("steps = 10", "steps = 10\nt_average_from = 5.0"),
        &[],
    );
    assert_rejected(&out, &["time.t_average_from", "run length"]);
}

#[test]
fn set_unknown_key_path() {
    let out = run_case(BASE, &["--set", "sdpd.etaa=2.5"]);
    assert_rejected(&out, &["sdpd.etaa", "allowed keys in [sdpd]"]);
}

#[test]
fn set_malformed_value() {
    let out = run_case(BASE, &["--set", "box.cells=[10,"]);
    assert_rejected(&out, &["box.cells", "malformed value"]);
}

#[test]
fn set_without_equals() {
    let out = run_case(BASE, &["--set", "sdpd.eta"]);
    assert_rejected(&out, &["sdpd.eta", "key.path=value"]);
}

#[test]
fn set_out_of_range_value() {
    let out = run_case(BASE, &["--set", "sdpd.eta=-2.5"]);
    assert_rejected(&out, &["sdpd.eta", "-2.5"]);
}

#[test]
fn set_overrides_are_applied() {
    let out = run_case(
        BASE,
        &[
            "--set",
            "sdpd.eta=2.5",
            "--set",
            "box.cells=[10,10]",
            "--set",
            "sdpd.kernel=wendland_c2",
            "--set",
            "scene=shear",
            "--set",
            "flow.shear_rate=0.1",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
}

#[test]
fn restart_is_rejected() {
    let path = case_file(BASE);
    let out = run(&[path.to_str().unwrap(), "--restart", "latest"]);
    assert_rejected(&out, &["restart from checkpoints is not implemented yet"]);
}

#[test]
fn invalid_toml_syntax() {
    let out = run_case(&base_with("h = 3.0", "h = 3.0\neta = = 2"), &[]);
    assert_rejected(&out, &["sdpd.eta", "TOML syntax error", "line 7"]);
}

#[test]
fn no_case_file_argument() {
    let out = run(&[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_rejected(&out, &["CASE.toml"]);
    assert!(stderr.contains("Usage"), "{stderr}");
}

#[test]
fn dt_above_stability_limit() {
    let out = run_case(&base_with("dt = 0.01", "dt = 10.0"), &[]);
    assert_rejected(&out, &["time.dt"]);
}
