//! Threads for one operation's independent work (RNS limbs, ciphertext
//! parts, ranges of coefficients): a process-wide pool of worker threads
//! (rayon), sized once by the programs' `--threads` (default: every core),
//! and four primitives, [`join`], [`for_each_limb`], [`for_each_item`] and
//! [`map_ranges`].
//! Each task computes what the sequential code computes, so results do not
//! depend on the thread count; tasks run in the caller's SIMD class
//! ([`crate::math::simd_class`]), and each worker keeps its own scratch
//! pool.

use crate::math::simd_class::SimdClass;
use std::cell::Cell;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Why the thread count could not be set.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParError {
    /// Zero threads.
    #[error("--threads must be at least 1")]
    Zero,
    /// The pool already runs with another count (it is built on first use).
    #[error("the thread pool already runs {running} threads (asked for {requested})")]
    AlreadyRunning {
        /// Threads of the running pool.
        running: usize,
        /// Threads asked for.
        requested: usize,
    },
    /// The operating system refused to start the workers.
    #[error("cannot start {threads} worker threads: {reason}")]
    Spawn {
        /// Threads asked for.
        threads: usize,
        /// The system's message.
        reason: String,
    },
}

/// Threads asked for (0: not set, every core).
static REQUESTED: AtomicUsize = AtomicUsize::new(0);
static POOL: OnceLock<Option<rayon::ThreadPool>> = OnceLock::new();

thread_local! {
    /// Whether work started on this thread stays on it ([`sequential`]).
    static SEQUENTIAL: Cell<bool> = const { Cell::new(false) };
}

/// Every core of this machine (at least 1).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Sets the pool's thread count (before its first use; setting the count it
/// already has is fine). One thread runs everything on the caller.
pub fn set_threads(threads: usize) -> Result<(), ParError> {
    if threads == 0 {
        return Err(ParError::Zero);
    }
    REQUESTED.store(threads, Ordering::Relaxed);
    let running = pool_threads();
    if running != threads {
        return Err(ParError::AlreadyRunning {
            running,
            requested: threads,
        });
    }
    match POOL.get() {
        Some(None) if threads > 1 => Err(ParError::Spawn {
            threads,
            reason: "the pool failed to start earlier".into(),
        }),
        _ => Ok(()),
    }
}

/// Threads the pool runs (building it on first use).
fn pool_threads() -> usize {
    pool().map_or(1, rayon::ThreadPool::current_num_threads)
}

fn pool() -> Option<&'static rayon::ThreadPool> {
    POOL.get_or_init(|| {
        let threads = match REQUESTED.load(Ordering::Relaxed) {
            0 => cores(),
            t => t,
        };
        if threads <= 1 {
            return None;
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("flatcrypt-{i}"))
            .build()
            .ok()
    })
    .as_ref()
}

/// Threads an operation started on this thread uses.
pub fn threads() -> usize {
    if SEQUENTIAL.with(Cell::get) {
        1
    } else {
        pool_threads()
    }
}

/// Runs `f` with all the work it starts on this thread kept on it, as with
/// `--threads 1` (what tests compare the pool's results against).
pub fn sequential<R>(f: impl FnOnce() -> R) -> R {
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            SEQUENTIAL.with(|l| l.set(self.0));
        }
    }
    let _restore = Restore(SEQUENTIAL.with(|l| l.replace(true)));
    f()
}

/// The pool, when work may go to it from here.
fn parallel() -> Option<&'static rayon::ThreadPool> {
    if SEQUENTIAL.with(Cell::get) {
        return None;
    }
    pool()
}

/// Runs `f` on one of the pool's threads (in the caller's SIMD class), so
/// that the joins it starts are cheap work-stealing ones instead of a
/// hand-off to the pool and back (≈ 15 µs each on a 2-core VM); the
/// programs run their samples this way. Without a pool, on the caller.
pub fn install<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    match parallel() {
        Some(pool) => {
            let class = SimdClass::active();
            pool.install(|| class.carry(f))
        }
        None => f(),
    }
}

/// (a(), b()), the two possibly on different threads.
pub fn join<A, B, RA, RB>(a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    let Some(pool) = parallel() else {
        return (a(), b());
    };
    let class = SimdClass::active();
    pool.install(|| rayon::join(|| class.carry(a), || class.carry(b)))
}

