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
                Err(e) => {
                    report(&e, world.rank());
                    e.exit_code()
                }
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
        if world.rank() == 0 {
            print!("{plan}");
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

/// Input errors are detected identically on every rank, so only rank 0 reports them;
/// other errors may be local to a rank, so every rank reports those.
fn report(e: &Error, rank: usize) {
    match (e, rank) {
        (_, 0) => eprintln!("error: {e}"),
        (Error::Case { .. }, _) => {}
        _ => eprintln!("error (rank {rank}): {e}"),
    }
}

/// Log to stderr at `info` unless RUST_LOG says otherwise; each line starts `[rN LEVEL]`.
fn init_logger(rank: usize) {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info"))
        .format(move |buf, record| writeln!(buf, "[r{rank} {}] {}", record.level(), record.args()))
        .init();
}
