//! `lhmm-mpi CASE.toml [--out DIR] [--set key.path=value]... [--check] [--restart FILE|latest]
//! [--force] [--keys]`
//!
//! Exit codes: 0 success, 2 bad input (case or command line), 3 numerical stop,
//! 4 I/O or parallel failure, 5 stopped by SIGTERM/SIGUSR1 after writing a checkpoint.

use clap::Parser;
use lhmm::io::case::SceneKind;
use lhmm::io::cli::Cli;
use lhmm::parallel::World;
use lhmm::scene::{self, RunOptions};
use lhmm::{Error, Result};
use std::io::Write;

fn main() {
    let cli = Cli::parse();
    if cli.keys {
        print!("{}", lhmm::io::reference::markdown());
        return;
    }
    let code = match lhmm::parallel::init() {
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
        Ok(world) => {
            init_logger(world.rank());
            let code = match run(&cli, &world) {
                Ok(()) => 0,
                Err(e) => end(&e, &world),
            };
            drop(world); // MPI_Finalize before exiting
            code
        }
    };
    std::process::exit(code);
}

/// Load the case, then check or run it.
fn run(cli: &Cli, world: &World) -> Result<()> {
    let path = cli.case_path()?;
    let (case, resolved_case_toml) = lhmm::io::load_case(path, &cli.sets)?;
    if world.rank() == 0 {
        let macroscale = matches!(case.scene, SceneKind::Channel | SceneKind::Tensile);
        let size = if macroscale {
            "macroscale".to_string()
        } else {
            format!(
                "{} particles x {} replicas",
                case.box_.cells.iter().product::<usize>(),
                case.run.replicas
            )
        };
        log::info!(
            "case {}: scene {:?}, dim {}, {size}, {} ranks",
            path.display(),
            case.scene,
            case.dim,
            world.size()
        );
    }
    if cli.check {
        let plan = scene::plan(&case, &scene::memory::Machine::probe(world))?;
        let restart = cli
            .restart
            .as_deref()
            .map(|arg| {
                let out = cli.out_dir()?;
                scene::checkpoints::check_restart(&case, &out, &resolved_case_toml, arg, cli.force)
            })
            .transpose()?;
        if world.rank() == 0 {
            print!("{plan}");
            restart.iter().for_each(|line| println!("{line}"));
            println!("case OK");
        }
        return Ok(());
    }
    let opts = RunOptions {
        out_dir: cli.out_dir()?,
        resolved_case_toml,
        restart: cli.restart.clone(),
        force: cli.force,
    };
    if world.rank() == 0 {
        log::info!("output directory {}", opts.out_dir.display());
    }
    scene::run(&case, &opts, world)
}

/// The exit code of a failed run, its message printed once. Input errors are found alike
/// on every rank, and a stop on a signal is decided together: rank 0 prints them. A failure
/// shared at an agreement point is printed by the lowest failing rank only (the others
/// hold [`Error::Relayed`]). Two kinds end the job at once instead of through MPI_Finalize: a
/// failure no other rank knows of (the others may wait for this rank for ever), and any
/// I/O failure (exit 4): after a failed write HDF5's own cleanup at MPI_Finalize can crash
/// (exit 139 instead of 4).
fn end(e: &Error, world: &World) -> i32 {
    let (rank, alone) = (world.rank(), world.size() == 1);
    let shared = lhmm::error::is_shared();
    // Found alike on every rank, without an agreement.
    let alike = !shared && matches!(e, Error::Case { .. } | Error::Interrupted(_));
    match (e.exit_code(), shared || alike || alone) {
        (4, true) => {
            lhmm::error::end_job_shared(e.clone(), || world.barrier());
        }
        (_, false) => lhmm::error::end_job(e),
        _ => {}
    }
    match e {
        Error::Relayed { .. } => {}
        _ if alike && rank != 0 => {}
        Error::Case { .. } | Error::Interrupted(_) => lhmm::error::say(&format!("error: {e}")),
        _ if alone => lhmm::error::say(&format!("error: {e}")),
        _ => lhmm::error::say(&format!("error (rank {rank}): {e}")),
    }
    e.exit_code()
}

/// Log to stderr at `info` unless RUST_LOG says otherwise; each line starts `[rN LEVEL]`.
fn init_logger(rank: usize) {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info"))
        .format(move |buf, record| writeln!(buf, "[r{rank} {}] {}", record.level(), record.args()))
        .init();
}
