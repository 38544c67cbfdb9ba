//! `flatcrypt plant SYSTEM --connect tcp/HOST:PORT`: the loop with a remote
//! cloud on the Zenoh link, the physical plant simulated here; writes what
//! `simulate` writes, and the link's numbers in `report.json` → `network`.

use super::link::{LinkArgs, endpoint, seconds};
use super::loop_args::LoopArgs;
use crate::closed_loop::net::{Client, ClientConfig};
use crate::closed_loop::{Mode, SimulateOptions, run_plant};
use crate::flat::FlatSystem;
use crate::flat::systems::{SystemVisitor, visit};
use std::path::PathBuf;
use std::time::Duration;

/// Options of `flatcrypt plant`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Built-in system (see `flatcrypt systems`).
    pub system: String,
    /// The cloud, or a router in front of it, e.g. tcp/127.0.0.1:7447
    /// (repeatable).
    #[arg(long, value_parser = endpoint, required = true)]
    pub connect: Vec<String>,
    /// Mutual TLS and the cloud's name.
    #[command(flatten)]
    pub link: LinkArgs,
    /// The loop.
    #[command(flatten)]
    pub run: LoopArgs,
    /// The worker pool.
    #[command(flatten)]
    pub threads: super::threads::Threads,
    /// Give up on a sample's reply after this many seconds (with
    /// `--pace realtime` the period is the bound).
    #[arg(long, default_value = "5", value_parser = seconds)]
    pub timeout: Duration,
    /// Give up on a session setup (evaluation keys: megabytes) after this
    /// many seconds.
    #[arg(long, default_value = "60", value_parser = seconds)]
    pub setup_timeout: Duration,
    /// Output directory (default out/<system>-plant).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

fn log(line: &str) {
    eprintln!("plant: {line}");
}

pub(super) fn run(a: Args) -> Result<(), Box<dyn std::error::Error>> {
    a.threads.apply()?;
    let info = crate::flat::systems::by_name(&a.system)?;
    let client = Client::connect(ClientConfig {
        request_timeout: a.timeout,
        setup_timeout: a.setup_timeout,
        ..ClientConfig::new(a.link.config(Vec::new(), a.connect.clone()))
    })?;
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
    struct Plant(SimulateOptions, Client);
    impl SystemVisitor for Plant {
        type Output = Result<crate::closed_loop::Simulation, crate::closed_loop::LoopError>;
        fn visit<Sys: FlatSystem + Clone + Send + Sync + 'static>(
            self,
            system: &Sys,
        ) -> Self::Output {
            run_plant(system, &self.0, self.1, log)
        }
    }
    super::stop::on_signal_finish_the_run()?;
    let sim = crate::math::par::install(|| visit(&a.system, Plant(opts, client)))??;
    let r = &sim.report;
    if let (Some(l), Some(n)) = (&r.latency_ms, &r.network) {
        println!(
            "{}: {} samples; sample p50 {:.2} ms, p99 {:.2} ms; round trip p50 {}; setup {} bytes in {:.0} ms; {} deadline misses, {} fallback samples, {} reconnects",
            r.system,
            r.steps,
            l.p50,
            l.p99,
            n.rtt_ms
                .map_or("none".to_string(), |t| format!("{:.2} ms", t.p50)),
            n.setup_bytes,
            n.setup_ms,
            n.deadline_misses,
            n.fallback_samples,
            n.reconnects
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
