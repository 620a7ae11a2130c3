//! The `mixlogic` command line.

use clap::{Parser, Subcommand};
use mixlogic::cli::{ComputeFormat, compute_text};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "mixlogic",
    version,
    about = "Flight-vehicle mixing-logic (control-allocation) matrices"
)]
struct Arguments {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Computes the mixing logic of one or more request files and prints the results.
    Compute {
        /// Request documents (the v1 JSON contract).
        #[arg(required = true)]
        requests: Vec<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value = "json")]
        format: ComputeFormat,
    },
}

fn main() -> ExitCode {
    let arguments = Arguments::parse();
    match arguments.command {
        Command::Compute { requests, format } => {
            let mut status = ExitCode::SUCCESS;
            for path in requests {
                match std::fs::read(&path) {
                    Ok(bytes) => match compute_text(&bytes, format) {
                        Ok(text) => print!("{text}"),
                        Err(failure) => {
                            eprintln!("{}: {failure}", path.display());
                            status = ExitCode::from(2);
                        }
                    },
                    Err(error) => {
                        eprintln!("{}: cannot read: {error}", path.display());
                        status = ExitCode::from(1);
                    }
                }
            }
            status
        }
    }
}
