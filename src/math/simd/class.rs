//! Which kernel class runs: the run-time switch over our SIMD kernels.
//!
//! A [`SimdClass`] is a capability level: `Portable` (the scalar oracle
//! kernels only), `Avx2` (x86-64-v3) and `Avx512` (F + DQ; the IFMA, BW and
//! VBMI kernels inside it check those features too). The class in force on
//! a thread is the one set by [`SimdClass::scope`] around the call, else the
//! process default: `FLATCRYPT_SIMD=portable|avx2|avx512` if set, else the
//! best this CPU has. A class is only ever in force where the CPU has it, so
//! a kernel that checks `active` may run its `#[target_feature]` code.
//!
//! NTT plans pick their kernel when they are built ([`crate::math::ntt`]),
//! so parameters built inside a scope keep that scope's class.

use std::cell::Cell;
use std::sync::atomic::{AtomicU8, Ordering};

/// A kernel capability level, ordered from the least to the most demanding.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SimdClass {
    /// The portable kernels (also the oracle the others are tested against).
    Portable,
    /// AVX2 + FMA + BMI2 (x86-64-v3).
    Avx2,
    /// AVX-512 F + DQ (IFMA, BW and VBMI kernels where the CPU has those).
    Avx512,
}

/// Why a class could not be put in force.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SimdError {
    /// The name is none of `portable`, `avx2`, `avx512`.
    #[error("unknown SIMD class {name:?} (expected portable, avx2 or avx512)")]
    Unknown {
        /// The name given.
        name: String,
    },
    /// This CPU lacks the features of the class asked for.
    #[error("this CPU cannot run SIMD class {requested} (the best it has is {best})")]
    Unsupported {
        /// The class asked for.
        requested: SimdClass,
        /// The best class this CPU has.
        best: SimdClass,
    },
}

/// The environment variable that sets the process default.
pub const ENV_VAR: &str = "FLATCRYPT_SIMD";

impl SimdClass {
    /// Every class, least demanding first.
    pub const ALL: [SimdClass; 3] = [SimdClass::Portable, SimdClass::Avx2, SimdClass::Avx512];

    /// The name `FLATCRYPT_SIMD` takes.
    pub fn name(self) -> &'static str {
        match self {
            SimdClass::Portable => "portable",
            SimdClass::Avx2 => "avx2",
            SimdClass::Avx512 => "avx512",
        }
    }

    /// The best class this CPU has (detected once).
    pub fn best() -> SimdClass {
        static BEST: AtomicU8 = AtomicU8::new(UNSET);
        match BEST.load(Ordering::Relaxed) {
            UNSET => {
                let best = detect();
                BEST.store(best as u8, Ordering::Relaxed);
                best
            }
            b => from_u8(b),
        }
    }

    /// Every class this CPU has, least demanding first (always `Portable`):
    /// what tests iterate over.
    pub fn supported() -> Vec<SimdClass> {
        Self::ALL.into_iter().filter(|c| c.is_supported()).collect()
    }

    /// Whether this CPU has the class.
    pub fn is_supported(self) -> bool {
        self <= Self::best()
    }

    /// This class, if the CPU has it, else [`SimdError::Unsupported`].
    pub fn checked(self) -> Result<SimdClass, SimdError> {
        if self.is_supported() {
            Ok(self)
        } else {
            Err(SimdError::Unsupported {
                requested: self,
                best: Self::best(),
            })
        }
    }

    /// Runs `f` with this class in force on the calling thread (restored
    /// afterwards, also on unwind); refused if the CPU lacks the class.
    pub fn scope<R>(self, f: impl FnOnce() -> R) -> Result<R, SimdError> {
        self.checked()?;
        struct Restore(u8);
        impl Drop for Restore {
            fn drop(&mut self) {
                OVERRIDE.with(|o| o.set(self.0));
            }
        }
        let _restore = Restore(OVERRIDE.with(|o| o.replace(self as u8)));
        Ok(f())
    }

    /// Runs `f` with this class in force on the calling thread, unchecked:
    /// for carrying the class in force (so one the CPU has) to a worker.
    pub(crate) fn carry<R>(self, f: impl FnOnce() -> R) -> R {
        struct Restore(u8);
        impl Drop for Restore {
            fn drop(&mut self) {
                OVERRIDE.with(|o| o.set(self.0));
            }
        }
        let _restore = Restore(OVERRIDE.with(|o| o.replace(self as u8)));
        f()
    }

    /// The class in force on this thread.
    pub fn active() -> SimdClass {
        active()
    }
}

