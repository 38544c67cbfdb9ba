//! Reusable per-thread word buffers for the hot paths (key switching, basis
//! conversion), so a call neither allocates nor faults in fresh pages once
//! the pool is warm.

use std::cell::RefCell;
use std::ops::{Deref, DerefMut};

/// Buffers kept per thread between uses.
const POOL_SIZE: usize = 8;

thread_local! {
    static POOL: RefCell<Vec<Vec<u64>>> = const { RefCell::new(Vec::new()) };
}

/// A buffer of words with unspecified contents, returned to this thread's
/// pool when dropped.
pub(crate) struct Scratch {
    /// Never shrunk, so reuse does not zero-fill again.
    buf: Vec<u64>,
    len: usize,
}

impl Scratch {
    /// A buffer of `len` words; its contents are unspecified (stale data
    /// from an earlier use, or zeros). Takes the smallest pooled buffer that
    /// is long enough, else the longest (grown).
    pub(crate) fn take(len: usize) -> Self {
        let buf = POOL
            .try_with(|p| {
                let mut p = p.borrow_mut();
                let fit = (0..p.len())
                    .filter(|&i| p[i].len() >= len)
                    .min_by_key(|&i| p[i].len());
                let pick = fit.or_else(|| (0..p.len()).max_by_key(|&i| p[i].len()));
                pick.map(|i| p.swap_remove(i))
            })
            .ok()
            .flatten();
        let mut buf = buf.unwrap_or_default();
        if buf.len() < len {
            buf.resize(len, 0);
        }
        Scratch { buf, len }
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let v = std::mem::take(&mut self.buf);
        // A thread being torn down simply frees the buffer.
        let _ = POOL.try_with(|p| {
            let mut p = p.borrow_mut();
            if p.len() < POOL_SIZE {
                p.push(v);
            }
        });
    }
}

impl Deref for Scratch {
    type Target = [u64];
    fn deref(&self) -> &[u64] {
        &self.buf[..self.len]
    }
}

impl DerefMut for Scratch {
    fn deref_mut(&mut self) -> &mut [u64] {
        &mut self.buf[..self.len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_have_the_asked_length_and_are_reused() {
        let mut a = Scratch::take(100);
        a[99] = 7;
        let ptr = a.as_ptr();
        drop(a);
        let b = Scratch::take(50);
        assert_eq!(b.len(), 50);
        assert_eq!(b.as_ptr(), ptr);
        let c = Scratch::take(200);
        assert_eq!(c.len(), 200);
    }
}
