//! Reusable per-thread word buffers for the hot paths (key switching, basis
//! conversion), so a call neither allocates nor faults in fresh pages once
//! the pool is warm. Dropped polynomials give their storage back here too
//! ([`recycle`]), and outputs that are overwritten in full take it
//! ([`Scratch::into_words`]): no zero-fill for memory about to be written.

use super::words::{SLACK, Words};
use std::cell::RefCell;
use std::ops::{Deref, DerefMut};

/// Buffers kept per thread between uses (a key switch and its operands
/// hold about ten at once).
const POOL_SIZE: usize = 16;

/// Most words kept per thread (64 MiB), so large parameters do not pin
/// hundreds of megabytes of recycled polynomials.
const POOL_WORDS: usize = 8 << 20;

thread_local! {
    static POOL: RefCell<Vec<Vec<u64>>> = const { RefCell::new(Vec::new()) };
}

/// A buffer of words with unspecified contents, 64-byte aligned, returned
/// to this thread's pool when dropped.
pub(crate) struct Scratch {
    words: Words,
}

impl Scratch {
    /// A buffer of `len` words; its contents are unspecified (stale data
    /// from an earlier use, or zeros). Takes the smallest pooled buffer with
    /// room enough, else allocates (the pool keeps its other sizes).
    pub(crate) fn take(len: usize) -> Self {
        if len == 0 {
            // Nothing to hold: leave the pool's buffers to others.
            return Scratch {
                words: Words::default(),
            };
        }
        let need = len + SLACK;
        let buf = POOL
            .try_with(|p| {
                let mut p = p.borrow_mut();
                let fit = (0..p.len())
                    .filter(|&i| p[i].capacity() >= need)
                    .min_by_key(|&i| p[i].capacity());
                fit.map(|i| p.swap_remove(i))
            })
            .ok()
            .flatten();
        Scratch {
            words: Words::in_buffer(buf.unwrap_or_default(), len),
        }
    }

    /// The buffer as owned words (contents still unspecified); its storage
    /// returns to the pool only through [`recycle`].
    pub(crate) fn into_words(mut self) -> Words {
        std::mem::take(&mut self.words)
    }
}

/// Offers a vector's storage to this thread's pool; a full pool keeps the
/// larger buffers, within [`POOL_WORDS`].
pub(crate) fn recycle(v: Vec<u64>) {
    if v.capacity() == 0 {
        return;
    }
    // A thread being torn down simply frees the buffer.
    let _ = POOL.try_with(|p| {
        let mut p = p.borrow_mut();
        let held: usize = p.iter().map(Vec::capacity).sum();
        if p.len() < POOL_SIZE && held + v.capacity() <= POOL_WORDS {
            p.push(v);
        } else if let Some(i) = (0..p.len()).min_by_key(|&i| p[i].capacity())
            && p[i].capacity() < v.capacity()
            && held - p[i].capacity() + v.capacity() <= POOL_WORDS
        {
            p[i] = v;
        }
    });
}

impl Drop for Scratch {
    fn drop(&mut self) {
        recycle(std::mem::take(&mut self.words).into_buffer());
    }
}

impl Deref for Scratch {
    type Target = [u64];
    fn deref(&self) -> &[u64] {
        &self.words
    }
}

impl DerefMut for Scratch {
    fn deref_mut(&mut self) -> &mut [u64] {
        &mut self.words
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pool_keeps_larger_buffers_within_its_budget() {
        for _ in 0..2 * POOL_SIZE {
            recycle(vec![0; 10]);
        }
        recycle(vec![0; POOL_WORDS + 1]); // over budget: freed, not kept
        recycle(vec![0; 1000]); // replaces a 10-word buffer
        POOL.with(|p| {
            let p = p.borrow();
            assert!(p.len() <= POOL_SIZE);
            assert!(p.iter().map(Vec::capacity).sum::<usize>() <= POOL_WORDS);
            assert!(p.iter().any(|v| v.capacity() >= 1000));
        });
    }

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
