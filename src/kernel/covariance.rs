//! The covariance pass of absolute orientation ([`crate::align`]): one read of two SoA point
//! sets (and optional weights) giving every sum the estimate needs.
//!
//! # Why a shift and short blocks
//!
//! The textbook one-pass form Σxy − n·x̄ȳ cancels catastrophically on LiDAR data: with
//! coordinates near 10⁶ m and a spread of metres, the two terms agree in their first twelve
//! digits, more than f32 holds. So every coordinate is first shifted by a reference point
//! (the caller passes one point of each set, so the shifted values are of the size of the
//! cloud's extent, not of its offset), and the products are summed in `T` lanes over
//! blocks of [`TERMS_PER_LANE`] × lanes points only, then promoted to f64. Each lane adds
//! at most 64 terms in `T`, so a block sum carries a relative error of at most 64·ε_T of
//! Σ|terms| (Higham's γₙ bound for recursive summation, usually about √64 of it: 5·10⁻⁷
//! in f32); the f64 sums across blocks add nothing
//! measurable. The centred sums follow in f64 (`Σde − W·d̄ēᵀ`), where the shift has made
//! the cancellation harmless: it is at most the ratio (distance of the centroid from the
//! reference point / spread)², i.e. of order 1 for a reference point inside the cloud.
//!
//! Sums are taken in a fixed order (lanes, then blocks, then the caller's chunks), so the
//! result on one tier does not depend on how the caller splits the points among threads,
//! as long as the split falls on multiples of [`BLOCK`].

use super::simd::{Kernel, MAX_LANES, Simd};
use crate::Real;

/// Terms each lane adds in `T` before its sum goes to f64.
pub const TERMS_PER_LANE: usize = 64;

/// The longest block any tier sums in `T` lanes (`TERMS_PER_LANE` × 16 lanes); a split of
/// the points on multiples of it gives the same sums.
pub const BLOCK: usize = TERMS_PER_LANE * super::MAX_LANES;

/// The raw sums of one covariance pass, shifted coordinates d = source − shift_s and
/// e = target − shift_t, each point weighted by w (1 without weights):
/// Σw·d, Σw·e, Σw·d·eᵀ, Σw·|d|², Σw·|e|².
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CovSums {
    /// Σ w·d (x, y, z).
    pub sd: [f64; 3],
    /// Σ w·e.
    pub se: [f64; 3],
    /// Σ w·d_j·e_k, row-major (j the source axis, k the target axis).
    pub sde: [f64; 9],
    /// Σ w·|d|².
    pub sdd: f64,
    /// Σ w·|e|².
    pub see: f64,
}

impl CovSums {
    /// Adds `o` term by term (the one place the fixed reduction order is spelled).
    pub fn add(&mut self, o: &CovSums) {
        for k in 0..3 {
            self.sd[k] += o.sd[k];
            self.se[k] += o.se[k];
        }
        for k in 0..9 {
            self.sde[k] += o.sde[k];
        }
        self.sdd += o.sdd;
        self.see += o.see;
    }

    /// Whether every sum is finite.
    pub fn is_finite(&self) -> bool {
        self.sd.iter().chain(&self.se).chain(&self.sde).all(|v| v.is_finite())
            && self.sdd.is_finite()
            && self.see.is_finite()
    }
}

/// The covariance pass over `source` and `target` (x, y, z slices of one length) with
/// optional f64 `weights` (rounded to `T` block by block), coordinates shifted by `shift_s`
/// and `shift_t`. Slices of different lengths are summed over the shortest.
#[derive(Clone, Copy, Debug)]
pub struct Covariance<'a, T> {
    /// Source x, y, z.
    pub source: [&'a [T]; 3],
    /// Target x, y, z.
    pub target: [&'a [T]; 3],
    /// One weight per point, or `None` for weight 1.
    pub weights: Option<&'a [f64]>,
    /// Subtracted from every source point.
    pub shift_s: [T; 3],
    /// Subtracted from every target point.
    pub shift_t: [T; 3],
}

/// Lane sums of `v` promoted to f64, in lane order.
#[inline(always)]
fn hsum<T: Real, S: Simd<T>>(s: S, v: S::V) -> f64 {
    let mut b = [T::ZERO; MAX_LANES];
    s.store(&mut b, v);
    let mut acc = 0.0;
    for x in &b[..S::LANES] {
        acc += x.to_f64();
    }
    acc
}

/// Seventeen vector accumulators of one block.
struct Acc<V> {
    sd: [V; 3],
    se: [V; 3],
    sde: [V; 9],
    sdd: V,
    see: V,
}

impl<T: Real> Kernel<T> for Covariance<'_, T> {
    type Output = CovSums;

    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) -> CovSums {
        let n = self.source.iter().chain(&self.target).map(|a| a.len()).min().unwrap_or(0);
        let n = self.weights.map_or(n, |w| w.len().min(n));
        let mut out = CovSums::default();
        let mut wbuf = [T::ZERO; BLOCK];
        let mut start = 0;
        let len = TERMS_PER_LANE * S::LANES;
        while start < n {
            let end = (start + len).min(n);
            let w = self.weights.map(|w| {
                for (d, &x) in wbuf.iter_mut().zip(&w[start..end]) {
                    *d = T::from_f64(x);
                }
                &wbuf[..end - start]
            });
            let src = self.source.map(|a| &a[start..end]);
            let dst = self.target.map(|a| &a[start..end]);
            out.add(&block(s, src, dst, w, self.shift_s, self.shift_t));
            start = end;
        }
        out
    }
}

