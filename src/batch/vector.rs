//! The per-point batch kernels on the engine's SIMD vocabulary ([`Simd`]), so each runs on
//! every tier through [`crate::dispatch::run`]: Scalar (the specification), Wide, AVX2+FMA,
//! AVX-512.
//!
//! A kernel here is a [`RotOp`] — per lane, `K` input streams (a quaternion's four
//! components, three Euler angles, one time, nine matrix coefficients) and a point in, the
//! rotated point out — walked by [`drive`] / [`drive_in_place`] with the engine's one tail
//! policy: the last partial block goes through partial (masked) loads and stores and the
//! same vector code, so results are bit-identical whatever the chunking or thread count.
//!
//! Arithmetic order is part of the specification: the FMA tiers differ from Scalar only by
//! fusing `mul_add`/`neg_mul_add`.

use super::kernels::EulerPlan;
use crate::Real;
use crate::kernel::{Kernel, MAX_LANES, Simd};

/// A per-lane rotation: `K` input vectors and a point in, the rotated point out.
pub(crate) trait RotOp<T: Real, S: Simd<T>, const K: usize>: Copy {
    fn apply(&self, s: S, ins: [S::V; K], p: [S::V; 3]) -> [S::V; 3];
}

/// Rounds to the nearest integer (ties to even) for `|y| < 2²²` (f32) or `2⁵¹` (f64):
/// adding 1.5·2^p pushes the fraction bits out. Pure add/sub, so it runs on every tier.
#[inline(always)]
fn round_magic<T: Real, S: Simd<T>>(s: S, y: S::V) -> S::V {
    let m =
        s.splat(T::from_f64(if is_f32::<T>() { 12_582_912.0 } else { 6_755_399_441_055_744.0 }));
    s.sub(s.add(y, m), m)
}

#[inline(always)]
pub(crate) fn is_f32<T: Real>() -> bool {
    // Folded at compile time: every use is a branch on a constant.
    T::EPSILON > T::from_f64(1e-10)
}

/// Largest `|x|` for which [`sin_cos`] keeps its accuracy: `k·P1` must stay exact.
#[inline(always)]
pub(crate) fn trig_limit<T: Real>() -> T {
    T::from_f64(if is_f32::<T>() { 8192.0 } else { 524_288.0 })
}

/// `(sin x, cos x)` for `|x| ≤ trig_limit()`, within two ulp of 1 on every tier, in
/// multiplies and adds only.
///
/// `f32::sin_cos` is a library call per element and keeps a loop scalar. Here: Cody–Waite
/// reduction by π/2 with a three-part constant (the π/4 split of Cephes `sinf`, doubled, for
/// f32; fdlibm's 33-bit split for f64), Taylor polynomials on [−π/4, π/4] (the first omitted
/// terms, r¹¹/11! ≈ 2e-9 and r¹⁷/17! ≈ 5e-17, are below half an ulp), and the quadrant
/// `q = k mod 4 ∈ {−2, …, 2}` applied without selects: `cos(qπ/2) = (6 − 7q² + q⁴)/6` and
/// `sin(qπ/2) = (4q − q³)/3` hold exactly at those five integers.
#[inline(always)]
pub(crate) fn sin_cos<T: Real, S: Simd<T>>(s: S, x: S::V) -> (S::V, S::V) {
    let f = |v: f64| s.splat(T::from_f64(v));
    let (p1, p2, p3) = if is_f32::<T>() {
        (f(1.5703125), f(0.0004837512969970703), f(7.549789954891882e-8))
    } else {
        (f(1.5707963267341256), f(6.077100506303966e-11), f(2.0222662487111665e-21))
    };
    let k = round_magic(s, s.mul(x, f(std::f64::consts::FRAC_2_PI)));
    let r = s.neg_mul_add(k, p3, s.neg_mul_add(k, p2, s.neg_mul_add(k, p1, x)));
    let r2 = s.mul(r, r);
    let poly = |c: &[f64]| {
        let mut acc = f(c[c.len() - 1]);
        for &cf in c[..c.len() - 1].iter().rev() {
            acc = s.mul_add(r2, acc, f(cf));
        }
        acc
    };
    // 1/n! with alternating signs: odd n from 3 (sine), even n from 2 (cosine).
    const SIN: [f64; 7] = [
        -1.0 / 6.0,
        1.0 / 120.0,
        -1.0 / 5040.0,
        1.0 / 362_880.0,
        -1.0 / 39_916_800.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 1_307_674_368_000.0,
    ];
    const COS: [f64; 8] = [
        -0.5,
        1.0 / 24.0,
        -1.0 / 720.0,
        1.0 / 40_320.0,
        -1.0 / 3_628_800.0,
        1.0 / 479_001_600.0,
        -1.0 / 87_178_291_200.0,
        1.0 / 20_922_789_888_000.0,
    ];
    let (ns, nc) = if is_f32::<T>() { (4, 5) } else { (7, 8) };
    let sr = s.mul_add(s.mul(r, r2), poly(&SIN[..ns]), r);
    let cr = s.mul_add(r2, poly(&COS[..nc]), f(1.0));
    let q = s.neg_mul_add(f(4.0), round_magic(s, s.mul(k, f(0.25))), k);
    let q2 = s.mul(q, q);
    let a = s.mul(s.mul_add(q2, s.sub(q2, f(7.0)), f(6.0)), f(1.0 / 6.0));
    let b = s.mul(s.mul(q, s.sub(f(4.0), q2)), f(1.0 / 3.0));
    // sin(r + qπ/2) = sin r·A + cos r·B; cos(r + qπ/2) = cos r·A − sin r·B.
    (s.mul_add(cr, b, s.mul(sr, a)), s.neg_mul_add(sr, b, s.mul(cr, a)))
}

