//! The covariance pass of `align_points` and the read roof it is measured against, split
//! into the blocks `align_points` uses, and their workload: shared by the `align` bench and
//! `examples/covariance_roof.rs` (which times the two in alternating samples).
#![allow(dead_code)]

use rayon::prelude::*;
use rotbatch::align::PAR_BLOCK;
use rotbatch::kernel::covariance::Covariance;
use rotbatch::kernel::{Kernel, MAX_LANES, Simd};
use rotbatch::{Real, SimdReal, Tier};

use super::common::SplitMix;

/// Sums every element of six arrays: one load and one add per element, one accumulator per
/// array, prefetching `ahead` elements ahead once per cache line (0: none, the hardware
/// prefetcher alone). What any pass that reads the two point sets once costs at least.
pub(crate) struct ReadSix<'a, T> {
    a: [&'a [T]; 6],
    ahead: usize,
}

impl<T: Real> Kernel<T> for ReadSix<'_, T> {
    type Output = f64;
    // Index loops, no closures: the same shape as the covariance kernel's loop.
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) -> f64 {
        let z = s.splat(T::ZERO);
        let mut acc = [z; 6];
        let n = self.a[0].len();
        let full = n - n % S::LANES;
        let line = 64 / std::mem::size_of::<T>();
        let mut i = 0;
        while i < full {
            if self.ahead > 0 && i % line == 0 {
                for k in 0..6 {
                    s.prefetch(self.a[k].as_ptr().wrapping_add(i + self.ahead));
                }
            }
            for k in 0..6 {
                acc[k] = s.add(acc[k], s.load(&self.a[k][i..]));
            }
            i += S::LANES;
        }
        for k in 0..6 {
            acc[k] = s.add(acc[k], s.load_partial(&self.a[k][full..]));
        }
        let mut b = [T::ZERO; MAX_LANES];
        let mut t = 0.0;
        for v in acc {
            s.store(&mut b, v);
            t += b[..S::LANES].iter().map(|x| x.to_f64()).sum::<f64>();
        }
        t
    }
}

/// The read roof: [`ReadSix`] over the same blocks `align_points` splits into, prefetching
/// `ahead_bytes` ahead (0: not at all).
pub(crate) fn read_roof<T: SimdReal>(
    tier: Tier,
    a: [&[T]; 6],
    parallel: bool,
    ahead_bytes: usize,
) -> f64 {
    let n = a[0].len();
    let ahead = ahead_bytes / std::mem::size_of::<T>();
    let part = |b: usize| {
        let r = b * PAR_BLOCK..((b + 1) * PAR_BLOCK).min(n);
        rotbatch::dispatch::run(tier, ReadSix { a: a.map(|v| &v[r.clone()]), ahead }).unwrap()
    };
    let blocks = n.div_ceil(PAR_BLOCK);
    if parallel { (0..blocks).into_par_iter().map(part).sum() } else { (0..blocks).map(part).sum() }
}

/// The covariance pass alone (no eigenproblem), split as `align_points` splits it.
pub(crate) fn covariance<T: SimdReal>(tier: Tier, a: [&[T]; 6], parallel: bool) -> f64 {
    let n = a[0].len();
    let part = |b: usize| {
        let r = b * PAR_BLOCK..((b + 1) * PAR_BLOCK).min(n);
        let v = a.map(|v| &v[r.clone()]);
        let k = Covariance {
            source: [v[0], v[1], v[2]],
            target: [v[3], v[4], v[5]],
            weights: None,
            shift_s: [a[0][0], a[1][0], a[2][0]],
            shift_t: [a[3][0], a[4][0], a[5][0]],
            target_sums: true,
        };
        rotbatch::dispatch::run(tier, k).unwrap().sdd
    };
    let blocks = n.div_ceil(PAR_BLOCK);
    if parallel {
        (0..blocks).into_par_iter().map(part).collect::<Vec<_>>().iter().sum()
    } else {
        (0..blocks).map(part).sum()
    }
}

/// Two point sets of `n` points at a UTM-sized offset, the second a rotated, moved copy.
pub(crate) fn clouds(n: usize) -> [Vec<f32>; 6] {
    let mut g = SplitMix(0x0a11_9000_0000_0001);
    let off = [650_000.0, 5_300_000.0, 300.0];
    let mut v: [Vec<f32>; 6] = std::array::from_fn(|_| Vec::with_capacity(n));
    let (s, c) = 0.3f64.sin_cos();
    for _ in 0..n {
        let p = [g.unit() as f64 * 200.0, g.unit() as f64 * 200.0, g.unit() as f64 * 20.0];
        let q = [c * p[0] - s * p[1] + 3.0, s * p[0] + c * p[1] - 2.0, p[2] + 1.0];
        for k in 0..3 {
            v[k].push((off[k] + p[k]) as f32);
            v[3 + k].push((off[k] + q[k]) as f32);
        }
    }
    v
}