/// One block of at most [`BLOCK`] points: lane sums in `T`, promoted at the end.
#[inline(always)]
fn block<T: Real, S: Simd<T>>(
    s: S,
    src: [&[T]; 3],
    dst: [&[T]; 3],
    w: Option<&[T]>,
    shift_s: [T; 3],
    shift_t: [T; 3],
) -> CovSums {
    let z = s.splat(T::ZERO);
    let mut a = Acc { sd: [z; 3], se: [z; 3], sde: [z; 9], sdd: z, see: z };
    let hs = shift_s.map(|v| s.splat(v));
    let ht = shift_t.map(|v| s.splat(v));
    let n = src[0].len();
    let full = n - n % S::LANES;
    let mut i = 0;
    while i < full {
        let ld = |c: &[T]| s.load(&c[i..]);
        let d = [s.sub(ld(src[0]), hs[0]), s.sub(ld(src[1]), hs[1]), s.sub(ld(src[2]), hs[2])];
        let e = [s.sub(ld(dst[0]), ht[0]), s.sub(ld(dst[1]), ht[1]), s.sub(ld(dst[2]), ht[2])];
        let wv = w.map(|w| s.load(&w[i..]));
        accumulate(s, &mut a, d, e, wv);
        i += S::LANES;
    }
    if full < n {
        // The tail through partial loads. The shifts are loaded the same way, so the dead
        // lanes hold 0 − 0 and add nothing.
        let m = n - full;
        let shift_lanes = |v: T| {
            let b = [v; MAX_LANES];
            s.load_partial(&b[..m])
        };
        let lp = |c: &[T]| s.load_partial(&c[full..]);
        let d = [0, 1, 2].map(|k| s.sub(lp(src[k]), shift_lanes(shift_s[k])));
        let e = [0, 1, 2].map(|k| s.sub(lp(dst[k]), shift_lanes(shift_t[k])));
        let wv = w.map(|w| s.load_partial(&w[full..]));
        accumulate(s, &mut a, d, e, wv);
    }
    CovSums {
        sd: a.sd.map(|v| hsum(s, v)),
        se: a.se.map(|v| hsum(s, v)),
        sde: a.sde.map(|v| hsum(s, v)),
        sdd: hsum(s, a.sdd),
        see: hsum(s, a.see),
    }
}

// Index loops spell the 3×3 product as H[3j + k].
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn accumulate<T: Real, S: Simd<T>>(
    s: S,
    a: &mut Acc<S::V>,
    d: [S::V; 3],
    e: [S::V; 3],
    w: Option<S::V>,
) {
    // Weighted: w·d once, then every product against e and d is already weighted.
    let wd = match w {
        Some(w) => [s.mul(w, d[0]), s.mul(w, d[1]), s.mul(w, d[2])],
        None => d,
    };
    let we = match w {
        Some(w) => [s.mul(w, e[0]), s.mul(w, e[1]), s.mul(w, e[2])],
        None => e,
    };
    for k in 0..3 {
        a.sd[k] = s.add(a.sd[k], wd[k]);
        a.se[k] = s.add(a.se[k], we[k]);
    }
    for j in 0..3 {
        for k in 0..3 {
            a.sde[3 * j + k] = s.mul_add(wd[j], e[k], a.sde[3 * j + k]);
        }
    }
    a.sdd = s.mul_add(wd[0], d[0], a.sdd);
    a.sdd = s.mul_add(wd[1], d[1], a.sdd);
    a.sdd = s.mul_add(wd[2], d[2], a.sdd);
    a.see = s.mul_add(we[0], e[0], a.see);
    a.see = s.mul_add(we[1], e[1], a.see);
    a.see = s.mul_add(we[2], e[2], a.see);
}