/// `p + w·t + u × t` with `t = sc·(u × p)`: the sandwich `q p q̄ / |q|²` for
/// `sc = 2/|q|²` (and the plain sandwich for `sc = 2`), in the engine's arithmetic order.
#[inline(always)]
fn sandwich<T: Real, S: Simd<T>>(s: S, q: [S::V; 4], sc: S::V, p: [S::V; 3]) -> [S::V; 3] {
    let [w, ux, uy, uz] = q;
    let (ax, ay, az) = (s.mul(sc, ux), s.mul(sc, uy), s.mul(sc, uz));
    let [x, y, z] = p;
    let tx = s.neg_mul_add(az, y, s.mul(ay, z));
    let ty = s.neg_mul_add(ax, z, s.mul(az, x));
    let tz = s.neg_mul_add(ay, x, s.mul(ax, y));
    [
        s.neg_mul_add(uz, ty, s.mul_add(uy, tz, s.mul_add(w, tx, x))),
        s.neg_mul_add(ux, tz, s.mul_add(uz, tx, s.mul_add(w, ty, y))),
        s.neg_mul_add(uy, tx, s.mul_add(ux, ty, s.mul_add(w, tz, z))),
    ]
}

/// Per-point quaternions. With `renorm`, rotates by `q/|q|` using two Newton steps for
/// `1/|q|²` from 1 (error `(1 − |q|²)⁴`: below one ulp for the `|q|² − 1` the validated
/// paths accept), so no division is needed.
#[derive(Clone, Copy)]
pub(crate) struct QuatOp {
    pub(crate) renorm: bool,
}

impl<T: Real, S: Simd<T>> RotOp<T, S, 4> for QuatOp {
    #[inline(always)]
    fn apply(&self, s: S, q: [S::V; 4], p: [S::V; 3]) -> [S::V; 3] {
        let two = s.splat(T::TWO);
        let sc = if self.renorm {
            let n2 = s.mul_add(
                q[3],
                q[3],
                s.mul_add(q[2], q[2], s.mul_add(q[1], q[1], s.mul(q[0], q[0]))),
            );
            let r1 = s.sub(two, n2);
            let r2 = s.mul(r1, s.neg_mul_add(n2, r1, two));
            s.mul(two, r2)
        } else {
            two
        };
        sandwich(s, q, sc, p)
    }
}

/// The memory roof of per-point work: reads the `K` per-point values and the point, and
/// writes `p + 0·Σ values`, the point itself (−0 becomes +0). `0·v` cannot be folded away
/// (it is NaN for an infinite `v`), so every input is really loaded.
#[derive(Clone, Copy)]
pub(crate) struct TrafficRoof;

impl<T: Real, S: Simd<T>, const K: usize> RotOp<T, S, K> for TrafficRoof {
    #[inline(always)]
    fn apply(&self, s: S, ins: [S::V; K], p: [S::V; 3]) -> [S::V; 3] {
        let sum = ins.into_iter().fold(s.splat(T::ZERO), |a, v| s.add(a, v));
        let zero = s.mul(sum, s.splat(T::ZERO));
        [s.add(p[0], zero), s.add(p[1], zero), s.add(p[2], zero)]
    }
}

/// Per-point quaternions turned into their matrices inside the loop, then applied.
#[derive(Clone, Copy)]
pub(crate) struct InRegisterOp;

impl<T: Real, S: Simd<T>> RotOp<T, S, 4> for InRegisterOp {
    #[inline(always)]
    fn apply(&self, s: S, q: [S::V; 4], p: [S::V; 3]) -> [S::V; 3] {
        let [w, x, y, z] = q;
        let two = s.splat(T::TWO);
        let one = s.splat(T::ONE);
        let (x2, y2, z2) = (s.mul(two, x), s.mul(two, y), s.mul(two, z));
        let (xx, yy, zz) = (s.mul(x2, x), s.mul(y2, y), s.mul(z2, z));
        let (xy, xz, yz) = (s.mul(x2, y), s.mul(x2, z), s.mul(y2, z));
        let (wx, wy, wz) = (s.mul(x2, w), s.mul(y2, w), s.mul(z2, w));
        let m = [
            s.sub(one, s.add(yy, zz)),
            s.sub(xy, wz),
            s.add(xz, wy),
            s.add(xy, wz),
            s.sub(one, s.add(xx, zz)),
            s.sub(yz, wx),
            s.sub(xz, wy),
            s.add(yz, wx),
            s.sub(one, s.add(xx, yy)),
        ];
        mat_apply(s, &m, p)
    }
}

