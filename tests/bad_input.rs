//! Malformed and out-of-range input: the binary exits with code 2 (never 101 = panic,
//! never 0), names the offending key on stderr and does not panic.

mod common;

use std::path::{Path, PathBuf};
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
    assert_rejected(&out, &["--restart", "writes no checkpoints"]);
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

// ---------------------------------------------------------------------------------------
// Micro models, scenes `saos` and `form`.
// ---------------------------------------------------------------------------------------

/// A valid `saos` case (Oldroyd-B, explicit frequencies, no run length).
const SAOS: &str = r#"scene = "saos"
dim = 2
[box]
cells = [8, 8]
[time]
dt = 0.01
[micro]
model = "oldroyd_b"
[micro.oldroyd_b]
eta_p = 1.0
lambda = 1.0
[saos]
omegas = [0.1, 1.0]
"#;

/// A valid `form` case (box 8 wide: r_c x r0 = 1.5 < 4).
const FORM: &str = r#"scene = "form"
dim = 2
[box]
cells = [8, 8]
[micro]
model = "network"
[micro.network]
phi_gel = 0.5
c_d = 4
k_s = 10.0
r_c = 1.5
"#;

fn with(base: &str, from: &str, to: &str) -> String {
    assert!(base.contains(from), "fixture: `{from}` not in base case");
    base.replacen(from, to, 1)
}

#[test]
fn valid_saos_case_checks_ok() {
    let out = run_case(SAOS, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
}

#[test]
fn valid_form_case_checks_ok() {
    let out = run_case(FORM, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
}

#[test]
fn valid_shear_with_micro_checks_ok() {
    let text = base_with("equilibrium", "shear")
        + "[flow]\nshear_rate = 0.1\n[micro]\nmodel = \"oldroyd_b\"\n\
           [micro.oldroyd_b]\neta_p = 1.0\nlambda = 1.0\n";
    let out = run_case(&text, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
}

#[test]
fn unknown_key_in_micro_network() {
    let out = run_case(&with(FORM, "r_c = 1.5", "r_c = 1.5\nrc = 1.5"), &[]);
    assert_rejected(
        &out,
        &[
            "`micro.network.rc`",
            "allowed keys in [micro.network]",
            "r_c",
        ],
    );
}

#[test]
fn network_r_c_not_above_one() {
    let out = run_case(&with(FORM, "r_c = 1.5", "r_c = 1.0"), &[]);
    assert_rejected(&out, &["micro.network.r_c", "must be > 1", "got 1"]);
}

#[test]
fn network_bond_longer_than_half_the_box() {
    let out = run_case(&with(FORM, "r_c = 1.5", "r_c = 1.5\nr0 = 3.0"), &[]);
    assert_rejected(
        &out,
        &["micro.network.r_c", "4.5", "half the smallest box width"],
    );
}

#[test]
fn network_phi_gel_above_one() {
    let out = run_case(&with(FORM, "phi_gel = 0.5", "phi_gel = 1.5"), &[]);
    assert_rejected(&out, &["micro.network.phi_gel", "1.5", "[0, 1]"]);
}

#[test]
fn network_zero_crosslinking_degree() {
    let out = run_case(&with(FORM, "c_d = 4", "c_d = 0"), &[]);
    assert_rejected(&out, &["micro.network.c_d", "between 1 and 12", "got 0"]);
}

#[test]
fn network_capture_beyond_breaking_length() {
    let out = run_case(&with(FORM, "r_c = 1.5", "r_c = 1.5\ncapture = 2.0"), &[]);
    assert_rejected(
        &out,
        &["micro.network.capture", "r_c x r0 = 1.5", "born broken"],
    );
}

#[test]
fn network_target_bonds_above_c_d() {
    let text = with(FORM, "c_d = 4", "c_d = 4\ntarget_bonds_per_gel = 5.0");
    let out = run_case(&text, &[]);
    assert_rejected(
        &out,
        &[
            "micro.network.target_bonds_per_gel",
            "<= micro.network.c_d = 4",
            "5",
        ],
    );
}

#[test]
fn network_r_c_set_on_the_command_line() {
    let out = run_case(FORM, &["--set", "micro.network.r_c=0.5"]);
    assert_rejected(&out, &["micro.network.r_c", "0.5", "must be > 1"]);
}

#[test]
fn saos_without_frequencies() {
    let out = run_case(&with(SAOS, "omegas = [0.1, 1.0]\n", ""), &[]);
    assert_rejected(&out, &["saos.omegas", "no frequencies", "saos.omega_min"]);
}

#[test]
fn saos_omega_max_below_omega_min() {
    let text = with(
        SAOS,
        "omegas = [0.1, 1.0]",
        "omega_min = 1.0\nomega_max = 0.5\nn_omega = 4",
    );
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["saos.omega_max", "saos.omega_min = 1", "0.5"]);
}

#[test]
fn saos_incomplete_log_range() {
    let text = with(
        SAOS,
        "omegas = [0.1, 1.0]",
        "omega_min = 1.0\nomega_max = 10.0",
    );
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["saos.n_omega", "missing"]);
}

#[test]
fn saos_list_and_range_together() {
    let text = with(
        SAOS,
        "omegas = [0.1, 1.0]",
        "omegas = [0.1, 1.0]\nomega_min = 1.0",
    );
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["saos.omegas", "not both", "saos.omega_min"]);
}

#[test]
fn saos_negative_frequency() {
    let out = run_case(&with(SAOS, "[0.1, 1.0]", "[0.1, -1.0]"), &[]);
    assert_rejected(&out, &["saos.omegas[1]", "-1", "> 0"]);
}

#[test]
fn saos_amplitude_too_large() {
    let text = with(
        SAOS,
        "omegas = [0.1, 1.0]",
        "omegas = [0.1, 1.0]\ngamma0 = 20",
    );
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["saos.gamma0", "20", "(0, 10]"]);
}

#[test]
fn saos_too_few_spans_per_cycle() {
    let text = with(
        SAOS,
        "omegas = [0.1, 1.0]",
        "omegas = [0.1, 1.0]\nspans_per_cycle = 4",
    );
    let out = run_case(&text, &[]);
    assert_rejected(
        &out,
        &["saos.spans_per_cycle", "between 8 and 1000000", "got 4"],
    );
}

#[test]
fn unknown_model_name() {
    let out = run_case(
        &with(SAOS, "model = \"oldroyd_b\"", "model = \"elastic\""),
        &[],
    );
    assert_rejected(
        &out,
        &[
            "micro.model",
            "elastic",
            "none, oldroyd_b, dumbbell, network",
        ],
    );
}

