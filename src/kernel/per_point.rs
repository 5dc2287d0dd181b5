//! Per-point rotation kernels: per lane, `K` input streams (a quaternion's four
//! components, three Euler angles, one time, nine matrix coefficients) and a point in, the
//! rotated point out — the [`RotOp`]s — and their drivers [`drive`] / [`drive_in_place`],
//! with the engine's one tail policy: the last partial block goes through partial (masked)
//! loads and stores and the same vector code, so results are bit-identical whatever the
//! chunking or thread count. The batch module builds the ops and owns the validation
//! policy; the checked drivers are in [`super::checked`].
//!
//! Arithmetic order is part of the specification: the FMA tiers differ from Scalar only by
//! fusing `mul_add`/`neg_mul_add`.

use super::checked::{Check, RangeCheck, checked_drive, checked_drive_in_place, drive_chunks};
use super::simd::{Kernel, Simd};
use super::trig::{ScaledSinCos, parity_sign, trig_limit};
use crate::Real;

/// A per-lane rotation: `K` input vectors and a point in, the rotated point out.
pub(crate) trait RotOp<T: Real, S: Simd<T>, const K: usize>: Copy {
    fn apply(&self, s: S, ins: [S::V; K], p: [S::V; 3]) -> [S::V; 3];
    /// [`RotOp::apply`] and the fused driver's chunk sum: `acc` plus `check`'s measure of
    /// the inputs and [`nonfinite_term`] of the point (so NaN and infinity fail the
    /// verdict). An op may take a cheaper sufficient term where its own work shows the
    /// inputs in range (the angle ops' fast path).
    #[inline(always)]
    fn apply_checked<C: Check<T, K>>(
        &self,
        s: S,
        check: &C,
        acc: S::V,
        ins: [S::V; K],
        p: [S::V; 3],
    ) -> ([S::V; 3], S::V) {
        let acc = s.add(check.accumulate(s, acc, ins), nonfinite_term(s, p));
        (self.apply(s, ins, p), acc)
    }
    /// The coordinate arrays `apply` works in: its point component `c` is array `axes()[c]`
    /// of the source and of the destination (the drivers pick the arrays once a span).
    fn axes(&self) -> [usize; 3] {
        [0, 1, 2]
    }
}

/// `v` reordered by `axes` (`axes[c]` is the index of the element that goes to `c`; a
/// permutation of 0, 1, 2).
#[inline(always)]
pub(crate) fn pick_axes<X>(v: [X; 3], axes: [usize; 3]) -> [X; 3] {
    let mut v = v.map(Some);
    axes.map(|a| v[a].take().expect("axes are a permutation of 0, 1, 2"))
}