#[inline(always)]
fn mat_apply<T: Real, S: Simd<T>>(s: S, m: &[S::V; 9], p: [S::V; 3]) -> [S::V; 3] {
    let [x, y, z] = p;
    [
        s.mul_add(m[2], z, s.mul_add(m[1], y, s.mul(m[0], x))),
        s.mul_add(m[5], z, s.mul_add(m[4], y, s.mul(m[3], x))),
        s.mul_add(m[8], z, s.mul_add(m[7], y, s.mul(m[6], x))),
    ]
}

/// Per-point materialized matrices (nine coefficient streams).
#[derive(Clone, Copy)]
pub(crate) struct MatOp;

impl<T: Real, S: Simd<T>> RotOp<T, S, 9> for MatOp {
    #[inline(always)]
    fn apply(&self, s: S, m: [S::V; 9], p: [S::V; 3]) -> [S::V; 3] {
        mat_apply(s, &m, p)
    }
}

/// Per-point Euler angles: half-angle sines and cosines, the canonical three-factor product,
/// its components moved to their axes by a 0/1 matrix (loop-invariant, so no selects), then
/// the sandwich.
#[derive(Clone, Copy)]
pub(crate) struct EulerOp<T> {
    pub(crate) proper: bool,
    pub(crate) sigma: T,
    pub(crate) half: T,
    /// `perm[c][s]` = 1 when canonical component `s` (qi, qj, qk) goes to axis `c`.
    pub(crate) perm: [[T; 3]; 3],
}

impl<T: Real> EulerOp<T> {
    /// `to_radians` is the factor from the angle unit to radians; the angle streams are
    /// expected in composition order (reversed by the caller for extrinsic conventions).
    pub(crate) fn new(plan: EulerPlan, to_radians: T) -> Self {
        let mut perm = [[T::ZERO; 3]; 3];
        for (s, &slot) in plan.slot.iter().enumerate() {
            perm[slot - 1][s] = T::ONE;
        }
        Self {
            proper: plan.proper,
            sigma: T::from_f64(plan.parity),
            half: to_radians * T::from_f64(0.5),
            perm,
        }
    }

    /// Largest `|angle|` (in the caller's unit) [`sin_cos`] serves.
    pub(crate) fn limit(&self) -> T {
        trig_limit::<T>() / self.half.abs()
    }

    /// The unit quaternion `[w, x, y, z]` of one vector of angle triples.
    #[inline(always)]
    pub(crate) fn quat<S: Simd<T>>(&self, s: S, a: [S::V; 3]) -> [S::V; 4] {
        let h = s.splat(self.half);
        let (sa, ca) = sin_cos(s, s.mul(a[0], h));
        let (sb, cb) = sin_cos(s, s.mul(a[1], h));
        let (sc, cc) = sin_cos(s, s.mul(a[2], h));
        let sg = s.splat(self.sigma);
        let w0 = s.mul(ca, cb);
        let qa = s.mul(sa, cb);
        let qb = s.mul(ca, sb);
        let qc = s.mul(sa, sb);
        // Expanded products of q_i(a)·q_j(b)·q_{i|k}(c) with e_i × e_j = σ e_k.
        let c = if self.proper {
            [
                s.neg_mul_add(qa, sc, s.mul(w0, cc)),
                s.mul_add(w0, sc, s.mul(qa, cc)),
                s.mul_add(qc, sc, s.mul(qb, cc)),
                s.mul(sg, s.neg_mul_add(qb, sc, s.mul(qc, cc))),
            ]
        } else {
            [
                s.neg_mul_add(s.mul(sg, qc), sc, s.mul(w0, cc)),
                s.mul_add(s.mul(sg, qb), sc, s.mul(qa, cc)),
                s.neg_mul_add(s.mul(sg, qa), sc, s.mul(qb, cc)),
                s.mul_add(w0, sc, s.mul(s.mul(sg, qc), cc)),
            ]
        };
        let pm = |row: [T; 3]| {
            let [r0, r1, r2] = row.map(|v| s.splat(v));
            s.mul_add(r2, c[3], s.mul_add(r1, c[2], s.mul(r0, c[1])))
        };
        [c[0], pm(self.perm[0]), pm(self.perm[1]), pm(self.perm[2])]
    }
}

impl<T: Real, S: Simd<T>> RotOp<T, S, 3> for EulerOp<T> {
    #[inline(always)]
    fn apply(&self, s: S, a: [S::V; 3], p: [S::V; 3]) -> [S::V; 3] {
        let q = self.quat(s, a);
        sandwich(s, q, s.splat(T::TWO), p)
    }
}

/// Per-point times on the geodesic `q(t) = cos(tφ/2)·q0 + sin(tφ/2)·p` (see
/// [`Geodesic`](super::kernels::Geodesic)), then the sandwich.
#[derive(Clone, Copy)]
pub(crate) struct TimeOp<T> {
    pub(crate) q0: [T; 4],
    pub(crate) p: [T; 4],
    pub(crate) half_phi: T,
}

