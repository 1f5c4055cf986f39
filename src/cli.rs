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
pub enum Command {}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {}
}
