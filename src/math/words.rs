//! Word storage whose first word sits on a 64-byte boundary whatever the
//! allocator: the AVX-512 kernels load and store whole cache lines, and a
//! buffer 16 bytes off one (glibc's large blocks) splits every access —
//! about 10% of a rotation.
//!
//! The words live inside a `Vec<u64>` with up to seven spare words in
//! front, so the storage can still travel through the scratch pool as a
//! plain vector.

use std::fmt;
use std::ops::{Deref, DerefMut};

/// Spare words a buffer needs to start a 64-byte line somewhere inside.
pub(crate) const SLACK: usize = 7;

/// `len` words starting 64-byte aligned inside `buf`.
#[derive(Default)]
pub(crate) struct Words {
    buf: Vec<u64>,
    off: usize,
    len: usize,
}

/// Words from `buf` to its first 64-byte boundary.
fn offset(buf: &[u64]) -> usize {
    (buf.as_ptr() as usize).wrapping_neg() % 64 / 8
}

impl Words {
    /// `len` zero words.
    pub(crate) fn zeroed(len: usize) -> Self {
        Words::in_buffer(Vec::new(), len)
    }

    /// `len` words in `buf`'s storage (grown if it has no room): the
    /// words already there are kept (stale contents), the rest are zero.
    pub(crate) fn in_buffer(mut buf: Vec<u64>, len: usize) -> Self {
        if len == 0 {
            return Words { buf, off: 0, len };
        }
        if buf.capacity() < len + SLACK {
            buf = Vec::with_capacity(len + SLACK);
        }
        // The pointer is fixed by the capacity: no reallocation below.
        let off = offset(&buf);
        if buf.len() < off + len {
            buf.resize(off + len, 0);
        }
        Words { buf, off, len }
    }

    /// `v` as words: wrapped if it already starts a 64-byte line, else
    /// copied to storage that does.
    pub(crate) fn from_vec(v: Vec<u64>) -> Self {
        if v.is_empty() || offset(&v) == 0 {
            let len = v.len();
            Words {
                buf: v,
                off: 0,
                len,
            }
        } else {
            Words::copy_of(&v)
        }
    }

    /// An empty vector for building words by pushing: room for `len` of
    /// them after zero padding up to a 64-byte boundary (the padding is
    /// already pushed). Finish with [`Words::from_padded`].
    pub(crate) fn padded_vec(len: usize) -> (Vec<u64>, usize) {
        let mut v = Vec::with_capacity(len + SLACK);
        let off = offset(&v);
        v.resize(off, 0);
        (v, off)
    }

    /// The words pushed after [`Words::padded_vec`]'s `off` padding words
    /// (copied if the vector grew past its room and moved).
    pub(crate) fn from_padded(buf: Vec<u64>, off: usize) -> Self {
        if offset(&buf) == off && off <= buf.len() {
            let len = buf.len() - off;
            Words { buf, off, len }
        } else {
            Words::copy_of(&buf[off.min(buf.len())..])
        }
    }

    /// A copy of `words`.
    pub(crate) fn copy_of(words: &[u64]) -> Self {
        let mut w = Words::in_buffer(Vec::new(), words.len());
        w.copy_from_slice(words);
        w
    }

    /// Keeps the first `len` words.
    pub(crate) fn truncate(&mut self, len: usize) {
        self.len = self.len.min(len);
    }

    /// The storage, for reuse.
    pub(crate) fn into_buffer(self) -> Vec<u64> {
        self.buf
    }
}

impl Deref for Words {
    type Target = [u64];
    fn deref(&self) -> &[u64] {
        &self.buf[self.off..self.off + self.len]
    }
}

impl DerefMut for Words {
    fn deref_mut(&mut self) -> &mut [u64] {
        &mut self.buf[self.off..self.off + self.len]
    }
}

impl Clone for Words {
    fn clone(&self) -> Self {
        Words::copy_of(self)
    }
}

impl PartialEq for Words {
    fn eq(&self, other: &Self) -> bool {
        **self == **other
    }
}

impl Eq for Words {}

impl fmt::Debug for Words {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        (**self).fmt(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_start_on_a_cache_line_and_keep_their_contents() {
        for len in [1, 7, 8, 1000, 16384] {
            let mut w = Words::zeroed(len);
            assert_eq!(w.as_ptr() as usize % 64, 0);
            assert!(w.iter().all(|&x| x == 0));
            w[len - 1] = 5;
            let c = w.clone();
            assert_eq!(c.as_ptr() as usize % 64, 0);
            assert_eq!(c, w);
            // Reused storage keeps what it held (contents unspecified to
            // callers, but never out of bounds).
            let again = Words::in_buffer(w.into_buffer(), len);
            assert_eq!(again.as_ptr() as usize % 64, 0);
            assert_eq!(again.len(), len);
        }
        let mut t = Words::copy_of(&[1, 2, 3]);
        t.truncate(2);
        assert_eq!(&*t, &[1, 2]);
        let (mut v, off) = Words::padded_vec(3);
        v.extend([4, 5, 6]);
        let p = Words::from_padded(v, off);
        assert_eq!((&*p, p.as_ptr() as usize % 64), (&[4, 5, 6][..], 0));
        let (mut v, off) = Words::padded_vec(1);
        v.extend(0..100); // outgrows its room: copied, still aligned
        let p = Words::from_padded(v, off);
        assert_eq!((p.len(), p.as_ptr() as usize % 64), (100, 0));
        let f = Words::from_vec(vec![1, 2, 3]);
        assert_eq!((&*f, f.as_ptr() as usize % 64), (&[1, 2, 3][..], 0));
    }
}
