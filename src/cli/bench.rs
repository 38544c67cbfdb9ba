//! `flatcrypt bench`: single-threaded timings for side-by-side runs with
//! ../shared/bench/ (compare ratios in one session, never absolute times).

use super::simulate::params_choice;
use crate::ckks::Params;
use crate::ckks::ParamsLiteral;
use crate::ckks::bench;
use crate::closed_loop::LoopConfig;
use crate::closed_loop::params::ParamsChoice;
use crate::closed_loop::simulate::{Mode, SimulateOptions, simulate};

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
    },
    /// Median and p99 ms of one encrypted closed-loop sample (plant + cloud).
    Loop {
        /// seed (N = 2^14) or auto.
        #[arg(long, default_value = "seed")]
        params: String,
        /// System.
        #[arg(long, default_value = "unicycle")]
        system: String,
        /// Samples to time.
        #[arg(long, default_value_t = 200)]
        steps: usize,
        /// One JSON object.
        #[arg(long)]
        json: bool,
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
        } => {
            let params = Params::new(ParamsLiteral::for_depth(log_n, depth, 40))?;
            let rows = bench::run(&params, reps, only.as_deref())?;
            let simd = crate::math::simd_class::SimdClass::active();
            if json {
                let mut obj: serde_json::Map<String, serde_json::Value> = rows
                    .iter()
                    .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
                    .collect();
                obj.insert("simd".into(), serde_json::json!(simd.name()));
                println!("{}", serde_json::Value::Object(obj));
            } else {
                println!(
                    "flatcrypt N=2^{log_n} depth={depth} simd={simd} (median ms, single thread)"
                );
                for (k, v) in rows {
                    println!("{k:>20} {v:9.3}");
                }
            }
        }
        Which::Loop {
            params,
            system,
            steps,
            json,
        } => {
            let choice: ParamsChoice = params_choice(&params)?;
            let period = 0.01;
            let opts = SimulateOptions {
                system: system.clone(),
                mode: Mode::Encrypted,
                config: LoopConfig {
                    horizon: period * steps as f64,
                    period,
                    ..LoopConfig::default()
                },
                params: choice,
                log_scale: 40,
                out: std::env::temp_dir().join(format!("flatcrypt-bench-{}", std::process::id())),
                quiet: true,
                seed: None,
            };
            let sim = simulate(&opts)?;
            let _ = std::fs::remove_dir_all(&opts.out);
            let r = sim.report;
            if json {
                println!(
                    "{}",
                    serde_json::json!({"system": system, "log_n": r.params.log_n, "steps": r.steps,
                        "p50_ms": r.latency_ms.p50, "p99_ms": r.latency_ms.p99,
                        "bytes_up": r.bytes_per_step.up, "bytes_down": r.bytes_per_step.down})
                );
            } else {
                println!(
                    "{system} encrypted loop, N = 2^{}, {} samples: p50 {:.2} ms, p99 {:.2} ms per sample",
                    r.params.log_n, r.steps, r.latency_ms.p50, r.latency_ms.p99
                );
            }
        }
    }
    Ok(())
}