impl<T: Real> TimeOp<T> {
    #[inline(always)]
    pub(crate) fn quat<S: Simd<T>>(&self, s: S, t: S::V) -> [S::V; 4] {
        let (sn, cs) = sin_cos(s, s.mul(t, s.splat(self.half_phi)));
        std::array::from_fn(|k| s.mul_add(sn, s.splat(self.p[k]), s.mul(cs, s.splat(self.q0[k]))))
    }
}

impl<T: Real, S: Simd<T>> RotOp<T, S, 1> for TimeOp<T> {
    #[inline(always)]
    fn apply(&self, s: S, t: [S::V; 1], p: [S::V; 3]) -> [S::V; 3] {
        let q = self.quat(s, t[0]);
        sandwich(s, q, s.splat(T::TWO), p)
    }
}

#[inline(always)]
fn load_k<T: Real, S: Simd<T>, const K: usize>(s: S, a: &[&[T]; K], i: usize) -> [S::V; K] {
    std::array::from_fn(|k| s.load(&a[k][i..]))
}

/// The tail: the elements from `i` on (fewer than `LANES`) through partial loads — masked
/// on the AVX tiers — so the same vector code runs on them.
#[inline(always)]
fn load_k_partial<T: Real, S: Simd<T>, const K: usize>(s: S, a: &[&[T]; K], i: usize) -> [S::V; K] {
    std::array::from_fn(|k| s.load_partial(&a[k][i..]))
}

#[inline(always)]
fn store3_partial<T: Real, S: Simd<T>>(s: S, d: [&mut [T]; 3], i: usize, r: [S::V; 3]) {
    let [dx, dy, dz] = d;
    s.store_partial(&mut dx[i..], r[0]);
    s.store_partial(&mut dy[i..], r[1]);
    s.store_partial(&mut dz[i..], r[2]);
}

/// Stores one block of rotated points at `i`: streaming stores (bypassing the caches where
/// the address is aligned for them, else plain stores) or ordinary ones.
#[inline(always)]
fn store3<T: Real, S: Simd<T>>(s: S, d: [&mut [T]; 3], i: usize, r: [S::V; 3], stream: bool) {
    let [dx, dy, dz] = d;
    if stream {
        s.store_stream(&mut dx[i..], r[0]);
        s.store_stream(&mut dy[i..], r[1]);
        s.store_stream(&mut dz[i..], r[2]);
    } else {
        s.store(&mut dx[i..], r[0]);
        s.store(&mut dy[i..], r[1]);
        s.store(&mut dz[i..], r[2]);
    }
}

/// Runs `op` over `src` into `dst` (all arrays already of one length).
#[inline(always)]
pub(crate) fn drive<T: Real, S: Simd<T>, const K: usize, O: RotOp<T, S, K>>(
    s: S,
    op: O,
    ins: [&[T]; K],
    src: [&[T]; 3],
    dst: [&mut [T]; 3],
    stream: bool,
) {
    // Everything cut to one length and the loop bound written as `i + LANES <= n`: the
    // compiler then proves every load and store in bounds and drops the checks.
    let n = dst[0].len();
    let ins: [&[T]; K] = std::array::from_fn(|k| &ins[k][..n]);
    let src: [&[T]; 3] = std::array::from_fn(|k| &src[k][..n]);
    let [dx, dy, dz] = dst;
    let (dx, dy, dz) = (&mut dx[..n], &mut dy[..n], &mut dz[..n]);
    let mut i = 0;
    while i + S::LANES <= n {
        let r = op.apply(s, load_k(s, &ins, i), load_k(s, &src, i));
        store3(s, [&mut *dx, &mut *dy, &mut *dz], i, r, stream);
        i += S::LANES;
    }
    if stream {
        s.stream_fence();
    }
    if i < n {
        let r = op.apply(s, load_k_partial(s, &ins, i), load_k_partial(s, &src, i));
        store3_partial(s, [dx, dy, dz], i, r);
    }
}

/// Runs `op` over `pts` in place (all arrays already of one length).
#[inline(always)]
pub(crate) fn drive_in_place<T: Real, S: Simd<T>, const K: usize, O: RotOp<T, S, K>>(
    s: S,
    op: O,
    ins: [&[T]; K],
    pts: [&mut [T]; 3],
) {
    let n = pts[0].len();
    let ins: [&[T]; K] = std::array::from_fn(|k| &ins[k][..n]);
    let [px, py, pz] = pts;
    let (px, py, pz) = (&mut px[..n], &mut py[..n], &mut pz[..n]);
    let mut i = 0;
    while i + S::LANES <= n {
        let p = [s.load(&px[i..]), s.load(&py[i..]), s.load(&pz[i..])];
        let r = op.apply(s, load_k(s, &ins, i), p);
        s.store(&mut px[i..], r[0]);
        s.store(&mut py[i..], r[1]);
        s.store(&mut pz[i..], r[2]);
        i += S::LANES;
    }
    if i < n {
        let p = [s.load_partial(&px[i..]), s.load_partial(&py[i..]), s.load_partial(&pz[i..])];
        let r = op.apply(s, load_k_partial(s, &ins, i), p);
        store3_partial(s, [px, py, pz], i, r);
    }
}

