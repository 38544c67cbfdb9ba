//! `--threads N`, shared by the programs that run samples.

use crate::math::par;

/// The worker pool's size.
#[derive(Debug, Clone, clap::Args)]
pub struct Threads {
    /// Threads for one operation's independent work (RNS limbs, ciphertext
    /// parts); results are the same for every count (default: every core).
    #[arg(long, default_value_t = par::cores())]
    pub threads: usize,
}

impl Threads {
    /// Sizes the pool; call before any CKKS work, then run the work through
    /// [`par::install`].
    pub fn apply(&self) -> Result<(), par::ParError> {
        par::set_threads(self.threads)
    }
}
