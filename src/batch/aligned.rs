//! A fixed-length, 64-byte aligned array of reals, in safe code.
//!
//! The buffer over-allocates one cache line and starts the visible slice at the first
//! 64-byte boundary (`align_offset` is safe). The allocation is never grown, so the
//! boundary never moves. This is the batch store's own container until it shares the
//! point store's.

use crate::Real;

/// Bytes of alignment: one cache line, one AVX-512 register.
pub(crate) const ALIGN: usize = 64;

pub(crate) struct AlignedBuf<T: Real> {
    raw: Vec<T>,
    start: usize,
    len: usize,
}

impl<T: Real> AlignedBuf<T> {
    /// `len` copies of `value`.
    pub(crate) fn filled(len: usize, value: T) -> Self {
        let pad = ALIGN / std::mem::size_of::<T>();
        let raw = vec![value; len + pad];
        let off = raw.as_ptr().align_offset(ALIGN);
        // `align_offset` may refuse (usize::MAX) in exotic const contexts; the slice is then
        // merely unaligned, never wrong.
        let start = if off <= pad { off } else { 0 };
        Self { raw, start, len }
    }

    pub(crate) fn from_slice(src: &[T]) -> Self {
        let mut b = Self::filled(src.len(), T::ZERO);
        b.as_mut_slice().copy_from_slice(src);
        b
    }

    #[inline]
    pub(crate) fn as_slice(&self) -> &[T] {
        &self.raw[self.start..self.start + self.len]
    }

    #[inline]
    pub(crate) fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.raw[self.start..self.start + self.len]
    }
}

impl<T: Real> Clone for AlignedBuf<T> {
    fn clone(&self) -> Self {
        // A fresh allocation has its own boundary: recompute it rather than copy `start`.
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
            let b = AlignedBuf::<f64>::from_slice(&vec![2.0; n]).clone();
            assert_eq!(b.as_slice().as_ptr() as usize % ALIGN, 0);
            assert!(b.as_slice().iter().all(|&v| v == 2.0));
        }
    }
}