#[test]
fn sub_table_for_unselected_model() {
    let text = format!("{FORM}[micro.dumbbell]\neta_p = 1.0\nlambda = 1.0\n");
    let out = run_case(&text, &[]);
    assert_rejected(
        &out,
        &["`micro.dumbbell` is given but micro.model is `network`"],
    );
}

#[test]
fn selected_model_without_its_table() {
    let text = with(SAOS, "[micro.oldroyd_b]\neta_p = 1.0\nlambda = 1.0\n", "");
    let out = run_case(&text, &[]);
    assert_rejected(
        &out,
        &["micro.oldroyd_b", "needs a [micro.oldroyd_b] table"],
    );
}

#[test]
fn fene_dumbbell_with_tiny_extensibility() {
    let text = with(
        SAOS,
        "model = \"oldroyd_b\"\n[micro.oldroyd_b]",
        "model = \"dumbbell\"\n[micro.dumbbell]\nspring = \"fene\"\nb = 2.0",
    );
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["micro.dumbbell.b", "> D + 2", "fene"]);
    // Between the old check's 3 and the model's D + 2 (= 4 here) it used to pass --check
    // and fail when the model was built.
    let out = run_case(&text.replace("b = 2.0", "b = 3.5"), &[]);
    assert_rejected(&out, &["micro.dumbbell.b", "> D + 2 = 4", "got 3.5"]);
}

#[test]
fn dumbbell_dt_not_below_half_lambda() {
    let text = with(
        SAOS,
        "model = \"oldroyd_b\"\n[micro.oldroyd_b]",
        "model = \"dumbbell\"\n[micro.dumbbell]\ndt = 0.5",
    );
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["micro.dumbbell.dt", "lambda/2 = 0.5"]);
}

#[test]
fn scene_saos_without_micro() {
    let text = with(
        SAOS,
        "[micro]\nmodel = \"oldroyd_b\"\n[micro.oldroyd_b]\neta_p = 1.0\nlambda = 1.0\n",
        "",
    );
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["`micro`", "scene `saos` needs a [micro] table"]);
}

#[test]
fn scene_saos_without_saos_table() {
    let text = with(SAOS, "[saos]\nomegas = [0.1, 1.0]\n", "");
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["`saos`", "needs a [saos] table"]);
}

#[test]
fn steps_given_for_scene_saos() {
    let out = run_case(&with(SAOS, "dt = 0.01", "dt = 0.01\nsteps = 100"), &[]);
    assert_rejected(
        &out,
        &[
            "time.steps",
            "scene `saos` takes its run length from [saos]",
        ],
    );
}

#[test]
fn t_end_given_for_scene_form() {
    let text = format!("{FORM}[time]\nt_end = 10.0\n");
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["time.t_end", "formation times"]);
}

#[test]
fn saos_table_for_another_scene() {
    let text =
        base_with("equilibrium", "shear") + "[flow]\nshear_rate = 0.1\n[saos]\nomegas = [1.0]\n";
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["`saos`", "scene is `shear`"]);
}

#[test]
fn scene_form_with_another_model() {
    let text = with(SAOS, "scene = \"saos\"", "scene = \"form\"")
        .replace("[saos]\nomegas = [0.1, 1.0]\n", "");
    let out = run_case(&text, &[]);
    assert_rejected(
        &out,
        &["micro.model", "micro.model = \"network\"", "oldroyd_b"],
    );
}

const CHANNEL: &str = r#"scene = "channel"
dim = 2
[box]
cells = [8, 8]
[channel]
wall_speed = 0.1
times = [0.1, 0.5]
"#;