/// [`drive`] as a [`Kernel`] for [`crate::dispatch::run`].
pub(crate) struct Apply<'a, T, O, const K: usize> {
    pub(crate) op: O,
    pub(crate) ins: [&'a [T]; K],
    pub(crate) src: [&'a [T]; 3],
    pub(crate) dst: [&'a mut [T]; 3],
    /// Streaming (cache-bypassing) stores, for outputs larger than the caches.
    pub(crate) stream: bool,
}

impl<T: Real, O, const K: usize> Kernel<T> for Apply<'_, T, O, K>
where
    O: Copy + AnyTier<T, K>,
{
    type Output = ();
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) {
        O::drive_out(self.op, s, self.ins, self.src, self.dst, self.stream);
    }
}

/// [`drive_in_place`] as a [`Kernel`] for [`crate::dispatch::run`].
pub(crate) struct ApplyInPlace<'a, T, O, const K: usize> {
    pub(crate) op: O,
    pub(crate) ins: [&'a [T]; K],
    pub(crate) pts: [&'a mut [T]; 3],
}

impl<T: Real, O, const K: usize> Kernel<T> for ApplyInPlace<'_, T, O, K>
where
    O: Copy + AnyTier<T, K>,
{
    type Output = ();
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) {
        O::drive_in(self.op, s, self.ins, self.pts);
    }
}

/// An op usable on every tier: Rust cannot express "`RotOp<T, S, K>` for all `S`" as a bound,
/// so each op states it through this trait.
pub(crate) trait AnyTier<T: Real, const K: usize>: Sized {
    fn drive_out<S: Simd<T>>(
        self,
        s: S,
        ins: [&[T]; K],
        src: [&[T]; 3],
        dst: [&mut [T]; 3],
        stream: bool,
    );
    fn drive_in<S: Simd<T>>(self, s: S, ins: [&[T]; K], pts: [&mut [T]; 3]);
    #[allow(clippy::too_many_arguments)]
    fn checked_out<S: Simd<T>, C: Check<T, K>>(
        self,
        s: S,
        check: C,
        ins: [&[T]; K],
        src: [&[T]; 3],
        dst: [&mut [T]; 3],
        stream: bool,
        chunk: usize,
    ) -> Vec<usize>;
    fn checked_in<S: Simd<T>, C: Check<T, K>>(
        self,
        s: S,
        check: C,
        ins: [&[T]; K],
        pts: [&mut [T]; 3],
        chunk: usize,
    ) -> Vec<usize>;
}

macro_rules! any_tier {
    ($op:ty, $k:literal) => {
        impl<T: Real> AnyTier<T, $k> for $op {
            #[inline(always)]
            fn drive_out<S: Simd<T>>(
                self,
                s: S,
                ins: [&[T]; $k],
                src: [&[T]; 3],
                dst: [&mut [T]; 3],
                stream: bool,
            ) {
                drive(s, self, ins, src, dst, stream)
            }
            #[inline(always)]
            fn drive_in<S: Simd<T>>(self, s: S, ins: [&[T]; $k], pts: [&mut [T]; 3]) {
                drive_in_place(s, self, ins, pts)
            }
            #[inline(always)]
            fn checked_out<S: Simd<T>, C: Check<T, $k>>(
                self,
                s: S,
                check: C,
                ins: [&[T]; $k],
                src: [&[T]; 3],
                dst: [&mut [T]; 3],
                stream: bool,
                chunk: usize,
            ) -> Vec<usize> {
                checked_drive(s, self, check, ins, src, dst, stream, chunk)
            }
            #[inline(always)]
            fn checked_in<S: Simd<T>, C: Check<T, $k>>(
                self,
                s: S,
                check: C,
                ins: [&[T]; $k],
                pts: [&mut [T]; 3],
                chunk: usize,
            ) -> Vec<usize> {
                checked_drive_in_place(s, self, check, ins, pts, chunk)
            }
        }
    };
}
any_tier!(QuatOp, 4);
any_tier!(InRegisterOp, 4);
any_tier!(MatOp, 9);
any_tier!(EulerOp<T>, 3);
any_tier!(TimeOp<T>, 1);
any_tier!(TrafficRoof, 4);
any_tier!(TrafficRoof, 3);
any_tier!(TrafficRoof, 1);

/// Per-element Euler angles to quaternions on one tier: three angle streams in
/// (composition order), four component streams out.
pub(crate) struct EulerToQuat<'a, T> {
    pub(crate) op: EulerOp<T>,
    pub(crate) angles: [&'a [T]; 3],
    pub(crate) out: [&'a mut [T]; 4],
}

impl<T: Real> Kernel<T> for EulerToQuat<'_, T> {
    type Output = ();
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) {
        let n = self.out[0].len();
        let a: [&[T]; 3] = std::array::from_fn(|k| &self.angles[k][..n]);
        let [ow, ox, oy, oz] = self.out;
        let mut out = [&mut ow[..n], &mut ox[..n], &mut oy[..n], &mut oz[..n]];
        let mut i = 0;
        while i + S::LANES <= n {
            let q = self.op.quat(s, load_k(s, &a, i));
            for (o, v) in out.iter_mut().zip(q) {
                s.store(&mut o[i..], v);
            }
            i += S::LANES;
        }
        if i < n {
            let q = self.op.quat(s, load_k_partial(s, &a, i));
            for (o, v) in out.iter_mut().zip(q) {
                s.store_partial(&mut o[i..], v);
            }
        }
    }
}

