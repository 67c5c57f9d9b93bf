//! The Slurm job templates (`jobs/`) and `scripts/render-job`, without Slurm.
//!
//! Rendering: every template renders for the benchmark case at 1 and 4 nodes with one rank
//! per core, lints with `bash -n`, names the case, the output and the program relative to
//! the submission directory (no path of the rendering machine), and a bad command line, a
//! missing case or a case that `lhmm-mpi --check` refuses is refused with a message.
//! Chaining: the rendered `chain.sbatch` (and `array.sbatch`) run under bash with fake
//! `sbatch`, `scancel`, `srun` and `mpirun` on PATH and a fake program that exits with a
//! chosen code. `scripts/slurm-local` runs them under a real (local) Slurm; not here.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_lhmm-mpi");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const CASE: &str = "cases/validation/tensile-network.toml";

/// A fresh, empty temporary directory for one test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lhmm-jobs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

fn write_executable(path: &Path, text: &str) {
    std::fs::write(path, text).expect("write script");
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).expect("chmod");
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Run `scripts/render-job ARGS...` from the crate root (the singleton `--check` run of
/// lhmm-mpi needs OpenMPI's permission to run as root, as in CI).
fn render_job(args: &[&str]) -> Output {
    render_job_in(Path::new(ROOT), args)
}

/// Run `scripts/render-job ARGS...` from `dir` (the submission directory by default).
fn render_job_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(Path::new(ROOT).join("scripts/render-job"))
        .current_dir(dir)
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env_remove("LHMM_BINARY")
        .output()
        .expect("run scripts/render-job")
}

/// Assert that `script` has each of `lines` as a whole line.
fn assert_lines(script: &str, lines: &[&str]) {
    for line in lines {
        assert!(script.lines().any(|l| l == *line), "no {line:?}\n{script}");
    }
}

/// Assert that the command's stderr holds `needle`.
fn assert_says(out: &Output, needle: &str) {
    assert!(
        text(&out.stderr).contains(needle),
        "stderr does not mention {needle:?}:\n{}",
        describe(out)
    );
}

/// Assert the command failed (not crashed) and its stderr holds every one of `needles`.
fn assert_refused(out: &Output, needles: &[&str]) {
    let stderr = text(&out.stderr);
    assert!(
        !out.status.success(),
        "expected a failure, got success\n{stderr}"
    );
    assert!(
        out.stdout.is_empty(),
        "a refused rendering printed a script"
    );
    for n in needles {
        assert!(
            stderr.contains(n),
            "stderr does not mention {n:?}:\n{stderr}"
        );
    }
}

fn bash_n(path: &Path) {
    let out = Command::new("bash")
        .arg("-n")
        .arg(path)
        .output()
        .expect("bash");
    assert!(
        out.status.success(),
        "bash -n {}: {}",
        path.display(),
        text(&out.stderr)
    );
}

#[test]
fn check_jobs_renders_and_lints_every_template() {
    let out = Command::new(Path::new(ROOT).join("scripts/check-jobs"))
        .current_dir(ROOT)
        .args(["--binary", BIN])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("run scripts/check-jobs");
    let stdout = text(&out.stdout);
    assert!(
        out.status.success(),
        "scripts/check-jobs failed\n{stdout}\n{}",
        text(&out.stderr)
    );
    for name in ["marenostrum", "chain", "array"] {
        for variant in ["1-srun", "4-srun", "1-srun-pmix", "1-mpirun"] {
            assert!(
                stdout.contains(&format!("ok   {name}-{variant}")),
                "{name}-{variant} missing:\n{stdout}"
            );
        }
    }
    assert!(
        stdout.contains("ok   psa-study --jobs (9 jobs)"),
        "{stdout}"
    );
}

