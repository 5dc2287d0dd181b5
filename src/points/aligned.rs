//! A fixed-length buffer whose first element sits on a 64-byte boundary, built without
//! `unsafe`: a `Vec<T>` over-allocated by one cache line, and an offset to the first
//! aligned element (`align_offset` at run time is exact for a `T`-aligned pointer). The
//! vector is never grown, so the offset stays valid; `clone` recomputes it.

use crate::Real;

/// Alignment of every coordinate array of a point cloud, in bytes.
pub const ALIGN: usize = 64;

pub(crate) struct AlignedBuf<T> {
    buf: Vec<T>,
    off: usize,
    len: usize,
}

impl<T: Real> AlignedBuf<T> {
    pub(crate) fn zeroed(len: usize) -> Self {
        Self::filled(len, T::ZERO)
    }

    /// `len` copies of `value`.
    pub(crate) fn filled(len: usize, value: T) -> Self {
        let pad = ALIGN / std::mem::size_of::<T>();
        let buf = vec![value; len.saturating_add(pad)];
        let off = buf.as_ptr().align_offset(ALIGN);
        // align_offset may in principle give up (usize::MAX); the data is then merely
        // unaligned, which every kernel tolerates (streaming stores fall back to ordinary).
        let off = if off < pad { off } else { 0 };
        AlignedBuf { buf, off, len }
    }

    pub(crate) fn from_slice(s: &[T]) -> Self {
        let mut b = Self::zeroed(s.len());
        b.as_mut_slice().copy_from_slice(s);
        b
    }

    pub(crate) fn from_iter_exact(len: usize, it: impl Iterator<Item = T>) -> Self {
        let mut b = Self::zeroed(len);
        for (d, v) in b.as_mut_slice().iter_mut().zip(it) {
            *d = v;
        }
        b
    }

    #[inline]
    pub(crate) fn as_slice(&self) -> &[T] {
        &self.buf[self.off..self.off + self.len]
    }

    #[inline]
    pub(crate) fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.buf[self.off..self.off + self.len]
    }
}

impl<T: Real> Clone for AlignedBuf<T> {
    fn clone(&self) -> Self {
        Self::from_slice(self.as_slice())
    }
}

impl<T: Real> std::fmt::Debug for AlignedBuf<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.as_slice()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aligned_for_every_length() {
        for n in [0usize, 1, 15, 16, 17, 1023] {
            let a = AlignedBuf::<f32>::filled(n, 1.5);
            assert_eq!(a.as_slice().len(), n);
            assert_eq!(a.as_slice().as_ptr() as usize % ALIGN, 0);
            assert!(a.as_slice().iter().all(|&v| v == 1.5));
            let b = AlignedBuf::<f64>::from_slice(&vec![2.0; n]).clone();
            assert_eq!(b.as_slice().as_ptr() as usize % ALIGN, 0);
            assert!(b.as_slice().iter().all(|&v| v == 2.0));
        }
    }
}