/// A per-lane measure of how far an element is from what the tier op handles exactly: the
/// chunk is clean when the measures sum to at most [`Check::budget`] (a sufficient test —
/// each term is then within budget — written in adds and multiplies so it runs on every
/// tier; NaN and infinity make the sum fail).
pub(crate) trait Check<T: Real, const K: usize>: Copy {
    fn badness<S: Simd<T>>(&self, s: S, v: [S::V; K]) -> S::V;
    fn budget(&self) -> T;
}

/// `(|q|² − 1)²` against `tol²`.
#[derive(Clone, Copy)]
pub(crate) struct UnitCheck<T>(pub(crate) T);

impl<T: Real> Check<T, 4> for UnitCheck<T> {
    #[inline(always)]
    fn badness<S: Simd<T>>(&self, s: S, q: [S::V; 4]) -> S::V {
        let n2 =
            s.mul_add(q[3], q[3], s.mul_add(q[2], q[2], s.mul_add(q[1], q[1], s.mul(q[0], q[0]))));
        let d = s.sub(n2, s.splat(T::ONE));
        s.mul(d, d)
    }
    fn budget(&self) -> T {
        // 1% inside the tolerance, so an element at its very edge, where the tier's rounding
        // of |q|² could differ from the per-element test's, is left to the exact test.
        let t = self.0 * T::from_f64(0.99);
        t * t
    }
}

/// Sum of squared inputs against `limit²` (angles or times within the vector sine's range).
#[derive(Clone, Copy)]
pub(crate) struct RangeCheck<T>(pub(crate) T);

impl<T: Real, const K: usize> Check<T, K> for RangeCheck<T> {
    #[inline(always)]
    fn badness<S: Simd<T>>(&self, s: S, v: [S::V; K]) -> S::V {
        v.iter().fold(s.splat(T::ZERO), |acc, &x| s.mul_add(x, x, acc))
    }
    fn budget(&self) -> T {
        let t = self.0 * T::from_f64(0.99);
        t * t
    }
}

/// The running per-chunk sums of [`ChunkCheck`]: the check's badness and `x − x` over the
/// coordinates (exactly 0 while every point is finite, NaN otherwise).
#[inline(always)]
fn accumulate<T: Real, S: Simd<T>, C: Check<T, K>, const K: usize>(
    s: S,
    check: &C,
    acc: (S::V, S::V),
    v: [S::V; K],
    p: [S::V; 3],
) -> (S::V, S::V) {
    let [x, y, z] = p;
    (
        s.add(acc.0, check.badness(s, v)),
        s.add(acc.1, s.add(s.add(s.sub(x, x), s.sub(y, y)), s.sub(z, z))),
    )
}

/// The verdict on a chunk's sums, lanes added in order (the same on every path, so a chunk
/// is judged alike wherever it is checked).
#[inline(always)]
fn verdict<T: Real, S: Simd<T>, C: Check<T, K>, const K: usize>(
    s: S,
    check: &C,
    acc: (S::V, S::V),
) -> bool {
    let mut b = [[T::ZERO; MAX_LANES]; 2];
    s.store(&mut b[0], acc.0);
    s.store(&mut b[1], acc.1);
    let sum = |a: &[T]| a[..S::LANES].iter().fold(T::ZERO, |acc, &v| acc + v);
    sum(&b[0]) <= check.budget() && sum(&b[1]) == T::ZERO
}

/// The verdict on a partial vector of `r` elements (masked-off lanes, loaded as zeros, are
/// left out of the sums): the tail is then tested and rotated like any whole vector.
#[inline(always)]
fn tail_ok<T: Real, S: Simd<T>, C: Check<T, K>, const K: usize>(
    s: S,
    check: &C,
    v: [S::V; K],
    p: [S::V; 3],
    r: usize,
) -> bool {
    let zero = s.splat(T::ZERO);
    let acc = accumulate(s, check, (zero, zero), v, p);
    let mut b = [[T::ZERO; MAX_LANES]; 2];
    s.store(&mut b[0], acc.0);
    s.store(&mut b[1], acc.1);
    let sum = |a: &[T]| a[..r].iter().fold(T::ZERO, |acc, &v| acc + v);
    sum(&b[0]) <= check.budget() && sum(&b[1]) == T::ZERO
}