#[test]
fn rendered_templates_have_one_rank_per_core_and_no_placeholders() {
    let dir = temp_dir("render");
    for template in ["marenostrum", "chain", "array"] {
        for nodes in [1usize, 4] {
            let n = nodes.to_string();
            let out = render_job(&[
                template,
                CASE,
                "--nodes",
                &n,
                "--binary",
                BIN,
                "--account",
                "bsc99",
                "--qos",
                "gp_debug",
                "--time",
                "02:00:00",
                "--max-jobs",
                "5",
            ]);
            let script = text(&out.stdout);
            let stderr = text(&out.stderr);
            assert!(
                out.status.success(),
                "{template} at {nodes} nodes:\n{stderr}"
            );
            // The plan of `lhmm-mpi --check` is shown on stderr.
            assert!(stderr.contains("case OK"), "no --check plan:\n{stderr}");
            assert!(!script.contains("{{"), "placeholder left:\n{script}");
            for line in [
                format!("#SBATCH --nodes={nodes}"),
                format!("#SBATCH --ntasks={}", nodes * 112),
                "#SBATCH --ntasks-per-node=112".to_string(),
                "#SBATCH --account=bsc99".to_string(),
                "#SBATCH --qos=gp_debug".to_string(),
                "#SBATCH --time=02:00:00".to_string(),
                "#SBATCH --signal=TERM@300".to_string(),
                "export OMP_NUM_THREADS=1".to_string(),
                // Paths as the job sees them from the submission directory (here the crate
                // root): the checking binary by its path below it, or, when it lies
                // outside (a CARGO_TARGET_DIR elsewhere), lhmm-mpi from the job's PATH.
                format!("CASE=\"{CASE}\""),
                "OUT=\"runs/tensile-network\"".to_string(),
                format!("BINARY=\"{}\"", job_binary()),
                "cd \"${SLURM_SUBMIT_DIR:-.}\"".to_string(),
                "MODULES=\"gcc openmpi hdf5\"".to_string(),
                "SRUN_MPI=\"\"".to_string(),
            ] {
                assert!(
                    script.lines().any(|l| l.trim() == line),
                    "{template} at {nodes} nodes: no line {line:?}\n{script}"
                );
            }
            assert!(
                !script.contains(ROOT),
                "{template}: a path of this machine\n{script}"
            );
            assert!(
                !script.contains(BIN),
                "{template}: the checking binary\n{script}"
            );
            if job_binary() == "lhmm-mpi" {
                assert!(stderr.contains("runs 'lhmm-mpi' from its PATH"), "{stderr}");
            }
            // The site's part: an MPI and a parallel HDF5 of the same build.
            assert!(script.contains("a parallel (MPI-enabled) HDF5 built with that same MPI"));
            assert!(script.contains("srun \"${mpi[@]}\" --cpu-bind=cores"));
            if template == "array" {
                assert!(script.contains("#SBATCH --array=1-5%1"));
            }
            let path = dir.join(format!("{template}-{nodes}.sbatch"));
            std::fs::write(&path, &script).expect("write rendering");
            bash_n(&path);
        }
    }
    // Without --account the directive is left out rather than left empty.
    let out = render_job(&["chain", CASE, "--nodes", "1", "--no-check"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let script = text(&out.stdout);
    assert!(
        !script.lines().any(|l| l.starts_with("#SBATCH --account")),
        "{script}"
    );
    assert!(script.contains("# (no #SBATCH --account: render with --account"));
    assert!(!script.contains("{{"), "{script}");
}

#[test]
fn bad_command_lines_and_missing_cases_are_refused() {
    let bin = ["--binary", BIN];
    let with = |args: &[&'static str]| {
        let mut v = args.to_vec();
        v.extend_from_slice(&bin);
        render_job(&v)
    };
    assert_refused(
        &with(&["chain", CASE, "--nodes", "1", "--frobnicate", "3"]),
        &["unknown option '--frobnicate'"],
    );
    assert_refused(
        &with(&["chain", "cases/no-such-case.toml", "--nodes", "1"]),
        &["case file 'cases/no-such-case.toml' not found"],
    );
    assert_refused(&with(&["chain", CASE]), &["--nodes N is required"]);
    assert_refused(
        &with(&["chain", CASE, "--nodes", "two"]),
        &["--nodes must be a whole number >= 1, got 'two'"],
    );
    assert_refused(
        &with(&["chain", CASE, "--nodes", "1", "--launcher", "aprun"]),
        &["--launcher must be srun or mpirun, got 'aprun'"],
    );
    assert_refused(
        &with(&[
            "chain",
            CASE,
            "--nodes",
            "1",
            "--launcher",
            "mpirun",
            "--srun-mpi",
            "pmix",
        ]),
        &["--srun-mpi pmix is srun's MPI plugin", "--launcher mpirun"],
    );
    assert_refused(
        &with(&[
            "chain",
            CASE,
            "--nodes",
            "1",
            "--srun-mpi",
            "pmix --exclusive",
        ]),
        &["--srun-mpi must be a plugin name"],
    );
    assert_refused(
        &with(&["chain", CASE, "--nodes", "2", "--ntasks", "225"]),
        &["--ntasks 225 must be between --nodes 2 and nodes x cores per node 224"],
    );
    assert_refused(
        &with(&["chain", CASE, "--nodes", "1", "--submit-dir", "no/such/dir"]),
        &["--submit-dir 'no/such/dir' is not a directory"],
    );
    assert_refused(
        &with(&["chain", CASE, "--nodes", "1", "--time", "90 minutes"]),
        &["--time must be HH:MM:SS or D-HH:MM:SS"],
    );
    assert_refused(
        &with(&["no-such-template", CASE, "--nodes", "1"]),
        &["template 'no-such-template' not found", "chain"],
    );
    assert_refused(
        &with(&[
            "chain",
            CASE,
            "--nodes",
            "1",
            "--extra-args",
            "--restart latest",
        ]),
        &["--extra-args must not contain --restart"],
    );
    assert_refused(
        &render_job(&["chain", CASE, "--binary", BIN, "--nodes"]),
        &["option --nodes needs a value"],
    );

    // A placeholder the renderer does not know, in a template of one's own.
    let dir = temp_dir("unknown-placeholder");
    let template = dir.join("mine.sbatch");
    std::fs::write(
        &template,
        "#!/bin/bash\n#SBATCH --nodes={{NODES}}\n#SBATCH --partition={{PARTITION}}\n",
    )
    .expect("write template");
    let out = render_job(&[
        template.to_str().expect("utf-8"),
        CASE,
        "--nodes",
        "1",
        "--no-check",
    ]);
    assert_refused(&out, &["unknown placeholder(s) {{PARTITION}}"]);
}

#[test]
fn a_case_that_fails_the_check_is_not_rendered() {
    let dir = temp_dir("bad-case");
    let case = dir.join("nope.toml");
    std::fs::write(&case, "scene = \"nope\"\n").expect("write case");
    let case = case.to_str().expect("utf-8");
    let out = render_job(&["marenostrum", case, "--nodes", "1", "--binary", BIN]);
    // lhmm-mpi's own message (the key and the allowed names), then why nothing is rendered.
    assert_refused(&out, &["`scene`", "nope", "allowed", "not rendering"]);
    assert_eq!(out.status.code(), Some(2), "lhmm-mpi's bad-input code");
    // A --set of --extra-args is checked too.
    let out = render_job(&[
        "marenostrum",
        CASE,
        "--nodes",
        "1",
        "--binary",
        BIN,
        "--extra-args",
        "--set coupling.t_coupling=-1",
    ]);
    assert_refused(&out, &["coupling.t_coupling", "not rendering"]);
}

/// Fake Slurm and a fake lhmm-mpi in a temporary directory; the rendered job runs against
/// them under bash.
struct FakeCluster {
    dir: PathBuf,
    bin: PathBuf,
    log: PathBuf,
    out: PathBuf,
}

/// The fake program: `--check` succeeds; a run logs its arguments, writes
/// `OUT/summary.json` when FAKE_SUMMARY=1 and exits with FAKE_EXIT.
const FAKE_PROGRAM: &str = r#"#!/bin/bash
for a in "$@"; do
    if [ "$a" = --check ]; then echo "case OK (fake)"; exit 0; fi
done
echo "$*" >>"$FAKE_LOG/program.log"
out=""
while [ $# -gt 0 ]; do
    if [ "$1" = --out ]; then out="$2"; fi
    shift
done
if [ "${FAKE_SUMMARY:-0}" = 1 ]; then echo '{}' >"$out/summary.json"; fi
exit "${FAKE_EXIT:-0}"
"#;

/// `sbatch --parsable` prints JOBID;CLUSTER.
const FAKE_SBATCH: &str = "#!/bin/bash\necho \"$*\" >>\"$FAKE_LOG/sbatch.log\"\necho '5001;mn5'\n";
const FAKE_SCANCEL: &str = "#!/bin/bash\necho \"$*\" >>\"$FAKE_LOG/scancel.log\"\n";
/// Drops the launcher's options (the program is the first argument holding a '/').
const FAKE_LAUNCHER: &str = r#"#!/bin/bash
echo "$(basename "$0") $*" >>"$FAKE_LOG/launcher.log"
while [ $# -gt 0 ] && [[ "$1" != */* ]]; do shift; done
exec "$@"
"#;

impl FakeCluster {
    fn new(name: &str) -> Self {
        let dir = temp_dir(name);
        let bin = dir.join("bin");
        let log = dir.join("log");
        std::fs::create_dir_all(&bin).expect("bin dir");
        std::fs::create_dir_all(&log).expect("log dir");
        write_executable(&bin.join("fake-lhmm"), FAKE_PROGRAM);
        write_executable(&bin.join("sbatch"), FAKE_SBATCH);
        write_executable(&bin.join("scancel"), FAKE_SCANCEL);
        write_executable(&bin.join("srun"), FAKE_LAUNCHER);
        write_executable(&bin.join("mpirun"), FAKE_LAUNCHER);
        let out = dir.join("out");
        FakeCluster { dir, bin, log, out }
    }

    /// Render `template` against the fake program, no modules; returns the job's path.
    fn render(&self, template: &str, extra: &[&str]) -> PathBuf {
        let job = self.dir.join(format!("{template}.sbatch"));
        let fake = self.bin.join("fake-lhmm");
        let mut args = vec![
            template,
            CASE,
            "--nodes",
            "2",
            "--modules",
            "",
            "--max-jobs",
            "3",
            "--binary",
            fake.to_str().expect("utf-8"),
            "--job-binary",
            fake.to_str().expect("utf-8"),
            "--out",
            self.out.to_str().expect("utf-8"),
            "-o",
            job.to_str().expect("utf-8"),
        ];
        args.extend_from_slice(extra);
        let out = render_job(&args);
        assert!(out.status.success(), "render-job: {}", text(&out.stderr));
        job
    }

    /// Run the rendered `job` with bash as Slurm would (`args`: the chain link), the fake
    /// program exiting with `code` (and writing summary.json when `summary`).
    fn run(
        &self,
        job: &Path,
        args: &[&str],
        env: &[(&str, &str)],
        code: i32,
        summary: bool,
    ) -> Output {
        let _ = std::fs::remove_dir_all(&self.log);
        std::fs::create_dir_all(&self.log).expect("log dir");
        let path = format!(
            "{}:{}",
            self.bin.display(),
            std::env::var("PATH").unwrap_or_default()
        );
        Command::new("bash")
            .arg(job)
            .args(args)
            .current_dir(&self.dir)
            .env("PATH", path)
            .env("FAKE_LOG", &self.log)
            .env("FAKE_EXIT", code.to_string())
            .env("FAKE_SUMMARY", if summary { "1" } else { "0" })
            .env_remove("SLURM_JOB_ID")
            .env_remove("SLURM_ARRAY_JOB_ID")
            .env_remove("LHMM_BINARY")
            // Rendered from the crate root: the job's relative case path is the root's.
            .env("SLURM_SUBMIT_DIR", ROOT)
            .envs(env.iter().copied())
            .output()
            .expect("run the job with bash")
    }

    /// The lines a fake logged (empty when it was not called).
    fn log(&self, name: &str) -> Vec<String> {
        std::fs::read_to_string(self.log.join(format!("{name}.log")))
            .map(|s| s.lines().map(str::to_string).collect())
            .unwrap_or_default()
    }

    fn checkpoint(&self, name: &str) {
        let dir = self.out.join("checkpoints");
        std::fs::create_dir_all(&dir).expect("checkpoint dir");
        std::fs::write(dir.join(name), b"").expect("fake checkpoint");
    }
}

fn describe(out: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        text(&out.stdout),
        text(&out.stderr)
    )
}

const JOB: [(&str, &str); 1] = [("SLURM_JOB_ID", "4242")];

#[test]
fn chain_submits_its_successor_and_cancels_it_when_finished() {
    let fake = FakeCluster::new("chain-done");
    let job = fake.render("chain", &[]);
    let out = fake.run(&job, &[], &JOB, 0, true);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let sbatch = fake.log("sbatch");
    assert_eq!(sbatch.len(), 1, "one successor: {sbatch:?}");
    assert!(
        sbatch[0].contains("--dependency=afterany:4242"),
        "{sbatch:?}"
    );
    // The successor is this script, as link 2.
    assert!(
        sbatch[0].ends_with(&format!("{} 2", job.display())),
        "{sbatch:?}"
    );
    assert_eq!(fake.log("scancel"), ["5001"], "successor cancelled");
    // From scratch: no checkpoint, no --restart; one rank per core through srun.
    let program = fake.log("program");
    assert_eq!(program.len(), 1, "{program:?}");
    assert!(!program[0].contains("--restart"), "{program:?}");
    assert!(
        program[0].contains(&format!("--out {}", fake.out.display())),
        "{program:?}"
    );
    // Plain srun: no --mpi unless rendered with --srun-mpi.
    assert!(
        fake.log("launcher")[0].starts_with("srun --cpu-bind=cores "),
        "{:?}",
        fake.log("launcher")
    );

    // A successor that starts after the run finished does nothing and succeeds.
    let out = fake.run(&job, &["2"], &JOB, 3, false);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    assert!(text(&out.stdout).contains("summary.json exists"));
    assert!(fake.log("sbatch").is_empty() && fake.log("program").is_empty());
}

#[test]
fn chain_continues_after_an_interruption_with_a_checkpoint() {
    let fake = FakeCluster::new("chain-interrupted");
    let job = fake.render("chain", &[]);
    let out = fake.run(&job, &[], &JOB, 5, false);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    assert_eq!(fake.log("sbatch").len(), 1);
    assert!(fake.log("scancel").is_empty(), "successor kept");

    // Link 2 finds a checkpoint and continues from the newest one.
    fake.checkpoint("checkpoint-120.h5");
    let out = fake.run(&job, &["2"], &JOB, 5, false);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let program = fake.log("program");
    assert!(program[0].contains("--restart latest"), "{program:?}");
    assert!(
        fake.log("sbatch")[0].ends_with(" 3"),
        "{:?}",
        fake.log("sbatch")
    );

    // The last link (3 of --max-jobs 3) submits nothing; interrupted, it says so and
    // exits 5.
    let out = fake.run(&job, &["3"], &JOB, 5, false);
    assert_eq!(out.status.code(), Some(5), "{}", describe(&out));
    assert!(fake.log("sbatch").is_empty());
    assert_says(&out, "--max-jobs");
}

#[test]
fn chain_restarts_only_from_a_complete_checkpoint() {
    let fake = FakeCluster::new("chain-restart");
    let job = fake.render("chain", &[]);
    // A checkpoint still being written (temporary name) is not one.
    fake.checkpoint("checkpoint-130.h5.tmp");
    let out = fake.run(&job, &[], &JOB, 0, true);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    assert!(!fake.log("program")[0].contains("--restart"));
    std::fs::remove_file(fake.out.join("summary.json")).expect("summary");
    fake.checkpoint("checkpoint-130.h5");
    let out = fake.run(&job, &[], &JOB, 0, true);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    assert!(fake.log("program")[0].contains("--restart latest"));
}

#[test]
fn chain_stops_on_a_failure() {
    let fake = FakeCluster::new("chain-failure");
    let job = fake.render("chain", &[]);
    for (code, why) in [
        (3, "numerical stop"),
        (2, "bad input"),
        (4, "I/O or parallel"),
    ] {
        let out = fake.run(&job, &[], &JOB, code, false);
        assert_eq!(out.status.code(), Some(code), "{}", describe(&out));
        assert_eq!(
            fake.log("scancel"),
            ["5001"],
            "exit {code}: successor cancelled"
        );
        assert_says(&out, &format!("the chain stops: {why}"));
    }
    // Exit 0 without summary.json is not a finished run: stop rather than repeat it.
    let out = fake.run(&job, &[], &JOB, 0, false);
    assert!(!out.status.success(), "{}", describe(&out));
    assert_eq!(fake.log("scancel"), ["5001"]);
    // Outside Slurm the job refuses to start.
    let out = fake.run(&job, &[], &[], 0, true);
    assert!(!out.status.success());
    assert_says(&out, "submit this script with sbatch");
    assert!(fake.log("program").is_empty());
}

#[test]
fn chain_with_mpirun_runs_one_rank_per_core() {
    let fake = FakeCluster::new("chain-mpirun");
    let job = fake.render("chain", &["--launcher", "mpirun"]);
    let out = fake.run(&job, &[], &JOB, 0, true);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let launcher = fake.log("launcher");
    assert!(
        launcher[0].starts_with("mpirun -n 224 --map-by core --bind-to core "),
        "{launcher:?}"
    );
    assert!(!text(&out.stderr).contains("SIGUSR1"), "{}", describe(&out));
}

#[test]
fn array_elements_restart_and_stop_after_completion() {
    let fake = FakeCluster::new("array");
    let job = fake.render("array", &[]);
    let element = |i: &'static str| {
        [
            ("SLURM_ARRAY_JOB_ID", "777"),
            ("SLURM_ARRAY_TASK_ID", i),
            ("SLURM_ARRAY_TASK_MAX", "3"),
        ]
    };
    // Element 1 is interrupted: the next element continues, nothing is cancelled.
    let out = fake.run(&job, &[], &element("1"), 5, false);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    assert!(fake.log("scancel").is_empty());
    assert!(!fake.log("program")[0].contains("--restart"));
    // Element 2 continues from the checkpoint and finishes: the pending ones are cancelled.
    fake.checkpoint("checkpoint-50.h5");
    let out = fake.run(&job, &[], &element("2"), 0, true);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    assert!(fake.log("program")[0].contains("--restart latest"));
    assert_eq!(fake.log("scancel"), ["--state=PENDING 777"]);
    // Element 3 starts after completion and exits at once.
    let out = fake.run(&job, &[], &element("3"), 3, false);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    assert!(fake.log("program").is_empty());
    // A numerical stop cancels the rest and fails.
    std::fs::remove_file(fake.out.join("summary.json")).expect("summary");
    let out = fake.run(&job, &[], &element("2"), 3, false);
    assert_eq!(out.status.code(), Some(3), "{}", describe(&out));
    assert_eq!(fake.log("scancel"), ["--state=PENDING 777"]);
}

#[test]
fn single_job_restarts_from_a_checkpoint_and_reports_the_interruption() {
    let fake = FakeCluster::new("single");
    let job = fake.render("marenostrum", &[]);
    fake.checkpoint("checkpoint-10.h5");
    let out = fake.run(&job, &[], &JOB, 5, false);
    assert_eq!(out.status.code(), Some(5), "{}", describe(&out));
    assert!(fake.log("program")[0].contains("--restart latest"));
    assert!(fake.log("sbatch").is_empty() && fake.log("scancel").is_empty());
    assert!(text(&out.stdout).contains("interrupted by the time limit"));
}

/// The value of `#SBATCH --KEY=VALUE` in a rendered job.
fn sbatch_value(script: &str, key: &str) -> String {
    let prefix = format!("#SBATCH --{key}=");
    script
        .lines()
        .find_map(|l| l.strip_prefix(&prefix))
        .unwrap_or_else(|| panic!("no {prefix}\n{script}"))
        .to_string()
}

/// Seconds of a Slurm time HH:MM:SS.
fn seconds(time: &str) -> u64 {
    let parts: Vec<u64> = time
        .split(':')
        .map(|p| p.parse().expect("number"))
        .collect();
    assert_eq!(parts.len(), 3, "{time}");
    parts[0] * 3600 + parts[1] * 60 + parts[2]
}

fn psa_study(args: &[&str], jobs: &Path) -> Output {
    Command::new(Path::new(ROOT).join("scripts/psa-study"))
        .current_dir(ROOT)
        .arg("--jobs")
        .arg(jobs)
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env_remove("LHMM_BINARY")
        .output()
        .expect("run scripts/psa-study")
}

#[test]
fn the_psa_production_jobs_render_for_every_case() {
    // With the check: every production case passes `lhmm-mpi --check` (the binary under
    // test), and each job runs its own case into its own directory, sized by its work.
    let dir = temp_dir("psa");
    let out = psa_study(&["--account", "bsc99", "--binary", BIN], &dir);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let plan = std::fs::read_to_string(dir.join("plan.txt")).expect("plan.txt");
    assert!(text(&out.stdout).contains(&plan), "the plan is printed");
    for s in ["ad1", "ad2", "ad3", "ad4"] {
        let mut nodes = Vec::new();
        for kind in ["saos", "tensile"] {
            let job = dir.join(format!("{s}-{kind}.sbatch"));
            bash_n(&job);
            let script = std::fs::read_to_string(&job).unwrap();
            let case = format!("CASE=\"cases/psa/production/{s}-{kind}.toml\"");
            assert!(script.contains(&case), "{} runs {case}", job.display());
            assert!(script.contains(&format!("runs/{s}-{kind}")));
            assert!(
                !script.contains(ROOT),
                "{}: a path of this machine",
                job.display()
            );
            // The tensile runs chain with checkpoints; SAOS is one job.
            assert_eq!(
                script.contains("--dependency=afterany"),
                kind == "tensile",
                "{}",
                job.display()
            );
            // Sized by the work --check states: SAOS has 40 tasks (8 frequencies x 5
            // replicas) and gets one node with 40 ranks, the tensile run one rank per core
            // on the nodes its 1152 micro simulations keep busy.
            let n: u64 = sbatch_value(&script, "nodes").parse().unwrap();
            let ranks: u64 = sbatch_value(&script, "ntasks").parse().unwrap();
            if kind == "saos" {
                assert_eq!((n, ranks), (1, 40), "{}", job.display());
            } else {
                assert_eq!(ranks, n * 112, "{}", job.display());
                assert!(ranks <= 1152, "{}", job.display());
            }
            // The limit comes from the model: at least 10 min, within --max-time.
            let time = seconds(&sbatch_value(&script, "time"));
            assert!((600..=24 * 3600).contains(&time), "{}", job.display());
            let line = plan
                .lines()
                .find(|l| l.starts_with(&format!("{s}-{kind} ")))
                .unwrap_or_else(|| panic!("{s}-{kind} not in the plan\n{plan}"));
            assert!(line.contains(&sbatch_value(&script, "time")), "{line}");
            nodes.push(n);
        }
        assert!(
            nodes[0] < nodes[1],
            "{s}: SAOS needs fewer nodes than tensile: {nodes:?}"
        );
    }
    // A cap on the nodes, and a site limit shorter than a run: the tensile chain gets more
    // links of that length.
    let capped = dir.join("capped");
    let out = psa_study(
        &[
            "--max-nodes",
            "1",
            "--max-time",
            "00:12:00",
            "--rate",
            "1e4",
            "--binary",
            BIN,
        ],
        &capped,
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let tensile = std::fs::read_to_string(capped.join("ad2-tensile.sbatch")).unwrap();
    assert_eq!(sbatch_value(&tensile, "nodes"), "1");
    assert_eq!(sbatch_value(&tensile, "time"), "00:12:00");
    let links: u64 = tensile
        .lines()
        .find_map(|l| l.strip_prefix("MAX_JOBS=\""))
        .and_then(|v| v.trim_end_matches('"').parse().ok())
        .expect("MAX_JOBS");
    assert!(links > 2, "a chain of {links} links\n{tensile}");
    // What psa-study sets itself is refused.
    for (bad, why) in [
        (["--nodes", "2"], "sizes each job by its work"),
        (["--time", "01:00:00"], "sizes each job by its work"),
        (
            ["--no-check", "--account"],
            "sizes the jobs from lhmm-mpi --check",
        ),
    ] {
        let out = psa_study(&[bad[0], bad[1], "--binary", BIN], &dir.join("bad"));
        assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
        assert_says(&out, why);
    }
    // The production calibration of AD1 is a job too.
    let cal = std::fs::read_to_string(dir.join("calibrate-ad1.sbatch")).unwrap();
    assert!(cal.contains("cases/psa/production/calibrate-ad1.toml"));
    assert_says(&out, "uncalibrated");
    // With a finished calibration the AD1 jobs take its network: the SAOS job through
    // --set, the tensile job runs its calibrated case.
    let caldir = temp_dir("psa-cal");
    std::fs::write(
        caldir.join("calibration.json"),
        r#"{"chosen": {"k_s": 61.94, "c_d": 4}}"#,
    )
    .unwrap();
    let prod =
        std::fs::read_to_string(Path::new(ROOT).join("cases/psa/production/ad1-tensile.toml"));
    let calibrated = prod.unwrap().replace("k_s = 55.87", "k_s = 61.94");
    std::fs::write(caldir.join("calibrated-tensile.toml"), calibrated).unwrap();
    let jobs2 = dir.join("calibrated");
    let caldir_s = caldir.to_str().expect("utf-8");
    let out2 = psa_study(&["--calibration", caldir_s, "--binary", BIN], &jobs2);
    assert!(out2.status.success(), "{}", text(&out2.stderr));
    let saos = std::fs::read_to_string(jobs2.join("ad1-saos.sbatch")).unwrap();
    assert!(saos.contains("micro.network.k_s=61.94") && saos.contains("micro.network.c_d=4"));
    let tensile = std::fs::read_to_string(jobs2.join("ad1-tensile.sbatch")).unwrap();
    assert!(tensile.contains("calibrated-tensile.toml"), "{tensile}");
    let ad2 = std::fs::read_to_string(jobs2.join("ad2-saos.sbatch")).unwrap();
    assert!(!ad2.contains("micro.network.k_s"), "only AD1 is calibrated");
    // An option psa-study does not know and render-job refuses stops it with exit 2.
    let bad = psa_study(&["--bogus", "1", "--binary", BIN], &dir.join("bad"));
    assert_eq!(bad.status.code(), Some(2), "{}", text(&bad.stderr));
    assert_says(&bad, "'--bogus'");
}

#[test]
fn srun_takes_the_rendered_mpi_plugin_and_lhmm_binary_overrides_the_program() {
    let fake = FakeCluster::new("srun-mpi");
    let job = fake.render("chain", &["--srun-mpi", "pmix"]);
    let script = std::fs::read_to_string(&job).expect("job");
    assert!(script.lines().any(|l| l == "SRUN_MPI=\"pmix\""), "{script}");
    let out = fake.run(&job, &[], &JOB, 0, true);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let launcher = fake.log("launcher");
    let program = fake.bin.join("fake-lhmm");
    assert_eq!(
        launcher[0],
        format!(
            "srun --mpi=pmix --cpu-bind=cores {} {CASE} --out {}",
            program.display(),
            fake.out.display()
        ),
        "{launcher:?}"
    );
    assert!(
        text(&out.stdout).contains("(srun --mpi=pmix)"),
        "{}",
        describe(&out)
    );

    // LHMM_BINARY in the job's environment (set at submission) names the program instead.
    std::fs::remove_file(fake.out.join("summary.json")).expect("summary");
    let other = fake.bin.join("other-lhmm");
    write_executable(&other, FAKE_PROGRAM);
    let other_s = other.to_str().expect("utf-8");
    let out = fake.run(&job, &[], &[JOB[0], ("LHMM_BINARY", other_s)], 0, true);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    assert!(
        fake.log("launcher")[0].contains(&format!(" {other_s} ")),
        "{:?}",
        fake.log("launcher")
    );
}

#[test]
fn a_missing_program_or_case_stops_the_job_before_the_run() {
    let fake = FakeCluster::new("missing");
    let job = fake.render("chain", &[]);
    let gone = fake.dir.join("no-such-lhmm");
    let gone = gone.to_str().expect("utf-8");
    let out = fake.run(&job, &[], &[JOB[0], ("LHMM_BINARY", gone)], 0, true);
    assert_eq!(out.status.code(), Some(4), "{}", describe(&out));
    assert_says(&out, "is not found");
    assert!(fake.log("launcher").is_empty() && fake.log("sbatch").is_empty());
    // From another submission directory the relative case path does not resolve.
    let out = fake.run(&job, &[], &[JOB[0], ("SLURM_SUBMIT_DIR", "/")], 0, true);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    assert_says(&out, &format!("the case file '{CASE}' is not found from /"));
    assert!(fake.log("launcher").is_empty());
}

#[test]
fn rendered_jobs_hold_no_path_of_the_rendering_machine() {
    // A submission directory of its own, with the case in it; the checking binary lies
    // outside it.
    let dir = temp_dir("portable");
    let case = std::fs::read_to_string(Path::new(ROOT).join(CASE)).expect("case");
    std::fs::create_dir_all(dir.join("cases")).expect("cases");
    std::fs::write(dir.join("cases/film.toml"), case).expect("case copy");
    let dir_s = dir.to_str().expect("utf-8");
    for template in ["marenostrum", "chain", "array"] {
        for launcher in [["--launcher", "srun"], ["--launcher", "mpirun"]] {
            let mut args = vec![template, "cases/film.toml", "--nodes", "2", "--binary", BIN];
            args.extend_from_slice(&launcher);
            let out = render_job_in(&dir, &args);
            assert!(out.status.success(), "{}", text(&out.stderr));
            let script = text(&out.stdout);
            for path in [dir_s, ROOT, BIN] {
                assert!(
                    !script.contains(path),
                    "{template} {launcher:?}: {path} in the job\n{script}"
                );
            }
            assert_lines(
                &script,
                &[
                    "CASE=\"cases/film.toml\"",
                    "OUT=\"runs/film\"",
                    "BINARY=\"lhmm-mpi\"",
                ],
            );
        }
    }
    // A program inside the submission directory is named by its relative path; given as
    // an absolute path, or from another current directory with --submit-dir, the same.
    std::fs::create_dir_all(dir.join("bin")).expect("bin");
    std::os::unix::fs::symlink(BIN, dir.join("bin/lhmm-mpi")).expect("symlink");
    let abs_case = dir.join("cases/film.toml");
    let abs_bin = dir.join("bin/lhmm-mpi");
    let abs_out = dir.join("runs/one");
    for (cwd, extra) in [
        (dir.clone(), vec![]),
        (PathBuf::from("/"), vec!["--submit-dir", dir_s]),
    ] {
        let mut args = vec![
            "chain",
            abs_case.to_str().unwrap(),
            "--nodes",
            "1",
            "--binary",
            abs_bin.to_str().unwrap(),
            "--out",
            abs_out.to_str().unwrap(),
        ];
        args.extend_from_slice(&extra);
        let out = render_job_in(&cwd, &args);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let script = text(&out.stdout);
        assert!(!script.contains(dir_s), "{script}");
        assert_lines(
            &script,
            &[
                "CASE=\"cases/film.toml\"",
                "OUT=\"runs/one\"",
                "BINARY=\"bin/lhmm-mpi\"",
            ],
        );
    }
    // --job-binary is written as given (a path of the cluster); so is an absolute --out
    // outside the submission directory, with a note.
    let chain = |extra: &[&str]| {
        let mut args = vec!["chain", "cases/film.toml", "--nodes", "1", "--binary", BIN];
        args.extend_from_slice(extra);
        render_job_in(&dir, &args)
    };
    let out = chain(&["--job-binary", "$HOME/lhmm/lhmm-mpi"]);
    assert_refused(&out, &["--job-binary must not contain"]);
    let out = chain(&[
        "--job-binary",
        "/apps/lhmm/bin/lhmm-mpi",
        "--out",
        "/gpfs/scratch/run1",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let script = text(&out.stdout);
    assert!(
        script.contains("BINARY=\"/apps/lhmm/bin/lhmm-mpi\""),
        "{script}"
    );
    assert!(script.contains("OUT=\"/gpfs/scratch/run1\""), "{script}");
    assert_says(&out, "--out is outside the submission directory");
}

#[test]
fn ntasks_sizes_a_job_below_its_nodes_cores() {
    let fake = FakeCluster::new("ntasks");
    let job = fake.render("marenostrum", &["--ntasks", "40", "--launcher", "mpirun"]);
    let script = std::fs::read_to_string(&job).expect("job");
    assert_lines(
        &script,
        &[
            "#SBATCH --nodes=2",
            "#SBATCH --ntasks=40",
            "#SBATCH --ntasks-per-node=20",
        ],
    );
    let out = fake.run(&job, &[], &JOB, 0, true);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    assert!(
        fake.log("launcher")[0].starts_with("mpirun -n 40 "),
        "{:?}",
        fake.log("launcher")
    );
}

/// The program a job rendered from the crate root runs: the checking binary's path relative
/// to the root if it lies below it, else `lhmm-mpi` from the job's PATH.
fn job_binary() -> String {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    match std::path::Path::new(BIN).strip_prefix(root) {
        Ok(rel) => rel.display().to_string(),
        Err(_) => "lhmm-mpi".to_string(),
    }
}