impl std::fmt::Display for SimdClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for SimdClass {
    type Err = SimdError;

    /// A class by its `FLATCRYPT_SIMD` name (any case).
    fn from_str(s: &str) -> Result<Self, SimdError> {
        Self::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| SimdError::Unknown { name: s.to_owned() })
    }
}

const UNSET: u8 = u8::MAX;

fn from_u8(b: u8) -> SimdClass {
    SimdClass::ALL[b as usize]
}

thread_local! {
    /// This thread's scoped class, or UNSET.
    static OVERRIDE: Cell<u8> = const { Cell::new(UNSET) };
}

/// The process default, or UNSET until first read.
static DEFAULT: AtomicU8 = AtomicU8::new(UNSET);

/// The class `FLATCRYPT_SIMD` asks for (checked against this CPU), or the
/// best one when it is unset or empty.
pub fn from_env() -> Result<SimdClass, SimdError> {
    match std::env::var(ENV_VAR) {
        Ok(s) if !s.trim().is_empty() => s.parse::<SimdClass>()?.checked(),
        _ => Ok(SimdClass::best()),
    }
}

/// Reads `FLATCRYPT_SIMD` and makes it the process default: programs call
/// this first so that a bad value is reported instead of ignored. Returns
/// the class now in force by default.
pub fn init_from_env() -> Result<SimdClass, SimdError> {
    let class = from_env()?;
    DEFAULT.store(class as u8, Ordering::Relaxed);
    Ok(class)
}

/// Makes `class` the process default (for threads without a scope).
pub fn set_default(class: SimdClass) -> Result<(), SimdError> {
    DEFAULT.store(class.checked()? as u8, Ordering::Relaxed);
    Ok(())
}

/// The class in force on this thread: its scope, else the process default
/// (`FLATCRYPT_SIMD` read on first use; a bad value there falls back to the
/// best class, and [`init_from_env`] is how a program reports it).
pub(crate) fn active() -> SimdClass {
    let o = OVERRIDE.with(Cell::get);
    if o != UNSET {
        return from_u8(o);
    }
    match DEFAULT.load(Ordering::Relaxed) {
        UNSET => {
            let class = from_env().unwrap_or_else(|_| SimdClass::best());
            DEFAULT.store(class as u8, Ordering::Relaxed);
            class
        }
        d => from_u8(d),
    }
}

#[cfg(target_arch = "x86_64")]
fn detect() -> SimdClass {
    use std::is_x86_feature_detected as has;
    if has!("avx512f") && has!("avx512dq") && has!("avx2") {
        SimdClass::Avx512
    } else if has!("avx2") && has!("fma") && has!("bmi2") {
        SimdClass::Avx2
    } else {
        SimdClass::Portable
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> SimdClass {
    SimdClass::Portable
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_are_refused() {
        for c in SimdClass::ALL {
            assert_eq!(c.name().parse::<SimdClass>(), Ok(c));
        }
        assert_eq!("AVX2".parse::<SimdClass>(), Ok(SimdClass::Avx2));
        assert!(matches!(
            "sse9".parse::<SimdClass>(),
            Err(SimdError::Unknown { .. })
        ));
    }

    #[test]
    fn scopes_nest_restore_and_refuse_what_the_cpu_lacks() {
        let outer = active();
        for c in SimdClass::supported() {
            let inner = c
                .scope(|| {
                    let a = active();
                    let nested = SimdClass::Portable.scope(active).unwrap();
                    (a, nested, active())
                })
                .unwrap();
            assert_eq!(inner, (c, SimdClass::Portable, c));
            assert_eq!(active(), outer);
        }
        for c in SimdClass::ALL.into_iter().filter(|c| !c.is_supported()) {
            assert_eq!(
                c.scope(|| ()),
                Err(SimdError::Unsupported {
                    requested: c,
                    best: SimdClass::best()
                })
            );
        }
        assert_eq!(SimdClass::supported()[0], SimdClass::Portable);
    }
}