/// `p + w·t + u × t` with `t = a × p`: the sandwich `q p q̄ / |q|²` for `a = (2/|q|²)·u`
/// (the plain sandwich for `a = 2u`; for `q` scaled by `√2`, `a = u`), in the engine's
/// arithmetic order.
#[inline(always)]
fn sandwich<T: Real, S: Simd<T>>(s: S, q: [S::V; 4], a: [S::V; 3], p: [S::V; 3]) -> [S::V; 3] {
    let [w, ux, uy, uz] = q;
    let [ax, ay, az] = a;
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
        let [_, ux, uy, uz] = q;
        if !self.renorm {
            return sandwich(s, q, [s.add(ux, ux), s.add(uy, uy), s.add(uz, uz)], p);
        }
        let sc = {
            let n2 = s.mul_add(
                q[3],
                q[3],
                s.mul_add(q[2], q[2], s.mul_add(q[1], q[1], s.mul(q[0], q[0]))),
            );
            let r1 = s.sub(two, n2);
            let r2 = s.mul(r1, s.neg_mul_add(n2, r1, two));
            s.add(r2, r2)
        };
        sandwich(s, q, [s.mul(sc, ux), s.mul(sc, uy), s.mul(sc, uz)], p)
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

/// Per-point Euler angles: half-angle sines and cosines, then, for a point, three axis
/// rotations by the full angles in the canonical frame ([`EulerOp::rotate`]), and for a
/// quaternion ([`EulerOp::quat`]) the canonical three-factor product.
///
/// The canonical quaternion `(w, v)` is that of the convention's axes `i, j, k` taken as
/// the frame's first, second and third; the rotation is `(w, P v)` with `P` the 0/1 matrix
/// that sends them to their axes. For an orthogonal `P`, `P(a × b) = det P·(Pa × Pb)`, so
/// `R(w, P v) = P·R(det P·w, v)·Pᵀ`: the kernel rotates the point read in canonical order
/// (source arrays picked by [`RotOp::axes`]) by `(det P·w, v)` and writes it back through
/// the same pick. The pick per vector this replaces (components moved to their axes by
/// index) went through the stack: callgrind, `examples/per_point_ir euler`, see the
/// per-point notes in docs/benchmarks.md.
///
/// `det P` is the convention's parity `σ` (`e_i × e_j = σ e_k`; both are the sign of the
/// permutation `(i, j, k)`), and the product with `σ = −1` is `φ(c₊(−a, −b, −c))`, where
/// `c₊` is the product with `σ = +1` and `φ(w, v) = (w, −v)` (`φ` turns the left-handed
/// product rule into the right-handed one, and an axis quaternion of angle `a` into that
/// of `−a`). So the kernel takes the half angles times `σ·half`, expands the product with
/// `σ = +1` and rotates by it as it is: `R(φ(c)) = R(−φ(c)) = R(σ·w, v)`. That is bit for
/// bit the rotation the `σ`-signed expansion gave (every product it forms is the same up
/// to sign), without its four multiplies by `σ` a vector; [`EulerOp::quat`] puts `σ` back
/// on the vector part.
#[derive(Clone, Copy)]
pub(crate) struct EulerOp<T> {
    pub(crate) proper: bool,
    pub(crate) sigma: T,
    pub(crate) half: T,
    /// `perm[c][s]` = 1 when canonical component `s` (qi, qj, qk) goes to axis `c`.
    pub(crate) perm: [[T; 3]; 3],
    /// `from[c]`: the canonical component that goes to axis `c`.
    pub(crate) from: [usize; 3],
    /// `to[s]`: the axis canonical component `s` goes to (`from` inverted).
    to: [usize; 3],
    /// Sines and cosines of `σ·half` times an angle (the kernel's half angles), the
    /// factor folded into their polynomials.
    trig: ScaledSinCos<T>,
}

impl<T: Real> EulerOp<T> {
    /// `slot[s]` is the component (1 = x, 2 = y, 3 = z) that receives canonical component
    /// `s` (qi, qj, qk); `proper` for conventions whose first and last axes agree; `parity`
    /// ±1 for an even or odd axis permutation; `to_radians` the factor from the angle unit.
    /// The angle streams are expected in composition order (reversed by the caller for
    /// extrinsic conventions).
    pub(crate) fn new(slot: [usize; 3], proper: bool, parity: f64, to_radians: T) -> Self {
        let mut perm = [[T::ZERO; 3]; 3];
        let mut from = [0; 3];
        for (s, &slot) in slot.iter().enumerate() {
            perm[slot - 1][s] = T::ONE;
            from[slot - 1] = s;
        }
        let to = slot.map(|c| c - 1);
        let inversions = (0..3).flat_map(|a| (a + 1..3).map(move |b| (a, b)));
        let odd = inversions.filter(|&(a, b)| to[a] > to[b]).count() % 2 == 1;
        // The kernel's product relies on det P = σ (see the type's docs).
        assert_eq!(odd, parity < 0.0, "axis slots {slot:?} disagree with parity {parity}");
        let half = to_radians * T::from_f64(0.5);
        let sigma = T::from_f64(parity);
        Self { proper, sigma, half, perm, from, to, trig: ScaledSinCos::new(sigma * half) }
    }

    /// Largest `|angle|` (in the caller's unit) [`sin_cos`] serves.
    pub(crate) fn limit(&self) -> T {
        trig_limit::<T>() / self.half.abs()
    }

    /// The unit quaternion `[w, x, y, z]` of one vector of angle triples.
    #[inline(always)]
    pub(crate) fn quat<S: Simd<T>>(&self, s: S, a: [S::V; 3]) -> [S::V; 4] {
        let (c, k) = self.canonical(s, a, self.trig.fast(s, &a));
        let sg = parity_sign(s, k);
        let sv = s.mul(sg, s.splat(self.sigma));
        // `φ` undone on the vector part; each axis takes one canonical component: a pick by
        // loop-invariant index.
        let v = [s.mul(c[1], sv), s.mul(c[2], sv), s.mul(c[3], sv)];
        [s.mul(c[0], sg), v[self.from[0]], v[self.from[1]], v[self.from[2]]]
    }

    /// `±φ(c)` for the canonical quaternion `c = (w, qi, qj, qk)` (see the type's docs; the
    /// same rotation either way), the sum `k` of the three half-angle turn counts whose
    /// parity is the sign (see [`sin_cos_up_to_sign`](super::trig::sin_cos_up_to_sign));
    /// `fast` is [`ScaledSinCos::fast`] of `a`.
    #[inline(always)]
    fn canonical<S: Simd<T>>(&self, s: S, a: [S::V; 3], fast: bool) -> ([S::V; 4], S::V) {
        let [(sa, ca, ka), (sb, cb, kb), (sc, cc, kc)] = self.trig.sin_cos_n(s, a, fast);
        let w0 = s.mul(ca, cb);
        let qa = s.mul(sa, cb);
        let qb = s.mul(ca, sb);
        let qc = s.mul(sa, sb);
        // Expanded products of q_i(a)·q_j(b)·q_{i|k}(c) with e_i × e_j = e_k.
        let c = if self.proper {
            [
                s.neg_mul_add(qa, sc, s.mul(w0, cc)),
                s.mul_add(w0, sc, s.mul(qa, cc)),
                s.mul_add(qc, sc, s.mul(qb, cc)),
                s.neg_mul_add(qb, sc, s.mul(qc, cc)),
            ]
        } else {
            [
                s.neg_mul_add(qc, sc, s.mul(w0, cc)),
                s.mul_add(qb, sc, s.mul(qa, cc)),
                s.neg_mul_add(qa, sc, s.mul(qb, cc)),
                s.mul_add(w0, sc, s.mul(qc, cc)),
            ]
        };
        (c, s.add(s.add(ka, kb), kc))
    }

    /// The rotated point: the canonical rotation `R_1(σa)·R_2(σb)·R_{3|1}(σc)` (the
    /// rotation of `c₊(σ·angles)`, see the type's docs) applied as three axis rotations,
    /// the last angle's first, each by its full angle's sine and cosine formed from the
    /// half angle's ([`doubled`]). 12 multiply-adds for the three rotations and 6 for the
    /// doubling, against 12 for the three-factor quaternion product and 15 for its sandwich
    /// (plus three adds): 48 multiply-class operations a vector instead of 57, on Zen 3's
    /// two multiply-add pipes that bound this kernel.
    ///
    /// One angle at a time (its sine and cosine, then its rotation), so few values are live
    /// at once, and every axis a constant in its branch: with the axis chosen at run time the
    /// point went through the stack to be indexed, and each vector waited on the reload.
    #[inline(always)]
    fn rotate<S: Simd<T>>(&self, s: S, a: [S::V; 3], p: [S::V; 3], fast: bool) -> [S::V; 3] {
        let [tc] = self.trig.sin_cos_n(s, [a[2]], fast);
        let p = if self.proper {
            axis_rotate(s, 0, doubled(s, tc), p)
        } else {
            axis_rotate(s, 2, doubled(s, tc), p)
        };
        let [tb] = self.trig.sin_cos_n(s, [a[1]], fast);
        let p = axis_rotate(s, 1, doubled(s, tb), p);
        let [ta] = self.trig.sin_cos_n(s, [a[0]], fast);
        axis_rotate(s, 0, doubled(s, ta), p)
    }
}

impl<T: Real, S: Simd<T>> RotOp<T, S, 3> for EulerOp<T> {
    #[inline(always)]
    fn apply(&self, s: S, a: [S::V; 3], p: [S::V; 3]) -> [S::V; 3] {
        self.rotate(s, a, p, self.trig.fast(s, &a))
    }
    /// On the no-reduction path every half angle is within π/2, so only the output's
    /// [`nonfinite_term`] is added (a NaN angle gives a NaN point); else the range check's
    /// sum as well.
    #[inline(always)]
    fn apply_checked<C: Check<T, 3>>(
        &self,
        s: S,
        check: &C,
        acc: S::V,
        a: [S::V; 3],
        p: [S::V; 3],
    ) -> ([S::V; 3], S::V) {
        let fast = self.trig.fast(s, &a);
        let acc = range_checked(s, check, acc, a, fast);
        let r = self.rotate(s, a, p, fast);
        (r, s.add(acc, nonfinite_term(s, r)))
    }
    fn axes(&self) -> [usize; 3] {
        self.to
    }
}

/// `(sin θ, cos θ)` from `σ_k·(sin θ/2, cos θ/2, k)` as [`ScaledSinCos::sin_cos_n`] gives
/// them: `2·s·c` and `(c − s)(c + s)` (the sign `σ_k` cancels in both; the difference of
/// squares as a product keeps the error near `θ = ±π/2` at a few ulp of the half angle's).
#[inline(always)]
fn doubled<T: Real, S: Simd<T>>(s: S, (sn, cs, _): super::trig::SinCosK<T, S>) -> (S::V, S::V) {
    (s.mul(s.add(sn, sn), cs), s.mul(s.sub(cs, sn), s.add(cs, sn)))
}

/// `p` rotated by `θ` (given as `(sin θ, cos θ)`) about coordinate axis `axis` (0, 1, 2),
/// right-handed: the pair of the other two coordinates in cyclic order, `(p_i, p_j)`, goes to
/// `(c·p_i − s·p_j, s·p_i + c·p_j)`.
#[inline(always)]
fn axis_rotate<T: Real, S: Simd<T>>(
    s: S,
    axis: usize,
    (sn, cs): (S::V, S::V),
    p: [S::V; 3],
) -> [S::V; 3] {
    let (i, j) = match axis {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    let mut r = p;
    r[i] = s.neg_mul_add(sn, p[j], s.mul(cs, p[i]));
    r[j] = s.mul_add(sn, p[i], s.mul(cs, p[j]));
    r
}

/// Per-point times on the geodesic `q(t) = cos(tφ/2)·q0 + sin(tφ/2)·p` (see
/// the batch module's geodesic), then the sandwich.
#[derive(Clone, Copy)]
pub(crate) struct TimeOp<T> {
    q0: [T; 4],
    p: [T; 4],
    /// Sines and cosines of `t·φ/2`, `φ/2` folded into their polynomials.
    trig: ScaledSinCos<T>,
    /// `q0` and `p` times `√2`, for [`TimeOp::rotate`].
    scaled: [[T; 4]; 2],
}

impl<T: Real> TimeOp<T> {
    pub(crate) fn new(q0: [T; 4], p: [T; 4], half_phi: T) -> Self {
        let r2 = T::TWO.sqrt();
        let trig = ScaledSinCos::new(half_phi);
        Self { q0, p, trig, scaled: [q0.map(|c| c * r2), p.map(|c| c * r2)] }
    }

    /// `±(cos·q0 + sin·p)` of `t·φ/2` for the given poses (`fast`: [`ScaledSinCos::fast`]
    /// of `t`): the sign of [`sin_cos_up_to_sign`](super::trig::sin_cos_up_to_sign) is left
    /// on (the same rotation).
    #[inline(always)]
    fn geodesic<S: Simd<T>>(
        &self,
        s: S,
        t: S::V,
        q0: &[T; 4],
        p: &[T; 4],
        fast: bool,
    ) -> [S::V; 4] {
        let [(sn, cs, _)] = self.trig.sin_cos_n(s, [t], fast);
        let q = |k: usize| s.mul_add(sn, s.splat(p[k]), s.mul(cs, s.splat(q0[k])));
        [q(0), q(1), q(2), q(3)]
    }

    /// `±q(t)`.
    #[inline(always)]
    pub(crate) fn quat<S: Simd<T>>(&self, s: S, t: S::V) -> [S::V; 4] {
        self.geodesic(s, t, &self.q0, &self.p, self.trig.fast(s, &[t]))
    }

    /// The rotated point: `q(t)` scaled by `√2` (folded into the poses once a span), so the
    /// sandwich takes `u` where the unit `q` takes `2u` (three adds a vector fewer).
    #[inline(always)]
    fn rotate<S: Simd<T>>(&self, s: S, t: S::V, p: [S::V; 3], fast: bool) -> [S::V; 3] {
        let q = self.geodesic(s, t, &self.scaled[0], &self.scaled[1], fast);
        let [_, x, y, z] = q;
        sandwich(s, q, [x, y, z], p)
    }
}

impl<T: Real, S: Simd<T>> RotOp<T, S, 1> for TimeOp<T> {
    #[inline(always)]
    fn apply(&self, s: S, t: [S::V; 1], p: [S::V; 3]) -> [S::V; 3] {
        self.rotate(s, t[0], p, self.trig.fast(s, &t))
    }
    /// As [`EulerOp`]'s: the range check's sum only off the no-reduction path.
    #[inline(always)]
    fn apply_checked<C: Check<T, 1>>(
        &self,
        s: S,
        check: &C,
        acc: S::V,
        t: [S::V; 1],
        p: [S::V; 3],
    ) -> ([S::V; 3], S::V) {
        let fast = self.trig.fast(s, &t);
        let acc = range_checked(s, check, acc, t, fast);
        let r = self.rotate(s, t[0], p, fast);
        (r, s.add(acc, nonfinite_term(s, r)))
    }
}

/// The chunk sum of a fused op with a no-reduction path (`fast`: whether the path is
/// taken) before its output's [`nonfinite_term`] is added (always: a NaN input gives a NaN
/// point): the range check's measure of the inputs only off that path (on it every reduced
/// value is within π/2). Taken before the rotation, so the inputs are dead once its sines
/// and cosines are formed (kept for a check after it, they were stored to the stack every
/// vector).
#[inline(always)]
fn range_checked<T: Real, S: Simd<T>, C: Check<T, K>, const K: usize>(
    s: S,
    check: &C,
    acc: S::V,
    ins: [S::V; K],
    fast: bool,
) -> S::V {
    if fast { acc } else { check.accumulate(s, acc, ins) }
}

/// `0` per lane where `x + y + z` is finite, NaN where it is not: a lane with a NaN or
/// infinite coordinate makes a chunk's sum fail its verdict (so do coordinates whose sum
/// overflows, beyond ~1e38 in f32, which only sends that chunk to the exact per-element
/// test). Adds only: on Zen 3 the multiply-add pipes are what the per-point kernels are
/// bound by, and the `x·0` multiply-adds this replaces took three of them a vector.
#[inline(always)]
pub(crate) fn nonfinite_term<T: Real, S: Simd<T>>(s: S, p: [S::V; 3]) -> S::V {
    let t = s.add(s.add(p[0], p[1]), p[2]);
    s.sub(t, t)
}

#[inline(always)]
pub(crate) fn load_k<T: Real, S: Simd<T>, const K: usize>(
    s: S,
    a: &[&[T]; K],
    i: usize,
) -> [S::V; K] {
    // Exactly one vector's elements: the tier's length test then folds away (with `a[k][i..]` the
    // AVX tiers kept a zero fallback for a short slice in the block loop).
    std::array::from_fn(|k| s.load(&a[k][i..i + S::LANES]))
}

/// The tail: the elements from `i` on (fewer than `LANES`) through partial loads — masked
/// on the AVX tiers — so the same vector code runs on them.
#[inline(always)]
pub(crate) fn load_k_partial<T: Real, S: Simd<T>, const K: usize>(
    s: S,
    a: &[&[T]; K],
    i: usize,
) -> [S::V; K] {
    std::array::from_fn(|k| s.load_partial(&a[k][i..]))
}

#[inline(always)]
pub(crate) fn store3_partial<T: Real, S: Simd<T>>(s: S, d: [&mut [T]; 3], i: usize, r: [S::V; 3]) {
    let [dx, dy, dz] = d;
    s.store_partial(&mut dx[i..], r[0]);
    s.store_partial(&mut dy[i..], r[1]);
    s.store_partial(&mut dz[i..], r[2]);
}

/// Stores one vector of rotated points at `i` (ordinary stores: the streaming ones go out
/// of the stage through [`Simd::stream_copy`]).
#[inline(always)]
pub(crate) fn store3<T: Real, S: Simd<T>>(s: S, d: [&mut [T]; 3], i: usize, r: [S::V; 3]) {
    let [dx, dy, dz] = d;
    s.store(&mut dx[i..], r[0]);
    s.store(&mut dy[i..], r[1]);
    s.store(&mut dz[i..], r[2]);
}

/// Runs `op` over `src` into `dst` (all arrays already of one length): the checked
/// driver's loop without the checks, so the raw kernels and the traffic roofs (which run
/// it) are timed like the validated path (the same blocks, stage and prefetch).
#[inline(always)]
pub(crate) fn drive<T: Real, S: Simd<T>, const K: usize, O: RotOp<T, S, K>>(
    s: S,
    op: O,
    ins: [&[T]; K],
    src: [&[T]; 3],
    dst: [&mut [T]; 3],
    stream: bool,
) {
    let n = dst[0].len();
    let none = RangeCheck(T::ZERO);
    drive_chunks::<T, S, K, O, _, false>(s, op, none, ins, src, dst, stream, n);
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
    let [px, py, pz] = pick_axes(pts, op.axes());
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
