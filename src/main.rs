//! `mdrl`: the one command line of the project. Each verb lives in `commands/`.
#![forbid(unsafe_code)]

mod cli;
mod commands;
mod evaluation;
mod log_clock;
mod progress;
mod report;
mod stats;
mod sweep;
mod world_arg;

use std::process::ExitCode;

use clap::Parser;

use crate::cli::{Cli, Command};

fn main() -> ExitCode {
    // Training allocates and frees megabyte buffers every update; keep them for reuse.
    mdrl_learn::allocator::keep_freed_memory();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(error) => return cli::report_usage_error(error),
    };
    let result = match cli.command {
        Command::Worlds(args) => commands::worlds::run(args),
        Command::Sense(args) => commands::sense::run(args),
        Command::Sim(args) => commands::sim::run(args),
        Command::Train(args) => commands::train::run(args),
        Command::Eval(args) => commands::eval::run(args),
        Command::Plot(args) => commands::plot::run(args),
        Command::Sweep(args) => commands::sweep::run(args),
        Command::SweepTask(args) => commands::sweep_task::run(args),
        Command::Report(args) => commands::report::run(args),
        Command::Serve(args) => commands::serve::run(args),
        Command::Robot(args) => commands::robot::run(args),
        Command::Emulate(args) => commands::emulate::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}
