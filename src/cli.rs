//! The command-line interface: one subcommand, one library call. Subcommands
//! read and write the same JSON as the HTTP API (SPEC §9).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Pedestrian path planning around a dangerous obstacle.
#[derive(Debug, Parser)]
#[command(name = "pedplan", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Serve the HTTP API (SPEC §9) on the models of a folder.
    Serve(crate::server::config::ServeArgs),
    /// Print the OpenAPI 3.1 document of the HTTP API (`pedplan openapi > openapi/openapi.json`).
    Openapi,
    /// Exit 0 when a running server answers `GET /healthz` with 200 (for container health checks).
    Healthcheck(crate::server::config::HealthcheckArgs),
}

/// Prints an error with its causes and turns it into exit code 1.
fn report(result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Serve(args) => report(crate::server::serve(args)),
        Command::Openapi => {
            print!("{}", crate::server::openapi::document_json());
            ExitCode::SUCCESS
        }
        Command::Healthcheck(args) => report(crate::server::healthcheck(&args)),
    }
}
