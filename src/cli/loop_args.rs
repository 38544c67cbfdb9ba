//! The loop options every loop-running subcommand shares (`simulate`,
//! `certify`, `bench loop`), turned into the library's [`PlanOptions`]. The
//! defaults are the library's own.

use crate::ckks::DEFAULT_LOG_SCALE;
use crate::closed_loop::fleet::{DEFAULT_RECORDED_ROBOTS, Fleet};
use crate::closed_loop::layout::Packing;
use crate::closed_loop::output::record::Selection;
use crate::closed_loop::params::ParamsChoice;
use crate::closed_loop::{CkksOptions, Design, LoopConfig, ObserverInit, Pace, PlanOptions};
use crate::control::{ChainPoles, Integrator, real_poles};
use crate::flat::Reference;
use crate::flat::references::WaypointError;
use crate::scalar::Decryption;

fn defaults() -> LoopConfig {
    LoopConfig::default()
}

/// The reference trajectories the command line offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReferenceArg {
    /// The paper's circle.
    Circle,
    /// A figure eight.
    Eight,
    /// Rest to rest, 0 → 1 in every flat output over 10 s.
    Rest,
}

/// How the plant decrypts the cloud's replies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DecryptArg {
    /// Noise-flooded (IND-CPA-D; 30 statistical bits, 2^16 decryptions per key).
    Flooded,
    /// Exact, as in the paper: INSECURE once commands are observable.
    Unflooded,
}

/// Options of the loop, shared by the subcommands that plan one.
#[derive(Debug, Clone, clap::Args)]
pub struct LoopArgs {
    /// Simulated time in seconds; `inf` runs until SIGINT/SIGTERM (one mode,
    /// rows streamed to trajectory.csv, the report written for what ran).
    #[arg(long, default_value_t = defaults().horizon)]
    pub horizon: f64,
    /// Sample period in seconds.
    #[arg(long, default_value_t = defaults().period)]
    pub period: f64,
    /// Samples as fast as possible, or one per period of wall-clock time
    /// with the period as each reply's deadline (a sample without a reply
    /// by then runs on the fallback input).
    #[arg(long, value_enum, default_value_t = defaults().pace)]
    pub pace: Pace,
    /// Observer integrator on the cloud.
    #[arg(long, value_enum, default_value_t = defaults().integrator)]
    pub integrator: Integrator,
    /// Observer start.
    #[arg(long, value_enum, default_value_t = defaults().observer_init)]
    pub observer_init: ObserverInit,
    /// CKKS ring: the paper's N = 2^14, or the smallest secure one for the depth.
    #[arg(long, value_enum, default_value_t = ParamsChoice::default())]
    pub params: ParamsChoice,
    /// Flat-output reference.
    #[arg(long, value_enum, default_value_t = ReferenceArg::Circle)]
    pub reference: ReferenceArg,
    /// Reference from sampled waypoints instead: CSV rows `t, z1, z2, …`
    /// (an optional header), smoothed to the derivatives the chains need.
    #[arg(long, conflicts_with = "reference")]
    pub reference_file: Option<std::path::PathBuf>,
    /// log2 of the CKKS scale Δ (scaling primes of as many bits).
    #[arg(long, default_value_t = DEFAULT_LOG_SCALE)]
    pub scale: u32,
    /// How the plant decrypts what the cloud returns.
    #[arg(long, value_enum, default_value_t = DecryptArg::Flooded)]
    pub decrypt: DecryptArg,
    /// Gains known to the cloud in the clear instead of encrypted.
    #[arg(long)]
    pub clear_gains: bool,
    /// How a sample is laid out in ciphertexts: one per sample each way
    /// (regions), one per field (lanes) or one per scalar (per-value).
    #[arg(long, value_enum, default_value_t = Packing::default())]
    pub packing: Packing,
    /// Fractional bits of the quantized run.
    #[arg(long, default_value_t = defaults().frac_bits)]
    pub frac_bits: u32,
    /// Feedback poles: one list as long as a chain's order for every chain
    /// (e.g. `--controller-poles=-1,-3`), or one list per chain separated by
    /// `;`. Default: −1,−3 for order 2, −1,…,−γ otherwise.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_pole_lists)]
    pub controller_poles: Option<PoleLists>,
    /// Observer poles, as `--controller-poles`. Default: −4,−6 for order 2,
    /// −4,…,−(3+γ) otherwise.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_pole_lists)]
    pub observer_poles: Option<PoleLists>,
    /// Initial plant state, comma-separated in the system's state order
    /// (`flatcrypt systems`). Default: the system's own.
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',')]
    pub x0: Option<Vec<f64>>,
    /// The observer's start ẑ(0), comma-separated stacked chains (z1, ż1,
    /// …, z2, …). Default: from `--observer-init`.
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',')]
    pub observer_start: Option<Vec<f64>>,
    /// Robots of the system in the same ciphertexts (a fleet): robot 0 is
    /// the loop above, every other one follows the reference moved, scaled
    /// and shifted in time by seeded amounts (docs/fleets.md).
    #[arg(long, default_value_t = 1)]
    pub robots: usize,
    /// Seed of the robots' references and initial states.
    #[arg(long, default_value_t = 0)]
    pub fleet_seed: u64,
    /// Robots whose rows trajectory.csv gets: a count (the first N), a
    /// comma-separated list of indices (`0,5,17`; one index as `5,`), or
    /// `all`. Default: the first 16.
    #[arg(long, value_parser = parse_selection)]
    pub record_robots: Option<Selection>,
}