/// Fused check-and-apply over a span, `chunk` elements at a time (a multiple of every lane
/// count): each vector is tested and rotated in the same pass over the inputs, so they are
/// read once from memory; a partial last vector goes through masked loads and stores and
/// the same code. A chunk that fails the test is still written (with whatever the tier op gives) and its index returned: the caller must
/// redo it element by element. Streaming stores are fenced once, at the end.
///
/// Measured (AVX-512, f32, 10M points, 2 threads, back-to-back runs on the shared
/// machine): `Validation::Normalize` 22.0 → 17.7 ms and `SkipAndFlag` 22.4 → 17.9 ms, the
/// raw sandwich taking 15.5–17.9 ms; fused Euler 25.3 → 17.8 ms, deskew 15.4 → 12.8 ms.
/// Before, each 512-point chunk was checked, then rotated from L1: two dispatches and a
/// store fence per chunk.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn checked_drive<T: Real, S: Simd<T>, const K: usize, O, C>(
    s: S,
    op: O,
    check: C,
    ins: [&[T]; K],
    src: [&[T]; 3],
    dst: [&mut [T]; 3],
    stream: bool,
    chunk: usize,
) -> Vec<usize>
where
    O: RotOp<T, S, K>,
    C: Check<T, K>,
{
    let n = dst[0].len();
    let ins: [&[T]; K] = std::array::from_fn(|k| &ins[k][..n]);
    let src: [&[T]; 3] = std::array::from_fn(|k| &src[k][..n]);
    let [dx, dy, dz] = dst;
    let (dx, dy, dz) = (&mut dx[..n], &mut dy[..n], &mut dz[..n]);
    let mut redo = Vec::new();
    let mut a = 0;
    let mut c = 0;
    while a < n {
        let b = (a + chunk).min(n);
        let zero = s.splat(T::ZERO);
        let mut acc = (zero, zero);
        let mut i = a;
        while i + S::LANES <= b {
            let (v, p) = (load_k(s, &ins, i), load_k(s, &src, i));
            acc = accumulate(s, &check, acc, v, p);
            let r = op.apply(s, v, p);
            store3(s, [&mut *dx, &mut *dy, &mut *dz], i, r, stream);
            i += S::LANES;
        }
        let mut ok = true;
        if i < b {
            let (v, p) = (load_k_partial(s, &ins, i), load_k_partial(s, &src, i));
            ok = tail_ok(s, &check, v, p, b - i);
            store3_partial(s, [&mut *dx, &mut *dy, &mut *dz], i, op.apply(s, v, p));
        }
        if !(ok && verdict(s, &check, acc)) {
            redo.push(c);
        }
        a = b;
        c += 1;
    }
    if stream {
        s.stream_fence();
    }
    redo
}

/// [`checked_drive`] in place: each chunk is tested first and rotated only if clean (its
/// second read hits L1); the indices of the other chunks, left untouched, are returned.
#[inline(always)]
pub(crate) fn checked_drive_in_place<T: Real, S: Simd<T>, const K: usize, O, C>(
    s: S,
    op: O,
    check: C,
    ins: [&[T]; K],
    pts: [&mut [T]; 3],
    chunk: usize,
) -> Vec<usize>
where
    O: RotOp<T, S, K>,
    C: Check<T, K>,
{
    let n = pts[0].len();
    let ins: [&[T]; K] = std::array::from_fn(|k| &ins[k][..n]);
    let [px, py, pz] = pts;
    let (px, py, pz) = (&mut px[..n], &mut py[..n], &mut pz[..n]);
    let mut redo = Vec::new();
    let mut a = 0;
    let mut c = 0;
    while a < n {
        let b = (a + chunk).min(n);
        let zero = s.splat(T::ZERO);
        let mut acc = (zero, zero);
        let mut i = a;
        while i + S::LANES <= b {
            let p = [s.load(&px[i..]), s.load(&py[i..]), s.load(&pz[i..])];
            acc = accumulate(s, &check, acc, load_k(s, &ins, i), p);
            i += S::LANES;
        }
        let tail = |px: &[T], py: &[T], pz: &[T]| {
            let p = [s.load_partial(&px[i..]), s.load_partial(&py[i..]), s.load_partial(&pz[i..])];
            (load_k_partial(s, &ins, i), p)
        };
        let ok = i == b || {
            let (v, p) = tail(px, py, pz);
            tail_ok(s, &check, v, p, b - i)
        };
        if !(ok && verdict(s, &check, acc)) {
            redo.push(c);
        } else {
            let mut j = a;
            while j + S::LANES <= b {
                let p = [s.load(&px[j..]), s.load(&py[j..]), s.load(&pz[j..])];
                let r = op.apply(s, load_k(s, &ins, j), p);
                s.store(&mut px[j..], r[0]);
                s.store(&mut py[j..], r[1]);
                s.store(&mut pz[j..], r[2]);
                j += S::LANES;
            }
            if i < b {
                let (v, p) = tail(px, py, pz);
                store3_partial(s, [&mut *px, &mut *py, &mut *pz], i, op.apply(s, v, p));
            }
        }
        a = b;
        c += 1;
    }
    redo
}

