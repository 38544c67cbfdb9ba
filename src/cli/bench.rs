//! `flatcrypt bench`: timings for side-by-side runs with the peer libraries
//! (compare ratios in one session, never absolute times); `--threads 1` for
//! single-threaded peers.

use super::loop_args::LoopArgs;
use crate::ckks::Params;
use crate::ckks::ParamsLiteral;
use crate::ckks::bench;
use crate::closed_loop::{Mode, SimulateOptions, simulate_builtin};

/// What to time.
#[derive(Debug, clap::Subcommand)]
pub enum Which {
    /// Median ms per CKKS operation.
    Ckks {
        /// log2 N.
        #[arg(long, default_value_t = 14)]
        log_n: u32,
        /// Rescalings available (40-bit primes above a 60-bit base, one 60-bit special prime).
        #[arg(long, default_value_t = 2)]
        depth: usize,
        /// Repetitions per operation.
        #[arg(long, default_value_t = 30)]
        reps: usize,
        /// One JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Time only this operation (for profiling).
        #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(bench::OPERATIONS))]
        only: Option<String>,
        /// The worker pool.
        #[command(flatten)]
        threads: super::threads::Threads,
    },
    /// Median and p99 ms of one encrypted closed-loop sample (plant + cloud).
    Loop {
        /// The loop (its horizon is replaced by `--steps` samples).
        #[command(flatten)]
        run: Box<LoopArgs>,
        /// System.
        #[arg(long, default_value = "unicycle")]
        system: String,
        /// Samples to time.
        #[arg(long, default_value_t = 200)]
        steps: usize,
        /// One JSON object.
        #[arg(long)]
        json: bool,
        /// The worker pool.
        #[command(flatten)]
        threads: super::threads::Threads,
    },
}

pub(super) fn run(w: Which) -> Result<(), Box<dyn std::error::Error>> {
    match w {
        Which::Ckks {
            log_n,
            depth,
            reps,
            json,
            only,
            threads,
        } => {
            threads.apply()?;
            let params = Params::new(ParamsLiteral::for_depth(log_n, depth, 40))?;
            let rows = crate::math::par::install(|| bench::run(&params, reps, only.as_deref()))?;
            let simd = crate::math::simd_class::SimdClass::active();
            if json {
                let mut obj: serde_json::Map<String, serde_json::Value> = rows
                    .iter()
                    .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
                    .collect();
                obj.insert("simd".into(), serde_json::json!(simd.name()));
                obj.insert("threads".into(), serde_json::json!(threads.threads));
                println!("{}", serde_json::Value::Object(obj));
            } else {
                println!(
                    "flatcrypt N=2^{log_n} depth={depth} simd={simd} threads={} (median ms)",
                    threads.threads
                );
                for (k, v) in rows {
                    println!("{k:>20} {v:9.3}");
                }
            }
        }
        Which::Loop {
            run,
            system,
            steps,
            json,
            threads,
        } => {
            threads.apply()?;
            let info = crate::flat::systems::by_name(&system)?;
            let mut plan = run.plan_options(info.orders, info.flat_outputs.len())?;
            plan.config.horizon = plan.config.period * steps as f64;
            let opts = SimulateOptions {
                mode: Mode::Encrypted,
                plan,
                out: std::env::temp_dir().join(format!("flatcrypt-bench-{}", std::process::id())),
                quiet: true,
                seed: None,
            };
            let sim = crate::math::par::install(|| simulate_builtin(&system, &opts));
            let _ = std::fs::remove_dir_all(&opts.out);
            let r = sim?.report;
            let (Some(latency), Some(bytes)) = (r.latency_ms, r.bytes_per_step) else {
                return Err("the encrypted run measured no sample".into());
            };
            if json {
                println!(
                    "{}",
                    serde_json::json!({"system": system, "log_n": r.params.log_n, "steps": r.steps,
                        "p50_ms": latency.p50, "p99_ms": latency.p99, "threads": threads.threads,
                        "bytes_up": bytes.up, "bytes_down": bytes.down,
                        "bytes_by_kind": bytes.by_kind})
                );
            } else {
                println!(
                    "{system} encrypted loop, N = 2^{}, {} samples, {} threads: p50 {:.2} ms, p99 {:.2} ms per sample",
                    r.params.log_n, r.steps, threads.threads, latency.p50, latency.p99
                );
            }
        }
    }
    Ok(())
}
