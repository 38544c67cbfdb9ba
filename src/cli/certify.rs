//! `flatcrypt certify <system>`: Theorem 2's ball, continuous and sampled.

use super::simulate::params_choice;
use crate::closed_loop::certify::{CertifyOptions, certify_system};
use crate::control::Integrator;

/// Options of `flatcrypt certify`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Built-in system.
    pub system: String,
    /// seed or auto.
    #[arg(long, default_value = "seed")]
    pub params: String,
    /// Sample period in seconds.
    #[arg(long, default_value_t = 0.01)]
    pub period: f64,
    /// Cloud observer integrator.
    #[arg(long, default_value = "euler")]
    pub integrator: Integrator,
    /// log2 of the CKKS scale Δ.
    #[arg(long, default_value_t = crate::ckks::DEFAULT_LOG_SCALE)]
    pub scale: u32,
    /// One JSON object.
    #[arg(long)]
    pub json: bool,
}

pub(super) fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    let cert = certify_system(&CertifyOptions {
        system: a.system,
        params: params_choice(&a.params)?,
        period: a.period,
        integrator: a.integrator,
        log_scale: a.scale,
    })?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&cert)?);
    } else {
        print!("{}", cert.to_text());
    }
    Ok(())
}