#[test]
fn channel_scene_checks_ok() {
    let out = run_case(CHANNEL, &[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn channel_without_its_table() {
    let text = CHANNEL.split("[channel]").next().unwrap();
    assert_rejected(&run_case(text, &[]), &["channel"]);
}

#[test]
fn channel_times_must_increase() {
    let out = run_case(&CHANNEL.replace("[0.1, 0.5]", "[0.5, 0.1]"), &[]);
    assert_rejected(&out, &["channel.times[1]", "increase"]);
}

#[test]
fn channel_needs_a_drive() {
    let out = run_case(
        &CHANNEL.replace("wall_speed = 0.1", "wall_speed = 0.0"),
        &[],
    );
    assert_rejected(&out, &["channel.wall_speed", "body_force"]);
}

#[test]
fn channel_table_for_another_scene() {
    let text =
        CHANNEL.replace("scene = \"channel\"", "scene = \"equilibrium\"") + "[time]\nsteps = 5\n";
    assert_rejected(
        &run_case(&text, &[]),
        &["channel", "only for scene `channel`"],
    );
}

#[test]
fn channel_with_too_few_layers_and_a_run_length() {
    assert_rejected(
        &run_case(&(CHANNEL.to_string() + "ny = 2\n"), &[]),
        &["channel.ny"],
    );
    let with_steps = CHANNEL.replace("[channel]", "[time]\nsteps = 10\n[channel]");
    assert_rejected(
        &run_case(&with_steps, &[]),
        &["time.steps", "channel.times"],
    );
}

const TENSILE: &str = r#"scene = "tensile"
dim = 2
[box]
cells = [8, 8]
[sdpd]
eta = 0.1
c = 10.0
[tensile]
pull_speed = 0.25
eta_p = 0.9
friction_share = 1.0
"#;

#[test]
fn tensile_scene_checks_ok() {
    let out = run_case(TENSILE, &[]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("Mach") && stdout.contains("case OK"),
        "{stdout}"
    );
}

#[test]
fn tensile_film_thinner_than_a_kernel_radius() {
    let out = run_case(&(TENSILE.to_string() + "nx = 2\n"), &[]);
    assert_rejected(&out, &["tensile.nx", "thinner than one kernel radius"]);
}

#[test]
fn tensile_walls_thinner_than_the_cutoff() {
    let out = run_case(&(TENSILE.to_string() + "wall_layers = 2\n"), &[]);
    assert_rejected(&out, &["tensile.wall_layers", "thinner than the cutoff"]);
}

#[test]
fn tensile_pull_speed_above_the_sound_speed_limit() {
    let out = run_case(
        &TENSILE.replace("pull_speed = 0.25", "pull_speed = 2.0"),
        &[],
    );
    assert_rejected(
        &out,
        &["tensile.pull_speed", "Mach number", "0.2", "(0, 0.1]"],
    );
}

#[test]
fn tensile_final_strain_and_snapshots_out_of_range() {
    let out = run_case(&(TENSILE.to_string() + "final_strain = 0.0\n"), &[]);
    assert_rejected(&out, &["tensile.final_strain"]);
    let out = run_case(
        &(TENSILE.to_string() + "snapshot_strains = [0.5, 30.0]\n"),
        &[],
    );
    assert_rejected(&out, &["tensile.snapshot_strains[1]", "[0, 20]"]);
    let out = run_case(
        &(TENSILE.to_string() + "snapshot_strains = [1.0, 0.5]\n"),
        &[],
    );
    assert_rejected(&out, &["tensile.snapshot_strains[1]", "increase"]);
}

#[test]
fn tensile_unknown_remedy_and_other_bad_keys() {
    let out = run_case(&(TENSILE.to_string() + "remedy = \"magic\"\n"), &[]);
    assert_rejected(&out, &["tensile.remedy", "magic"]);
    let out = run_case(&(TENSILE.to_string() + "epsilon = -1.0\n"), &[]);
    assert_rejected(&out, &["tensile.epsilon"]);
    let out = run_case(&(TENSILE.to_string() + "length = 0.2\n"), &[]);
    assert_rejected(&out, &["tensile.length"]);
    let out = run_case(&(TENSILE.to_string() + "min_distance = 1.5\n"), &[]);
    assert_rejected(&out, &["tensile.min_distance"]);
    let out = run_case(
        &TENSILE.replace("[tensile]", "[time]\ndt = 0.001\n[tensile]"),
        &[],
    );
    assert_rejected(&out, &["time.dt", "dt_factor"]);
}

#[test]
fn tensile_without_its_table_or_with_another_scene() {
    let text = TENSILE.split("[tensile]").next().unwrap();
    assert_rejected(&run_case(text, &[]), &["tensile", "pull_speed"]);
    let text =
        TENSILE.replace("scene = \"tensile\"", "scene = \"equilibrium\"") + "[time]\nsteps = 5\n";
    assert_rejected(
        &run_case(&text, &[]),
        &["tensile", "only for scene `tensile`"],
    );
}

/// A coupled Oldroyd-B channel (beta = 8/9 of the viscosity in the polymer).
const COUPLED: &str = r#"scene = "channel"
dim = 2
[box]
cells = [8, 8]
[sdpd]
eta = 0.1111111111111111
[channel]
body_force = 0.8
times = [0.1, 0.5]
[micro]
model = "oldroyd_b"
[micro.oldroyd_b]
eta_p = 0.8888888888888888
lambda = 0.1
[coupling]
t_coupling = 0.005
"#;

#[test]
fn coupled_channel_checks_ok_and_prints_the_scaling() {
    let out = run_case(&(COUPLED.to_string() + "beta = 0.8888888888888888\n"), &[]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for needle in [
        "alpha, beta, tau_m",
        "1.0000, 0.8889, 1",
        "Weissenberg",
        "cost estimate",
    ] {
        assert!(stdout.contains(needle), "`{needle}` missing:\n{stdout}");
    }
}

#[test]
fn coupling_needs_exactly_one_of_alpha_and_beta() {
    assert_rejected(&run_case(COUPLED, &[]), &["coupling.alpha", "exactly one"]);
    let both = COUPLED.to_string() + "alpha = 1.0\nbeta = 0.5\n";
    assert_rejected(&run_case(&both, &[]), &["coupling.alpha", "exactly one"]);
    let beta = COUPLED.to_string() + "beta = 1.5\n";
    assert_rejected(&run_case(&beta, &[]), &["coupling.beta", "(0, 1)"]);
}

#[test]
fn a_micro_model_on_a_macroscale_needs_the_coupling_table() {
    let text = COUPLED.split("[coupling]").next().unwrap();
    assert_rejected(&run_case(text, &[]), &["coupling", "coupling.t_coupling"]);
    // And [coupling] without a micro model is refused too.
    let plain = CHANNEL.to_string() + "[coupling]\nt_coupling = 0.01\nalpha = 1.0\n";
    assert_rejected(&run_case(&plain, &[]), &["coupling", "[micro]"]);
}

#[test]
fn an_unstably_long_coupling_interval_is_refused_with_the_largest_stable_one() {
    let text = COUPLED.replace("t_coupling = 0.005", "t_coupling = 0.05") + "alpha = 1.0\n";
    let text = text.replace("lambda = 0.1", "lambda = 0.001");
    assert_rejected(
        &run_case(&text, &[]),
        &["coupling.t_coupling", "use t_coupling <="],
    );
}

#[test]
fn beta_with_a_network_needs_its_measured_viscosity() {
    let text = COUPLED
        .replace("model = \"oldroyd_b\"", "model = \"network\"")
        .replace(
            "[micro.oldroyd_b]\neta_p = 0.8888888888888888\nlambda = 0.1\n",
            "[micro.network]\nphi_gel = 0.5\nc_d = 3\nk_s = 10.0\nr_c = 1.5\n",
        )
        + "beta = 0.5\n";
    assert_rejected(&run_case(&text, &[]), &["coupling.eta_p_micro", "shear"]);
}

#[test]
fn the_semi_implicit_coupling_needs_eta_p_and_owns_lambda_micro() {
    let network = COUPLED
        .replace("model = \"oldroyd_b\"", "model = \"network\"")
        .replace(
            "[micro.oldroyd_b]\neta_p = 0.8888888888888888\nlambda = 0.1\n",
            "[micro.network]\nphi_gel = 0.5\nc_d = 3\nk_s = 10.0\nr_c = 1.5\n",
        )
        + "alpha = 1.0\nscheme = \"semi_implicit\"\n";
    assert_rejected(
        &run_case(&network, &[]),
        &["coupling.scheme", "coupling.eta_p_micro"],
    );
    let explicit = COUPLED.to_string() + "alpha = 1.0\nlambda_micro = 0.1\n";
    assert_rejected(
        &run_case(&explicit, &[]),
        &["coupling.lambda_micro", "semi_implicit"],
    );
    // The interval the explicit scheme refuses (above) is allowed.
    let long = COUPLED.replace("t_coupling = 0.005", "t_coupling = 0.05")
        + "alpha = 1.0\nscheme = \"semi_implicit\"\n";
    let out = run_case(&long.replace("lambda = 0.1", "lambda = 0.001"), &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_constant_polymer_viscosity_and_a_micro_model_exclude_each_other() {
    let text = TENSILE.to_string()
        + "[micro]\nmodel = \"oldroyd_b\"\n[micro.oldroyd_b]\neta_p = 0.9\nlambda = 0.01\n\
           [coupling]\nt_coupling = 0.001\nalpha = 1.0\n";
    assert_rejected(&run_case(&text, &[]), &["tensile.eta_p", "[micro]"]);
}

#[test]
fn macro_ranks_must_be_positive() {
    let text = CHANNEL.to_string() + "[run]\nmacro_ranks = 0\n";
    assert_rejected(&run_case(&text, &[]), &["run.macro_ranks"]);
}

#[test]
fn tau_m_comes_from_the_two_rates_or_is_given_not_both() {
    let ok = COUPLED.to_string() + "alpha = 1.0\ngamma_dot_max = 2.0\nmicro_gamma_dot_max = 0.5\n";
    let out = run_case(&ok, &[]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("1.0000, 0.8889, 4"),
        "tau_m = 2/0.5 = 4:\n{stdout}"
    );
    let both = ok.clone() + "tau_m = 2.0\n";
    assert_rejected(&run_case(&both, &[]), &["coupling.tau_m", "not both"]);
    let one = COUPLED.to_string() + "alpha = 1.0\ngamma_dot_max = 2.0\n";
    assert_rejected(
        &run_case(&one, &[]),
        &["coupling.gamma_dot_max", "both rates"],
    );
}

#[test]
fn unknown_field_output_format() {
    let text = TENSILE.to_string() + "[output]\nfields = \"hdf5\"\n";
    assert_rejected(
        &run_case(&text, &[]),
        &["output.fields", "hdf5", "xdmf, vtk, both"],
    );
    let out = run_case(TENSILE, &["--set", "output.fields=vtk2"]);
    assert_rejected(&out, &["output.fields", "xdmf, vtk, both"]);
    let out = run_case(TENSILE, &["--set", "output.fields=both"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn micro_boxes_need_a_coupled_network_an_interval_and_fluid_ids() {
    // Not a coupled network scene.
    let text = TENSILE.to_string() + "[output]\nmicro_boxes = [0]\nmicro_box_every = 0.1\n";
    assert_rejected(&run_case(&text, &[]), &["output.micro_boxes", "network"]);
    let net = common::NETWORK_FILM;
    // No interval, or a non-positive one.
    let text = net.replace("micro_box_every = 0.1\n", "");
    assert_rejected(
        &run_case(&text, &[]),
        &["output.micro_box_every", "required"],
    );
    let text = net.replace("micro_box_every = 0.1", "micro_box_every = 0.0");
    assert_rejected(&run_case(&text, &[]), &["output.micro_box_every"]);
    // Listed twice.
    let text = net.replace("micro_boxes = [0]", "micro_boxes = [0, 0]");
    assert_rejected(&run_case(&text, &[]), &["output.micro_boxes[1]", "twice"]);
    // 32 fluid particles (ids 0..31), then the walls: 32 is a wall particle, 1000 nothing.
    for id in ["32", "1000"] {
        let out = run_case(net, &["--set", &format!("output.micro_boxes=[3, {id}]")]);
        assert_rejected(
            &out,
            &[
                "output.micro_boxes[1]",
                "not a macro fluid particle",
                "0 to 31",
            ],
        );
    }
    let out = run_case(net, &["--set", "output.micro_boxes=[31]"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

// ---------------------------------------------------------------------------------------
// Scene `calibrate`.
// ---------------------------------------------------------------------------------------

/// A valid `calibrate` case; its measured file `measured-ok.csv` lies beside the case files
/// (relative paths are taken from the case file's directory).
const CALIBRATE: &str = r#"scene = "calibrate"
dim = 2
[box]
cells = [8, 8]
[micro]
model = "network"
[micro.network]
phi_gel = 0.69
c_d = 3
k_s = 50.0
r_c = 1.5
[saos]
omegas = [1.0, 10.0]
[calibrate]
measured = "measured-ok.csv"
k_s = [25.0, 50.0]
c_d = [2, 3]
"#;

/// Write `text` beside the case files under `name`.
fn beside_cases(name: &str, text: &str) {
    let dir = case_file("").parent().unwrap().to_path_buf();
    std::fs::write(dir.join(name), text).unwrap();
}

fn calibrate_case() -> &'static str {
    beside_cases(
        "measured-ok.csv",
        "# comment\nomega,g_storage,g_loss\n0.1,1.0,2.0\n1.0,2.0,3.0\n",
    );
    CALIBRATE
}

#[test]
fn valid_calibrate_case_checks_ok_and_prints_the_plan() {
    let out = run_case(calibrate_case(), &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr:\n{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    for needle in ["sweep points", "4", "tasks", "cost estimate", "omega_scale"] {
        assert!(stdout.contains(needle), "plan lacks `{needle}`:\n{stdout}");
    }
}

#[test]
fn calibrate_missing_measured_file() {
    let text = with(calibrate_case(), "measured-ok.csv", "no-such-file.csv");
    assert_rejected(
        &run_case(&text, &[]),
        &["calibrate.measured", "no-such-file.csv", "cannot read"],
    );
}

#[test]
fn calibrate_measured_file_without_the_columns() {
    beside_cases(
        "measured-bad.csv",
        "freq,gp,gpp\n0.1,1.0,2.0\n1.0,2.0,3.0\n",
    );
    let text = with(calibrate_case(), "measured-ok.csv", "measured-bad.csv");
    assert_rejected(
        &run_case(&text, &[]),
        &["calibrate.measured", "no column `omega`", "g_storage"],
    );
    // The columns are there but a value is not positive.
    beside_cases(
        "measured-neg.csv",
        "omega,g_storage,g_loss\n0.1,-1.0,2.0\n1.0,2.0,3.0\n",
    );
    let text = with(calibrate_case(), "measured-ok.csv", "measured-neg.csv");
    assert_rejected(
        &run_case(&text, &[]),
        &["calibrate.measured", "line 2", "> 0"],
    );
}

#[test]
fn calibrate_frequencies_outside_the_measured_range() {
    let out = run_case(calibrate_case(), &["--set", "calibrate.omega_scale=100.0"]);
    assert_rejected(
        &out,
        &[
            "calibrate.omega_scale",
            "at most 1 of the 2 measured points",
            "widen",
        ],
    );
    // A window too narrow for two measured points, whatever the time mapping.
    let text = with(
        calibrate_case(),
        "omegas = [1.0, 10.0]",
        "omegas = [1.0, 2.0]",
    );
    assert_rejected(
        &run_case(&text, &[]),
        &["saos.omega_max", "at most 1 of the 2 measured points"],
    );
}

#[test]
fn calibrate_bad_phi_gel_eta_and_sweep_from() {
    let text = format!("{}phi_gel = [0.5, 1.5]\n", calibrate_case());
    assert_rejected(
        &run_case(&text, &[]),
        &["calibrate.phi_gel[1]", "(0, 1]", "1.5"],
    );
    let text = format!("{}eta = [1.0, 1.0]\n", calibrate_case());
    assert_rejected(&run_case(&text, &[]), &["calibrate.eta[1]", "twice"]);
    let text = format!("{}eta = [-1.0]\n", calibrate_case());
    assert_rejected(&run_case(&text, &[]), &["calibrate.eta[0]", "> 0"]);
    beside_cases("not-realizations.csv", "omega,g_storage,g_loss\n1,2,3\n");
    let text = format!(
        "{}sweep_from = \"not-realizations.csv\"\n",
        calibrate_case()
    );
    assert_rejected(
        &run_case(&text, &[]),
        &["calibrate.sweep_from", "not a calibration-realizations.csv"],
    );
}

#[test]
fn calibrate_negative_k_s() {
    let text = with(
        calibrate_case(),
        "k_s = [25.0, 50.0]",
        "k_s = [25.0, -50.0]",
    );
    assert_rejected(&run_case(&text, &[]), &["calibrate.k_s[1]", "> 0", "-50"]);
}

#[test]
fn calibrate_zero_c_d() {
    let text = with(calibrate_case(), "c_d = [2, 3]", "c_d = [0, 3]");
    assert_rejected(
        &run_case(&text, &[]),
        &["calibrate.c_d[0]", "between 1 and 12", "got 0"],
    );
}

#[test]
fn calibrate_empty_sweep() {
    let text = with(calibrate_case(), "k_s = [25.0, 50.0]", "k_s = []");
    assert_rejected(&run_case(&text, &[]), &["calibrate.k_s", "sweep is empty"]);
    let text = with(calibrate_case(), "c_d = [2, 3]", "c_d = []");
    assert_rejected(&run_case(&text, &[]), &["calibrate.c_d", "sweep is empty"]);
    // One K_s cannot give the exponent a.
    let text = with(calibrate_case(), "k_s = [25.0, 50.0]", "k_s = [25.0]");
    assert_rejected(
        &run_case(&text, &[]),
        &["calibrate.k_s", "at least 2 distinct K_s"],
    );
}

#[test]
fn calibrate_needs_two_frequencies_and_the_network() {
    let text = with(calibrate_case(), "omegas = [1.0, 10.0]", "omegas = [1.0]");
    assert_rejected(
        &run_case(&text, &[]),
        &["saos.omegas", "at least 2 frequencies"],
    );
    let text = with(
        calibrate_case(),
        "scene = \"calibrate\"",
        "scene = \"saos\"",
    );
    assert_rejected(&run_case(&text, &[]), &["`calibrate`", "scene is `saos`"]);
}

#[test]
fn calibrate_tensile_case_that_is_not_a_tensile_network_case() {
    let text = format!("{}tensile_case = \"missing.toml\"\n", calibrate_case());
    assert_rejected(
        &run_case(&text, &[]),
        &["calibrate.tensile_case", "missing.toml"],
    );
    beside_cases("saos-case.toml", SAOS);
    let text = format!("{}tensile_case = \"saos-case.toml\"\n", calibrate_case());
    assert_rejected(
        &run_case(&text, &[]),
        &["calibrate.tensile_case", "scene `saos`", "scene `tensile`"],
    );
}

#[test]
fn calibrate_dt_above_the_bond_limit_of_a_sweep_point() {
    // The bond limit 0.2 / sqrt(4 K_s / m) is 0.0141 at micro.network.k_s = 50, which
    // dt = 0.012 passes, but 0.0071 at the sweep's K_s = 200.
    let text = with(
        calibrate_case(),
        "k_s = [25.0, 50.0]",
        "k_s = [25.0, 200.0]",
    ) + "[time]\ndt = 0.012\n";
    assert_rejected(
        &run_case(&text, &[]),
        &["time.dt", "bond stability limit 7.0711e-3"],
    );
}

#[test]
fn kraynik_reinelt_box_in_3d() {
    let text = base_with("dim = 2", "dim = 3").replacen(
        "cells = [8, 8]",
        "cells = [8, 8, 8]\norientation = \"kraynik_reinelt\"",
        1,
    );
    let out = run_case(&text, &[]);
    assert_rejected(&out, &["box.orientation", "dim = 3", "aligned"]);
}

#[test]
fn unknown_box_orientation() {
    let out = run_case(
        &base_with(
            "cells = [8, 8]",
            "cells = [8, 8]\norientation = \"diagonal\"",
        ),
        &[],
    );
    assert_rejected(&out, &["box.orientation", "diagonal"]);
}

#[test]
fn negative_stress_unit() {
    let out = run_case(&format!("{BASE}[units]\nstress = -1\n"), &[]);
    assert_rejected(&out, &["units.stress", "must be > 0", "-1"]);
}

#[test]
fn zero_time_unit() {
    let out = run_case(&format!("{BASE}[units]\ntime = 0.0\n"), &[]);
    assert_rejected(&out, &["units.time", "must be > 0"]);
}

#[test]
fn unknown_key_in_units() {
    let out = run_case(&format!("{BASE}[units]\nfoo = 1.0\n"), &[]);
    assert_rejected(&out, &["units.foo", "length, time, stress"]);
}

#[test]
fn bad_unit_from_the_command_line() {
    let out = run_case(BASE, &["--set", "units.length=-1e-3"]);
    assert_rejected(&out, &["units.length", "must be > 0"]);
}

// ---------------------------------------------------------------------------------------
// Hostile inputs of issue 18 (saved networks, sizes and step counts, case files,
// `--check --restart`): one table, every row run, every failing row reported.
// ---------------------------------------------------------------------------------------

/// An equilibrium box whose dt the code picks (no `time.dt`), run to `t_end`.
const AUTO_DT: &str = r#"scene = "equilibrium"
dim = 2
[box]
cells = [8, 8]
[time]
t_end = 10.0
"#;

/// [`SAOS`] with a log range of frequencies.
const SAOS_RANGE: &str = r#"scene = "saos"
dim = 2
[box]
cells = [8, 8]
[time]
dt = 0.01
[micro]
model = "oldroyd_b"
[micro.oldroyd_b]
eta_p = 1.0
lambda = 1.0
[saos]
omega_min = 0.1
omega_max = 1.0
n_omega = 3
"#;

/// SAOS of the network [`FORM`] makes; the network rows load an edited realization.
const SAOS_NETWORK: &str = r#"scene = "saos"
dim = 2
[box]
cells = [8, 8]
[micro]
model = "network"
[micro.network]
phi_gel = 0.5
c_d = 4
k_s = 10.0
r_c = 1.5
[saos]
omegas = [1.0]
"#;

/// What a row gives the binary (always with `--check`).
enum Input {
    /// Case text and extra arguments.
    Case(&'static str, &'static [&'static str]),
    /// [`SAOS_NETWORK`] loading the realization [`FORM`] saved, after `;`-separated edits
    /// `words.NAME=JSON` or `reals.NAME[K]=JSON` (JSON has no NaN: `null` is what a NaN
    /// saves as), or `missing` (no file), `garbage` (not JSON).
    Network(&'static str),
    /// A case file: `missing`, `non-utf8`, `oversized` (16 MiB + 1), `directory`, or a path.
    CaseFile(&'static str),
    /// [`TENSILE`] with `--out` a copy of a run's output after an edit of its checkpoints
    /// (`none`, `empty`: no checkpoints, `corrupt-newest`, `corrupt-all`: a flipped value
    /// of macro/records), with extra arguments (`{dir}` is the copy).
    Restart(&'static str, &'static [&'static str]),
}

/// What is tried, the input, the exit code it must give, what its message must name:
/// `{file}` the edited saved network or case file, `{newest}`, `{older}` the two newest
/// checkpoints' names. No row may panic (exit code 101).
const HOSTILE: &[(&str, Input, i32, &[&str])] = &[
    // Saved networks (`micro.network.load`): validated completely before use.
    (
        "bond index out of range",
        Input::Network("words.bond_i[0]=100000"),
        2,
        &[
            "micro.network.load",
            "{file}",
            "bond 0",
            "100000",
            "only 64",
        ],
    ),
    (
        "bond index beyond u32",
        Input::Network("words.bond_i[0]=4294967297"),
        2,
        &["micro.network.load", "{file}", "4294967297"],
    ),
    (
        "bond_i and bond_j of different lengths",
        Input::Network("words.bond_j=[1]"),
        2,
        &[
            "micro.network.load",
            "{file}",
            "`bond_i` has",
            "`bond_j` 1;",
        ],
    ),
    (
        "a particle bonded to itself",
        Input::Network("words.bond_i=[3];words.bond_j=[3];words.bond_tally=[1,0]"),
        2,
        &["micro.network.load", "{file}", "bond 0 (3-3)", "itself"],
    ),
    (
        "inconsistent bond tally",
        Input::Network("words.bond_tally=[0,0]"),
        2,
        &["micro.network.load", "{file}", "bond_tally"],
    ),
    (
        "zero cell",
        Input::Network("reals.cell=[0,0,0,0]"),
        2,
        &["micro.network.load", "{file}", "`cell`", "invertible"],
    ),
    (
        "cell thinner than two cutoffs",
        Input::Network("reals.cell=[1,0,0,1]"),
        2,
        &["micro.network.load", "{file}", "two cutoffs"],
    ),
    (
        "NaN cell",
        Input::Network("reals.cell[0]=null"),
        2,
        &["micro.network.load", "{file}", "not a saved model state"],
    ),
    (
        "empty rng",
        Input::Network("words.rng=[]"),
        2,
        &[
            "micro.network.load",
            "{file}",
            "`rng` has 0 values, expected 4",
        ],
    ),
    (
        "all-zero rng",
        Input::Network("words.rng=[0,0,0,0]"),
        2,
        &["micro.network.load", "{file}", "`rng` is all zero"],
    ),
    (
        "NaN position",
        Input::Network("reals.pos[3]=null"),
        2,
        &["micro.network.load", "{file}", "not a saved model state"],
    ),
    (
        "position far outside the cell",
        Input::Network("reals.pos[3]=1e300"),
        2,
        &["micro.network.load", "{file}", "particle 1", "one cell"],
    ),
    (
        "positions of another particle count",
        Input::Network("reals.pos=[0.5,0.5]"),
        2,
        &[
            "micro.network.load",
            "{file}",
            "`pos` has 2 values, expected 128",
        ],
    ),
    (
        "short clock",
        Input::Network("reals.clock=[0]"),
        2,
        &["micro.network.load", "{file}", "`clock`"],
    ),
    (
        "zero time step",
        Input::Network("reals.clock=[0,0]"),
        2,
        &["micro.network.load", "{file}", "positive normal dt"],
    ),
    (
        "empty cost",
        Input::Network("words.cost=[]"),
        2,
        &["micro.network.load", "{file}", "`cost`"],
    ),
    (
        "gel flag neither 0 nor 1",
        Input::Network("words.gel[0]=2"),
        2,
        &["micro.network.load", "{file}", "`gel`[0] = 2"],
    ),
    (
        "missing saved network",
        Input::Network("missing"),
        2,
        &["micro.network.load", "{file}", "cannot read saved network"],
    ),
    (
        "saved network that is not JSON",
        Input::Network("garbage"),
        2,
        &["micro.network.load", "{file}", "not a saved model state"],
    ),
    // Sizes and counts from input: bounded, checked arithmetic.
    (
        "spans_per_cycle = i64::MAX",
        Input::Case(SAOS, &["--set", "saos.spans_per_cycle=9223372036854775807"]),
        2,
        &["saos.spans_per_cycle", "and 1000000", "9223372036854775807"],
    ),
    (
        "cycles = i64::MAX",
        Input::Case(SAOS, &["--set", "saos.cycles=9223372036854775807"]),
        2,
        &["saos.cycles", "and 1000000"],
    ),
    (
        "transient_cycles = i64::MAX",
        Input::Case(
            SAOS,
            &["--set", "saos.transient_cycles=9223372036854775807"],
        ),
        2,
        &["saos.transient_cycles", "and 1000000"],
    ),
    (
        "n_omega = i64::MAX",
        Input::Case(SAOS_RANGE, &["--set", "saos.n_omega=9223372036854775807"]),
        2,
        &["saos.n_omega", "and 10000"],
    ),
    (
        "spans of all cycles above the step limit",
        Input::Case(
            SAOS,
            &[
                "--set",
                "saos.spans_per_cycle=1000000",
                "--set",
                "saos.cycles=1000000",
            ],
        ),
        2,
        &["saos.spans_per_cycle", "1000000000000"],
    ),
    // Time steps and step counts.
    (
        "sdpd.eta = 1e308 makes the automatic dt 0",
        Input::Case(AUTO_DT, &["--set", "sdpd.eta=1e308"]),
        2,
        &["`sdpd.eta`", "dt = 0", "not a positive normal number"],
    ),
    (
        "sdpd.eta = 1e200 makes the automatic dt tiny",
        Input::Case(AUTO_DT, &["--set", "sdpd.eta=1e200"]),
        2,
        &["`sdpd.eta`", "time.t_end", "1000000000000 steps"],
    ),
    (
        "time.dt = 1e-300 with a run length",
        Input::Case(AUTO_DT, &["--set", "time.dt=1e-300"]),
        2,
        &[
            "`time.dt`",
            "time.t_end",
            "1.000e301 steps",
            "1000000000000",
        ],
    ),
    (
        "time.dt = 1e-300 for a network's formation",
        Input::Case(SAOS_NETWORK, &["--set", "time.dt=1e-300"]),
        2,
        &["`time.dt`", "formation_time", "1000000000000"],
    ),
    (
        "denormal time.dt",
        Input::Case(BASE, &["--set", "time.dt=5e-324"]),
        2,
        &["`time.dt`", "not a positive normal number"],
    ),
    (
        "time.steps above the limit",
        Input::Case(BASE, &["--set", "time.steps=1000000000001"]),
        2,
        &["time.steps", "at most 1000000000000"],
    ),
    (
        "tensile film with sdpd.eta = 1e308",
        Input::Case(TENSILE, &["--set", "sdpd.eta=1e308"]),
        2,
        &[
            "`sdpd.eta`",
            "viscous limit",
            "not a positive normal number",
        ],
    ),
    (
        "tensile film with sdpd.eta = 1e20",
        Input::Case(TENSILE, &["--set", "sdpd.eta=1e20"]),
        2,
        &["`sdpd.eta`", "tensile.final_strain", "1000000000000 steps"],
    ),
    (
        "channel with sdpd.eta = 1e308",
        Input::Case(CHANNEL, &["--set", "sdpd.eta=1e308"]),
        2,
        &["`sdpd.eta`", "not a positive normal number"],
    ),
    // Case files.
    (
        "missing case file",
        Input::CaseFile("missing"),
        2,
        &["{file}", "cannot read the case file"],
    ),
    (
        "non-UTF-8 case file",
        Input::CaseFile("non-utf8"),
        2,
        &["{file}", "not UTF-8", "offset 9"],
    ),
    (
        "case file above 16 MiB",
        Input::CaseFile("oversized"),
        2,
        &["{file}", "larger than 16 MiB"],
    ),
    (
        "/dev/zero as the case file",
        Input::CaseFile("/dev/zero"),
        2,
        &["/dev/zero", "larger than 16 MiB"],
    ),
    (
        "a directory as the case file",
        Input::CaseFile("directory"),
        2,
        &["{file}", "cannot read the case file"],
    ),
    // `--check --restart`.
    (
        "--check --restart latest that resolves",
        Input::Restart("none", &["--restart", "latest"]),
        0,
        &[
            "--restart latest",
            "{newest}",
            "continues this case",
            "case OK",
        ],
    ),
    (
        "--check --restart of a checkpoint file",
        Input::Restart("none", &["--restart", "{dir}/checkpoints/{older}"]),
        0,
        &["{older}", "continues this case", "case OK"],
    ),
    (
        "--check --restart latest with the newest checkpoint corrupt",
        Input::Restart("corrupt-newest", &["--restart", "latest"]),
        0,
        &[
            "skipping checkpoint",
            "{newest}",
            "is corrupt",
            "{older}",
            "continues this case",
        ],
    ),
    (
        "--check --restart latest with every checkpoint corrupt",
        Input::Restart("corrupt-all", &["--restart", "latest"]),
        4,
        &["skipping checkpoint", "{older}", "is corrupt"],
    ),
    (
        "--check --restart latest without checkpoints",
        Input::Restart("empty", &["--restart", "latest"]),
        2,
        &["`--restart`", "no checkpoint in"],
    ),
    (
        "--check --restart of a missing file",
        Input::Restart("none", &["--restart", "{dir}/no-such.h5"]),
        2,
        &["`--restart`", "no-such.h5", "does not exist"],
    ),
    (
        "--check --restart with other physics",
        Input::Restart("none", &["--restart", "latest", "--set", "sdpd.eta=0.2"]),
        2,
        &["`--restart`", "sdpd.eta: 0.1 -> 0.2", "--force"],
    ),
    (
        "--check --restart of a scene without checkpoints",
        Input::Case(BASE, &["--restart", "latest"]),
        2,
        &["`--restart`", "writes no checkpoints"],
    ),
];

/// A scratch directory of this test process.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lhmm-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// The realization [`FORM`] saves (formed once), as JSON.
fn saved_network() -> serde_json::Value {
    static SAVED: std::sync::OnceLock<serde_json::Value> = std::sync::OnceLock::new();
    SAVED
        .get_or_init(|| {
            let out = scratch("form");
            let case = case_file(FORM);
            let o = run(&[case.to_str().unwrap(), "--out", out.to_str().unwrap()]);
            assert_eq!(
                o.status.code(),
                Some(0),
                "{}",
                String::from_utf8_lossy(&o.stderr)
            );
            let text = std::fs::read_to_string(out.join("network-r0.json")).unwrap();
            serde_json::from_str(&text).unwrap()
        })
        .clone()
}

/// Apply one edit `section.name=JSON` or `section.name[k]=JSON` to a saved state.
fn edit_state(state: &mut serde_json::Value, edit: &str) {
    let (path, value) = edit.split_once('=').expect("edit is path=value");
    let value: serde_json::Value = serde_json::from_str(value).expect("edit value is JSON");
    let (section, name) = path.split_once('.').expect("edit path is section.name");
    let (name, index) = match name.split_once('[') {
        Some((n, k)) => (n, Some(k.trim_end_matches(']').parse::<usize>().unwrap())),
        None => (name, None),
    };
    let entry = state[section]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|e| e[0] == name)
        .unwrap_or_else(|| panic!("fixture: no `{name}` in {section}"));
    match index {
        Some(k) => entry[1][k] = value,
        None => entry[1] = value,
    }
}

/// The saved network edited as `edits` says, written to a file in `dir`; returns its path.
fn hostile_network(dir: &Path, edits: &str) -> PathBuf {
    let path = dir.join("network.json");
    match edits {
        "missing" => {}
        "garbage" => std::fs::write(&path, "not a saved network\n").unwrap(),
        _ => {
            let mut state = saved_network();
            edits.split(';').for_each(|e| edit_state(&mut state, e));
            std::fs::write(&path, state.to_string()).unwrap();
        }
    }
    path
}

/// A case file of kind `kind` in `dir` (see [`Input::CaseFile`]).
fn hostile_case_file(dir: &Path, kind: &str) -> PathBuf {
    let path = dir.join("case.toml");
    match kind {
        "missing" => {}
        "non-utf8" => std::fs::write(&path, b"scene = \"\xff\"\n").unwrap(),
        "oversized" => std::fs::write(&path, vec![b'#'; (16 << 20) + 1]).unwrap(),
        "directory" => std::fs::create_dir_all(&path).unwrap(),
        other => return PathBuf::from(other),
    }
    path
}

/// The checkpoints of a short run of [`TENSILE`] (run once), newest last.
fn tensile_run() -> &'static Path {
    static RUN: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let out = scratch("tensile");
        let case = case_file(TENSILE);
        let o = run(&[
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--set",
            "tensile.final_strain=0.05",
            "--set",
            "checkpoint.every=0.05",
            "--set",
            "checkpoint.keep=3",
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        out
    })
}

/// Checkpoint files of an output directory, oldest first.
fn checkpoint_files(out: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(out.join("checkpoints"))
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    files.sort();
    files
}

/// Flip a value of `macro/records` (its segment hash then fails).
fn corrupt_checkpoint(path: &Path) {
    let f = hdf5::File::open_rw(path).unwrap();
    let ds = f.dataset("macro/records").unwrap();
    let mut v: Vec<f64> = ds.read_raw().unwrap();
    v[0] += 1.0;
    ds.write_raw(&v).unwrap();
}

/// A copy of the [`tensile_run`] checkpoints in `dir` after `edit` (see [`Input::Restart`]).
fn hostile_checkpoints(dir: &Path, edit: &str) {
    let into = dir.join("checkpoints");
    std::fs::create_dir_all(&into).unwrap();
    let files = checkpoint_files(tensile_run());
    assert!(files.len() >= 2, "fixture: fewer than two checkpoints");
    for f in &files {
        std::fs::copy(f, into.join(f.file_name().unwrap())).unwrap();
    }
    let copies = checkpoint_files(dir);
    match edit {
        "none" => {}
        "empty" => copies.iter().for_each(|f| std::fs::remove_file(f).unwrap()),
        "corrupt-newest" => corrupt_checkpoint(copies.last().unwrap()),
        "corrupt-all" => copies.iter().for_each(|f| corrupt_checkpoint(f)),
        other => panic!("fixture: unknown checkpoint edit `{other}`"),
    }
}

/// Run one row in `dir`: its output and the values of the placeholders.
fn run_hostile(input: &Input, dir: &Path) -> (Output, Vec<(&'static str, String)>) {
    let name = |p: &Path| p.file_name().unwrap().to_string_lossy().into_owned();
    let files = checkpoint_files(tensile_run());
    let mut vars = vec![
        ("{dir}", dir.display().to_string()),
        ("{newest}", name(&files[files.len() - 1])),
        ("{older}", name(&files[files.len() - 2])),
    ];
    let out = match input {
        Input::Case(text, extra) => run_case(text, extra),
        Input::Network(edits) => {
            let file = hostile_network(dir, edits);
            let load = format!("micro.network.load=\"{}\"", file.display());
            vars.push(("{file}", file.display().to_string()));
            run_case(SAOS_NETWORK, &["--set", &load])
        }
        Input::CaseFile(kind) => {
            let file = hostile_case_file(dir, kind);
            vars.push(("{file}", file.display().to_string()));
            run(&[file.to_str().unwrap(), "--check"])
        }
        Input::Restart(edit, extra) => {
            hostile_checkpoints(dir, edit);
            let case = case_file(TENSILE);
            let mut args = vec![
                case.display().to_string(),
                "--check".into(),
                "--out".into(),
                dir.display().to_string(),
            ];
            args.extend(extra.iter().map(|a| fill(a, &vars)));
            run(&args.iter().map(String::as_str).collect::<Vec<_>>())
        }
    };
    (out, vars)
}

/// `text` with the placeholders of `vars` replaced.
fn fill(text: &str, vars: &[(&str, String)]) -> String {
    vars.iter()
        .fold(text.to_string(), |t, (k, v)| t.replace(k, v))
}

#[test]
fn hostile_inputs_are_refused_with_the_key_or_file_and_never_panic() {
    let mut failures = Vec::new();
    for (k, (what, input, code, needles)) in HOSTILE.iter().enumerate() {
        let dir = scratch(&format!("row{k}"));
        let (out, vars) = run_hostile(input, &dir);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let stdout = String::from_utf8_lossy(&out.stdout);
        // A refusal is on stderr; a successful check prints its findings on stdout.
        let text = match code {
            0 => format!("{stdout}{stderr}"),
            _ => stderr.to_string(),
        };
        let mut wrong = Vec::new();
        if out.status.code() == Some(101) || stderr.contains("panicked") {
            wrong.push("it panicked".to_string());
        }
        if out.status.code() != Some(*code) {
            wrong.push(format!(
                "exit code {:?}, expected {code}",
                out.status.code()
            ));
        }
        for needle in needles.iter().map(|n| fill(n, &vars)) {
            if !text.contains(&needle) {
                wrong.push(format!("no `{needle}`"));
            }
        }
        if !wrong.is_empty() {
            failures.push(format!(
                "row {k} ({what}): {}\n--- stdout:\n{stdout}--- stderr:\n{stderr}",
                wrong.join("; ")
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} hostile inputs misbehaved:\n\n{}",
        failures.len(),
        HOSTILE.len(),
        failures.join("\n")
    );
}
