//! `testlung`: the command line of the mechatronic test lung. Glue only —
//! every physical and numerical component lives in the `testlung` library.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use testlung::experiment::Experiment;

use testlung_runtime::{analyze, couple, identify, patients, run, simulate, sweep, synthesize};

#[derive(Parser)]
#[command(name = "testlung", version, about = "Mechatronic test lung with spontaneous breathing: simulation, experiments, synthesis, identification, hardware runtime")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the closed loop on the virtual rig and write trace, metrics and plots
    /// (with --ventilator: coupled to the reference ventilator, plus the per-breath analysis).
    Simulate(couple::SimulateArgs),
    /// Run one of the paper's experiments and write a report next to the paper's numbers.
    Experiment {
        #[command(subcommand)]
        which: ExperimentCmd,
    },
    /// Synthesize the H∞ loop-shaping controller and print the design report.
    Synthesize(synthesize::SynthesizeArgs),
    /// Fit m, d, k (and optionally friction and an offset force) to a recorded identification run.
    Identify(identify::IdentifyArgs),
    /// Run the test lung against hardware (or the simulated backend) at a fixed rate.
    Run(run::RunArgs),
    /// Emulate a UDP I/O bridge with the virtual rig (for testing `run --backend udp`).
    BridgeSim(run::BridgeSimArgs),
    /// Analyze a recorded trace breath by breath: ventilator and patient metrics, asynchrony (writes breaths.csv, summary.json).
    Analyze(analyze::AnalyzeArgs),
    /// Run a grid of parameter sets (patients, ventilator settings, rig perturbations, seeds) in parallel; one summary row per run.
    Sweep(sweep::SweepArgs),
    /// List the patient presets (with --plot DIR: draw one breath of every effort shape).
    Patients(patients::PatientsArgs),
    /// Print every configuration key, [runtime…] included, with its default value, unit and range (a valid config file).
    Config,
}

#[derive(Subcommand)]
enum ExperimentCmd {
    /// 300 s against the lung model with the paper's settings (section III-B, Fig. 9/10).
    LungModel(simulate::CommonArgs),
    /// A 60 s window of a recorded flow, scaled by 1/3 (Fig. 11).
    Replay(simulate::ReplayArgs),
    /// The identification protocol of section II-C on the virtual rig, then the fit (Table I, Fig. 4/8).
    Identification(identify::IdentificationExperimentArgs),
}

fn main() -> ExitCode {
    testlung_runtime::ignore_file_size_signal();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(a) => couple::simulate(a),
        Command::Experiment { which: ExperimentCmd::LungModel(a) } => simulate::experiment(Experiment::LungModel, a, None),
        Command::Experiment { which: ExperimentCmd::Replay(r) } => simulate::experiment(Experiment::Replay, &r.common, Some(r)),
        Command::Experiment { which: ExperimentCmd::Identification(a) } => identify::run_experiment(a),
        Command::Synthesize(a) => synthesize::run(a),
        Command::Identify(a) => identify::run_identify(a),
        Command::Run(a) => run::run(a),
        Command::BridgeSim(a) => run::bridge_sim(a),
        Command::Analyze(a) => analyze::run(a),
        Command::Patients(a) => patients::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Config => {
            let defaults = testlung::params::Params::default();
            let text = testlung::config::to_toml(&defaults) + &run::keys::to_toml(&run::RuntimeSection::default(), &defaults);
            // A closed pipe (`testlung config | head`) is not an error.
            let _ = std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes());
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", testlung_runtime::error_line(&e));
            ExitCode::from(2)
        }
    }
}
