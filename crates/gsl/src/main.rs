use clap::{Parser, Subcommand};
use gsl::commands::{bench, env, features, partition, pretrain, render, run, train};
use std::process::ExitCode;

/// Generalist–Specialist Learning with point-cloud feature-based task partitioning.
#[derive(Debug, Parser)]
#[command(name = "gsl", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The whole GSL-PCD pipeline in a run directory (resumes an existing one).
    Run(run::RunArgs),
    /// The paper's comparison of partitions over seeds, with controls and intervals.
    Experiment(run::ExperimentArgs),
    /// Train one specialist of a run (what a Slurm array task runs).
    Specialist(run::SpecialistArgs),
    /// Write report.md and plots for a run directory (finished or still running).
    Report {
        /// The run directory.
        dir: std::path::PathBuf,
    },
    /// Split variations into k groups by their features (random, k-means or balanced).
    Partition(partition::PartitionArgs),
    /// The TurnFaucet suite: list, info, spec, render, export, rollout.
    Env(env::EnvArgs),
    /// Point-cloud features of every object, for `gsl partition`.
    Features(features::FeaturesArgs),
    /// Pre-train the PointNet++ encoder on the procedural shape corpus.
    PretrainEncoder(pretrain::PretrainArgs),
    /// Train a policy with PPO (Pendulum or the faucet suite).
    Train(train::TrainArgs),
    /// Per-variation success rates of a trained faucet policy.
    Eval(train::EvalArgs),
    /// Watch a policy (a checkpoint, the expert or random actions) on one faucet: an animated GIF.
    Render(render::RenderArgs),
    /// Measure the speed of our hot paths.
    Bench(bench::BenchArgs),
}

fn main() -> ExitCode {
    // Like any Unix filter: `gsl env list | head` ends quietly when the reader goes away,
    // instead of panicking on a broken pipe (Rust ignores SIGPIPE by default).
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of one signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run(args) => run::run(args),
        Command::Experiment(args) => run::experiment(args),
        Command::Specialist(args) => run::specialist(args),
        Command::Report { dir } => gsl::report::write(dir).and_then(|_| {
            Ok(gsl::outln!("wrote {}", dir.join(gsl::pipeline::layout::REPORT_FILE).display())?)
        }),
        Command::Partition(args) => partition::run(args),
        Command::Env(args) => env::run(args),
        Command::Features(args) => features::run(args),
        Command::PretrainEncoder(args) => pretrain::run(args),
        Command::Train(args) => train::run_train(args),
        Command::Eval(args) => train::run_eval(args),
        Command::Render(args) => render::run(args),
        Command::Bench(args) => bench::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if matches!(e.downcast_ref::<gsl::Error>(), Some(gsl::Error::Stdout(_))) => {
            // Nowhere to print to: say so once, on stderr, and fail.
            eprintln!("gsl: {e}");
            ExitCode::from(1)
        }
        Err(e) => {
            // One line: the whole context chain, outermost first.
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
