//! `emt`: the command-line front end. Wires the library crates together; the only crate that prints.

mod cmd;
mod exit;
mod interrupt;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// EMT: an electromagnetic-transient simulator for power systems and power electronics.
#[derive(Parser)]
#[command(name = "emt", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a SPICE-style netlist and write waveforms (CSV or COMTRADE).
    Sim(cmd::sim::Args),
    /// Frequency scan: the impedance seen at a port of a netlist's network over a frequency grid.
    Scan(cmd::scan::Args),
    /// Design a controller from a plant model (IMC, IMC-PID, Cohen-Coon).
    #[command(subcommand)]
    Design(cmd::design::Design),
    /// FFT/THD analysis of a waveform file (CSV or COMTRADE).
    Thd(cmd::thd::Args),
    /// Run a case file (`cases/*.toml`): a DVR case study or the conical-tank study.
    Run(cmd::run::Args),
    /// Run DVR case files and check their acceptance criteria (exit 1 if any fails).
    Check(cmd::check::Args),
    /// Sweep case parameters over a grid, in parallel (`emt sweep merge DIR` joins shards).
    Sweep(cmd::sweep::Args),
    /// Tune case parameters by particle-swarm optimisation over whole simulations.
    Tune(cmd::tune::Args),
}

/// `emt ... | head` closes standard output early; `println!` then panics. Treat that as a normal, quiet
/// end (as `cat` and `rg` do) instead of printing a panic message.
fn quiet_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let p = info.payload();
        let msg = p
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| p.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.contains("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info)
    }));
}

fn main() -> ExitCode {
    quiet_broken_pipe();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        None => cmd::report::run(),
        Some(Command::Sim(args)) => cmd::sim::run(args),
        Some(Command::Scan(args)) => cmd::scan::run(args),
        Some(Command::Design(d)) => cmd::design::run(d),
        Some(Command::Thd(args)) => cmd::thd::run(args),
        Some(Command::Run(args)) => cmd::run::run(args),
        Some(Command::Check(args)) => cmd::check::run(args),
        Some(Command::Sweep(args)) => cmd::sweep::run(args),
        Some(Command::Tune(args)) => cmd::tune::run(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => e.report(),
    }
}
