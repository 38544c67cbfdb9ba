//! The `flatcrypt` command line: one module per subcommand.

#![warn(missing_docs)]

mod bench;
mod certify;
mod cloud;
mod endpoint;
mod loop_args;
mod params;
mod plant;
mod simulate;
mod threads;

use clap::{Parser, Subcommand};

/// Encrypted control of differentially flat systems.
#[derive(Debug, Parser)]
#[command(name = "flatcrypt", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the sampled encrypted loop and write trajectory, figures and report.
    Simulate(simulate::Args),
    /// List the built-in flat systems.
    Systems,
    /// Check a CKKS parameter set and print its security level.
    Params(params::Args),
    /// Time CKKS operations or the closed loop.
    #[command(subcommand)]
    Bench(bench::Which),
    /// Compute the practical-stability certificate (Theorem 2).
    Certify(certify::Args),
    /// Serve plant sessions over the network (evaluation keys only).
    Cloud(cloud::Args),
    /// Run the loop with a remote cloud, the plant simulated here.
    Plant(plant::Args),
}

/// Runs the parsed command line; the error is printed by `main`.
pub fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Systems => {
            print!("{}", crate::flat::systems::describe_all());
            Ok(())
        }
        Command::Params(a) => params::run(a),
        Command::Bench(w) => bench::run(w),
        Command::Certify(a) => certify::run(a),
        Command::Cloud(a) => cloud::run(a),
        Command::Plant(a) => plant::run(a),
    }
}
