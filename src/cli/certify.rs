//! `flatcrypt certify <system>`: Theorem 2's ball, continuous and sampled.

use super::loop_args::LoopArgs;
use crate::closed_loop::certify::{CertifyOptions, certify_system};

/// Options of `flatcrypt certify`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Built-in system.
    pub system: String,
    /// The loop to certify (the same design options as `simulate`).
    #[command(flatten)]
    pub run: LoopArgs,
    /// One JSON object.
    #[arg(long)]
    pub json: bool,
}

pub(super) fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    let info = crate::flat::systems::by_name(&a.system)?;
    let cert = certify_system(&CertifyOptions {
        system: a.system,
        plan: a.run.plan_options(info.orders, info.flat_outputs.len())?,
    })?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&cert)?);
    } else {
        print!("{}", cert.to_text());
    }
    Ok(())
}