fn parse_selection(s: &str) -> Result<Selection, String> {
    let s = s.trim();
    if s == "all" {
        return Ok(Selection::All);
    }
    let index = |p: &str| {
        p.trim()
            .parse::<usize>()
            .map_err(|_| format!("{p:?} is not a robot index or count (or `all`)"))
    };
    if !s.contains(',') {
        return index(s).map(Selection::First);
    }
    s.split(',')
        .filter(|p| !p.trim().is_empty())
        .map(index)
        .collect::<Result<Vec<_>, _>>()
        .map(Selection::Robots)
}

/// Real pole lists, one per chain or one for all.
#[derive(Debug, Clone, PartialEq)]
pub struct PoleLists(pub Vec<Vec<f64>>);

fn parse_pole_lists(s: &str) -> Result<PoleLists, String> {
    let lists = s
        .split(';')
        .map(|list| {
            list.split(',')
                .map(|p| {
                    let p = p.trim();
                    match p.parse::<f64>() {
                        Ok(x) if x.is_finite() => Ok(x),
                        _ => Err(format!("{p:?} is not a finite real pole")),
                    }
                })
                .collect::<Result<Vec<f64>, String>>()
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(PoleLists(lists))
}

impl LoopArgs {
    /// The plan options these arguments describe; `orders` are the chain
    /// orders of the system (for the default poles of a chain whose other
    /// list was given, and the smoothness a waypoint reference needs).
    pub fn plan_options(
        &self,
        orders: &[usize],
        flat_outputs: usize,
    ) -> Result<PlanOptions, WaypointError> {
        let reference = match &self.reference_file {
            Some(path) => {
                Reference::from_csv_file(path, orders.iter().copied().max().unwrap_or(1))?
            }
            None => reference(self.reference, flat_outputs),
        };
        Ok(PlanOptions {
            config: LoopConfig {
                horizon: self.horizon,
                period: self.period,
                pace: self.pace,
                integrator: self.integrator,
                observer_init: self.observer_init,
                reference,
                initial_state: self.x0.clone(),
                initial_estimate: self.observer_start.clone(),
                encrypted_gains: !self.clear_gains,
                frac_bits: self.frac_bits,
                packing: self.packing,
                decryption: match self.decrypt {
                    DecryptArg::Flooded => Decryption::default(),
                    DecryptArg::Unflooded => Decryption::UnfloodedInsecure,
                },
                ..defaults()
            },
            design: self.design(orders),
            fleet: Fleet {
                record: self
                    .record_robots
                    .clone()
                    .unwrap_or(Selection::First(DEFAULT_RECORDED_ROBOTS)),
                ..Fleet::new(self.robots, self.fleet_seed)
            },
            ckks: CkksOptions {
                ring: self.params,
                log_scale: self.scale,
            },
        })
    }

    fn design(&self, orders: &[usize]) -> Design {
        if self.controller_poles.is_none() && self.observer_poles.is_none() {
            return Design::DefaultPoles;
        }
        // The list for chain i: its own, the shared one, or the default.
        let pick = |lists: &Option<PoleLists>, i: usize, default: &dyn Fn() -> Vec<f64>| match lists
        {
            Some(PoleLists(l)) if l.len() == 1 => l[0].clone(),
            Some(PoleLists(l)) => l.get(i).cloned().unwrap_or_default(),
            None => default(),
        };
        let chains = match (&self.controller_poles, &self.observer_poles) {
            (Some(PoleLists(a)), _) if a.len() > 1 => a.len(),
            (_, Some(PoleLists(b))) if b.len() > 1 => b.len(),
            _ => orders.len(),
        };
        Design::Poles(
            (0..chains)
                .map(|i| {
                    let order = orders.get(i).copied().unwrap_or(0);
                    let default = crate::closed_loop::config::default_poles(order);
                    let re = |p: &[crate::control::Pole]| p.iter().map(|z| z.re).collect();
                    ChainPoles {
                        feedback: real_poles(&pick(&self.controller_poles, i, &|| {
                            re(&default.feedback)
                        })),
                        observer: real_poles(&pick(&self.observer_poles, i, &|| {
                            re(&default.observer)
                        })),
                    }
                })
                .collect(),
        )
    }
}

fn reference(r: ReferenceArg, flat_outputs: usize) -> Reference {
    match r {
        ReferenceArg::Circle => Reference::paper_circle(),
        ReferenceArg::Eight => Reference::figure_eight([0.0, 0.0], 1.0, 0.5),
        ReferenceArg::Rest => Reference::rest_to_rest(
            vec![0.0; flat_outputs],
            vec![1.0; flat_outputs],
            0.0,
            10.0,
            4,
        ),
    }
}