/// f(i, limb) for every limb (`data` split into chunks of n words), the
/// limbs spread over the pool.
pub fn for_each_limb<T, F>(data: &mut [T], n: usize, f: F)
where
    T: Send,
    F: Fn(usize, &mut [T]) + Sync,
{
    let n = n.max(1);
    match parallel() {
        Some(pool) if data.len() > n => {
            use rayon::prelude::*;
            let class = SimdClass::active();
            pool.install(|| {
                data.par_chunks_mut(n)
                    .with_max_len(1)
                    .enumerate()
                    .for_each(|(i, limb)| class.carry(|| f(i, limb)))
            });
        }
        _ => data.chunks_mut(n).enumerate().for_each(|(i, l)| f(i, l)),
    }
}

/// f(i, item) for every item, spread over the pool (items such as the
/// matching limbs of several polynomials, split beforehand).
pub fn for_each_item<T, F>(items: Vec<T>, f: F)
where
    T: Send,
    F: Fn(usize, T) + Sync,
{
    match parallel() {
        Some(pool) if items.len() > 1 => {
            use rayon::prelude::*;
            let class = SimdClass::active();
            pool.install(|| {
                items
                    .into_par_iter()
                    .with_max_len(1)
                    .enumerate()
                    .for_each(|(i, item)| class.carry(|| f(i, item)))
            });
        }
        _ => items.into_iter().enumerate().for_each(|(i, x)| f(i, x)),
    }
}

/// f over consecutive ranges covering 0..len, one per thread at most,
/// every range but the last a multiple of `align` long, the results in
/// range order; what a result holds must not depend on where the cuts fall
/// (each range's output is a slice of the whole's).
pub fn map_ranges<R, F>(len: usize, align: usize, f: F) -> Vec<R>
where
    R: Send,
    F: Fn(std::ops::Range<usize>) -> R + Sync,
{
    let align = align.max(1);
    let parts = threads().min(len / align).max(1);
    let step = len.div_ceil(parts).div_ceil(align) * align;
    let ranges: Vec<_> = (0..parts)
        .map(|i| (i * step).min(len)..((i + 1) * step).min(len))
        .filter(|r| !r.is_empty() || len == 0)
        .collect();
    match parallel() {
        Some(pool) if ranges.len() > 1 => {
            use rayon::prelude::*;
            let class = SimdClass::active();
            pool.install(|| {
                ranges
                    .into_par_iter()
                    .with_max_len(1)
                    .map(|r| class.carry(|| f(r)))
                    .collect()
            })
        }
        _ => ranges.into_iter().map(f).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limbs_and_joins_see_the_callers_class_and_cover_everything() {
        for class in SimdClass::supported() {
            for one in [true, false] {
                let (mut seen, mut data) = (vec![None; 5], vec![0u64; 5 * 3]);
                class
                    .scope(|| {
                        let mut run = || {
                            let (a, b) = join(SimdClass::active, SimdClass::active);
                            assert_eq!((a, b), (class, class));
                            let cells: Vec<_> =
                                (0..5).map(|_| std::sync::Mutex::new(None)).collect();
                            for_each_limb(&mut data, 3, |i, limb| {
                                limb.iter_mut().for_each(|x| *x = i as u64 + 1);
                                *cells[i].lock().unwrap() = Some(SimdClass::active());
                            });
                            for (s, c) in seen.iter_mut().zip(cells) {
                                *s = c.into_inner().unwrap();
                            }
                        };
                        if one { sequential(run) } else { run() }
                    })
                    .unwrap();
                assert!(seen.iter().all(|&s| s == Some(class)));
                let want: Vec<u64> = (0..15).map(|k| k / 3 + 1).collect();
                assert_eq!(data, want);
            }
        }
    }

    #[test]
    fn ranges_cover_everything_in_order_and_aligned() {
        for len in [0, 1, 7, 8, 9, 16, 100, 16384] {
            for align in [1, 8] {
                for one in [true, false] {
                    let run = || map_ranges(len, align, |r| r);
                    let got = if one { sequential(run) } else { run() };
                    assert_eq!(got.first().map_or(0, |r| r.start), 0);
                    assert_eq!(got.last().map_or(0, |r| r.end), len);
                    for w in got.windows(2) {
                        assert_eq!(w[0].end, w[1].start);
                        assert_eq!(w[0].len() % align, 0);
                    }
                }
            }
        }
    }

    #[test]
    fn zero_threads_are_refused() {
        assert_eq!(set_threads(0), Err(ParError::Zero));
    }
}
