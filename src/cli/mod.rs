//! The `flatcrypt` command line: one module per subcommand.

#![warn(missing_docs)]

mod bench;
mod certify;
#[cfg(feature = "net")]
mod cloud;
#[cfg(feature = "net")]
mod link;
mod loop_args;
mod params;
#[cfg(feature = "net")]
mod plant;
#[cfg(feature = "net")]
mod router;
mod simulate;
mod stop;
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
    #[cfg(feature = "net")]
    Cloud(cloud::Args),
    /// Run the loop with a remote cloud, the plant simulated here.
    #[cfg(feature = "net")]
    Plant(plant::Args),
    /// Forward between plants and clouds on other machines (a Zenoh router).
    #[cfg(feature = "net")]
    Router(router::Args),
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
        #[cfg(feature = "net")]
        Command::Cloud(a) => cloud::run(a),
        #[cfg(feature = "net")]
        Command::Plant(a) => plant::run(a),
        #[cfg(feature = "net")]
        Command::Router(a) => router::run(a),
    }
}
