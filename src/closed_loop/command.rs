//! The plant's last word on a decrypted command: a command that is not
//! finite is not applied (the held last input is), one outside the
//! system's input limits is saturated, and both are counted. A cloud that
//! lies, or noise that a bound failed to cover, cannot make the plant act
//! beyond what its actuators accept.

/// Checks commands against a system's input limits, holding the last
/// applied input as the fallback.
#[derive(Debug, Clone)]
pub struct CommandGuard {
    limits: Vec<(f64, f64)>,
    fallback: Vec<f64>,
    /// Commands saturated to the limits.
    pub clipped: u64,
    /// Commands not applied (non-finite), replaced by the fallback.
    pub rejected: u64,
}

impl CommandGuard {
    /// A guard for `inputs` inputs under `limits` (empty: no limits); the
    /// fallback before any command is zero.
    pub fn new(limits: Vec<(f64, f64)>, inputs: usize) -> Self {
        CommandGuard {
            limits,
            fallback: vec![0.0; inputs],
            clipped: 0,
            rejected: 0,
        }
    }

    /// The last input applied (zero before any command): what a sample
    /// without a command falls back from (`FlatSystem::safe_input`).
    pub fn held(&self) -> &[f64] {
        &self.fallback
    }

    /// The input to apply for the command `u`.
    pub fn admit(&mut self, u: Vec<f64>) -> Vec<f64> {
        if u.iter().any(|x| !x.is_finite()) {
            self.rejected += 1;
            return self.fallback.clone();
        }
        let mut clipped = false;
        let applied: Vec<f64> = u
            .iter()
            .enumerate()
            .map(|(i, &x)| match self.limits.get(i) {
                Some(&(low, high)) if x < low || x > high => {
                    clipped = true;
                    x.clamp(low, high)
                }
                _ => x,
            })
            .collect();
        if clipped {
            self.clipped += 1;
        }
        self.fallback.clone_from(&applied);
        applied
    }
}
