//! The `mixlogic` command line.

use clap::{Parser, Subcommand};
use mixlogic::cli::{ComputeFormat, compute_text};
use mixlogic::config::ServeArgs;
use std::path::PathBuf;
use std::process::ExitCode;

/// mimalloc: under load the service allocates and frees response-sized buffers on every
/// worker thread, where glibc's allocator took a third of the CPU time.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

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
    /// Serves the HTTP API until SIGTERM or SIGINT, then finishes the requests in flight.
    Serve(ServeArgs),
    /// Prints the OpenAPI spec of the HTTP API (the content of `openapi/openapi.json`).
    Openapi,
    /// Exits 0 when the service at --addr answers GET /healthz with 200 (for container
    /// HEALTHCHECKs: no curl needed).
    Healthcheck {
        /// Address of the service; an unspecified host (0.0.0.0) is reached on loopback.
        #[arg(long, env = "MIXLOGIC_ADDR", default_value = mixlogic::config::DEFAULT_ADDR)]
        addr: String,
    },
}

fn main() -> ExitCode {
    mixlogic::allocator::keep_freed_memory();
    mixlogic::allocator::use_small_pages();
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
        Command::Serve(args) => match mixlogic::startup::run(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(error) => {
                eprintln!("mixlogic serve: {error}");
                ExitCode::from(1)
            }
        },
        Command::Openapi => match mixlogic::http::openapi_json() {
            Ok(spec) => {
                print!("{spec}");
                ExitCode::SUCCESS
            }
            Err(error) => {
                eprintln!("mixlogic openapi: cannot write the spec: {error}");
                ExitCode::from(1)
            }
        },
        Command::Healthcheck { addr } => match mixlogic::healthcheck::check(&addr) {
            Ok(()) => ExitCode::SUCCESS,
            Err(error) => {
                eprintln!("mixlogic healthcheck: {error}");
                ExitCode::from(1)
            }
        },
    }
}