/// [`checked_drive`] / [`checked_drive_in_place`] as a [`Kernel`]: `dst` of `None` means
/// in place on `pts`.
pub(crate) struct CheckedApply<'a, T, O, C, const K: usize> {
    pub(crate) op: O,
    pub(crate) check: C,
    pub(crate) ins: [&'a [T]; K],
    pub(crate) src: [&'a [T]; 3],
    pub(crate) dst: [&'a mut [T]; 3],
    pub(crate) stream: bool,
    pub(crate) chunk: usize,
}

impl<T: Real, O, C, const K: usize> Kernel<T> for CheckedApply<'_, T, O, C, K>
where
    O: Copy + AnyTier<T, K>,
    C: Check<T, K>,
{
    type Output = Vec<usize>;
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) -> Vec<usize> {
        O::checked_out(
            self.op,
            s,
            self.check,
            self.ins,
            self.src,
            self.dst,
            self.stream,
            self.chunk,
        )
    }
}

/// In-place [`CheckedApply`].
pub(crate) struct CheckedApplyInPlace<'a, T, O, C, const K: usize> {
    pub(crate) op: O,
    pub(crate) check: C,
    pub(crate) ins: [&'a [T]; K],
    pub(crate) pts: [&'a mut [T]; 3],
    pub(crate) chunk: usize,
}

impl<T: Real, O, C, const K: usize> Kernel<T> for CheckedApplyInPlace<'_, T, O, C, K>
where
    O: Copy + AnyTier<T, K>,
    C: Check<T, K>,
{
    type Output = Vec<usize>;
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) -> Vec<usize> {
        O::checked_in(self.op, s, self.check, self.ins, self.pts, self.chunk)
    }
}

/// The chunk test alone over a span, `chunk` elements at a time: the indices of the chunks
/// that fail it (a read-only pass at memory speed).
pub(crate) struct SpanCheck<'a, T, C, const K: usize> {
    pub(crate) check: C,
    pub(crate) ins: [&'a [T]; K],
    pub(crate) src: [&'a [T]; 3],
    pub(crate) chunk: usize,
}

impl<T: Real, C: Check<T, K>, const K: usize> Kernel<T> for SpanCheck<'_, T, C, K> {
    type Output = Vec<usize>;
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) -> Vec<usize> {
        let n = self.src[0].len();
        let ins: [&[T]; K] = std::array::from_fn(|k| &self.ins[k][..n]);
        let src: [&[T]; 3] = std::array::from_fn(|k| &self.src[k][..n]);
        let mut suspects = Vec::new();
        let (mut a, mut c) = (0, 0);
        while a < n {
            let b = (a + self.chunk).min(n);
            let zero = s.splat(T::ZERO);
            let mut acc = (zero, zero);
            let mut i = a;
            while i + S::LANES <= b {
                acc = accumulate(s, &self.check, acc, load_k(s, &ins, i), load_k(s, &src, i));
                i += S::LANES;
            }
            let ok = i == b || {
                let (v, p) = (load_k_partial(s, &ins, i), load_k_partial(s, &src, i));
                tail_ok(s, &self.check, v, p, b - i)
            };
            if !(ok && verdict(s, &self.check, acc)) {
                suspects.push(c);
            }
            a = b;
            c += 1;
        }
        suspects
    }
}

/// Whether the whole-vector part of a chunk (all but the last `n % LANES` elements) is
/// clean: inputs within the check's budget and every point finite. `Some(body length)`
/// when clean, `None` when the exact per-element check must decide.
pub(crate) struct ChunkCheck<'a, T, C, const K: usize> {
    pub(crate) check: C,
    pub(crate) ins: [&'a [T]; K],
    pub(crate) src: [&'a [T]; 3],
}

impl<T: Real, C: Check<T, K>, const K: usize> Kernel<T> for ChunkCheck<'_, T, C, K> {
    type Output = Option<usize>;
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) -> Option<usize> {
        let n = self.src[0].len();
        let ins: [&[T]; K] = std::array::from_fn(|k| &self.ins[k][..n]);
        let src: [&[T]; 3] = std::array::from_fn(|k| &self.src[k][..n]);
        let zero = s.splat(T::ZERO);
        let mut acc = (zero, zero);
        let mut i = 0;
        while i + S::LANES <= n {
            acc = accumulate(s, &self.check, acc, load_k(s, &ins, i), load_k(s, &src, i));
            i += S::LANES;
        }
        verdict(s, &self.check, acc).then_some(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Scalar;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    fn check<T: Real>(tol: f64) {
        let lim = trig_limit::<T>().to_f64();
        let mut xs: Vec<f64> = vec![0.0, 1e-30, -1e-8, FRAC_PI_4, FRAC_PI_2, PI, 1e3, lim, -lim];
        let mut x = -lim;
        while x <= lim {
            xs.push(x);
            x += lim / 100_000.0 * 1.000_123;
        }
        xs.extend((0..20_000).map(|i| (i as f64 - 10_000.0) * 1e-3));
        let mut worst: f64 = 0.0;
        for &x in &xs {
            let xt = T::from_f64(x);
            let (s, c) = sin_cos(Scalar, xt);
            let (es, ec) = xt.to_f64().sin_cos();
            worst = worst.max((s.to_f64() - es).abs()).max((c.to_f64() - ec).abs());
        }
        assert!(worst <= tol, "{}: worst abs error {worst:e}", T::NAME);
    }

    #[test]
    fn sin_cos_f32_within_two_ulp_of_one() {
        check::<f32>(2.0 * f64::from(f32::EPSILON));
    }

    #[test]
    fn sin_cos_f64_within_two_ulp_of_one() {
        check::<f64>(2.0 * f64::EPSILON);
    }
}
