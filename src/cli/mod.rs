//! The `flatcrypt` command line: one module per subcommand.

use clap::{Parser, Subcommand};

/// Encrypted control of differentially flat systems.
#[derive(Debug, Parser)]
#[command(name = "flatcrypt", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {}

/// Runs the parsed command line; the error is printed by `main`.
pub fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {}
}
