//! `flatcrypt plant SYSTEM --connect tcp/HOST:PORT`: the loop with a remote
//! cloud, the physical plant simulated here; writes what `simulate` writes.

use super::endpoint::{Endpoint, parse};
use super::loop_args::LoopArgs;
use crate::closed_loop::transport::{DEFAULT_MAX_FRAME, Tcp};
use crate::closed_loop::{Mode, SimulateOptions, run_plant};
use crate::flat::FlatSystem;
use crate::flat::systems::{SystemVisitor, visit};
use std::net::TcpStream;
use std::path::PathBuf;
use std::time::Duration;

/// Options of `flatcrypt plant`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Built-in system (see `flatcrypt systems`).
    pub system: String,
    /// The cloud, e.g. tcp/127.0.0.1:7447.
    #[arg(long, value_parser = parse)]
    pub connect: Endpoint,
    /// The loop.
    #[command(flatten)]
    pub run: LoopArgs,
    /// The worker pool.
    #[command(flatten)]
    pub threads: super::threads::Threads,
    /// Give up on a connection or a reply after this many seconds.
    #[arg(long, default_value_t = 10.0)]
    pub timeout: f64,
    /// Output directory (default out/<system>-plant).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub(super) fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    a.threads.apply()?;
    let info = crate::flat::systems::by_name(&a.system)?;
    let timeout = Duration::try_from_secs_f64(a.timeout)
        .map_err(|_| format!("--timeout {}: not a duration", a.timeout))?;
    let stream = TcpStream::connect_timeout(&a.connect.0, timeout)?;
    let link = Tcp::from_stream(stream, DEFAULT_MAX_FRAME)?;
    link.set_read_timeout(Some(timeout))?;
    let opts = SimulateOptions {
        mode: Mode::Encrypted,
        plan: a.run.plan_options(info.orders, info.flat_outputs.len())?,
        out: a
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-plant", a.system))),
        quiet: a.quiet,
        seed: None,
    };
    struct Plant(SimulateOptions, Tcp);
    impl SystemVisitor for Plant {
        type Output = Result<crate::closed_loop::Simulation, crate::closed_loop::LoopError>;
        fn visit<Sys: FlatSystem + Clone + Send + Sync + 'static>(
            self,
            system: &Sys,
        ) -> Self::Output {
            run_plant(system, &self.0, self.1)
        }
    }
    let sim = crate::math::par::install(|| visit(&a.system, Plant(opts, link)))??;
    let r = &sim.report;
    if let (Some(l), Some(n)) = (&r.latency_ms, &r.network) {
        println!(
            "{}: {} samples; sample p50 {:.2} ms, p99 {:.2} ms; round trip p50 {:.2} ms; setup {} bytes in {:.0} ms",
            r.system, r.steps, l.p50, l.p99, n.rtt_ms.p50, n.setup_bytes, n.setup_ms
        );
    }
    for f in &sim.files {
        println!("wrote {}", f.display());
    }
    if let Some(c) = &sim.report.commands
        && c.commands_clipped + c.commands_rejected > 0
    {
        eprintln!(
            "warning: {} decrypted commands saturated to the input limits, {} not finite and replaced by the held input",
            c.commands_clipped, c.commands_rejected
        );
    }
    Ok(())
}
