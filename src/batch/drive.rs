//! The validated apply engine: a per-element rotation source, checked a chunk at a time
//! while the chunk is in L1, then rotated by the fast branch-free loop — or, for a chunk that
//! holds a bad element, element by element under the caller's policy.

use super::kernels::{self as k, EulerPlan, Geodesic};
use super::store::QuatBatchRef;
use super::trig::{fast_sin_cos, fast_trig_limit};
use super::validate::{BatchReport, Class, Validation, strict_error, unit_tolerance};
use crate::{Real, Result};

/// Elements checked, then applied, while still in L1: a multiple of every lane width.
pub(crate) const CHUNK: usize = 512;

pub(crate) type Src<'a, T> = [&'a [T]; 3];
pub(crate) type Dst<'a, T> = [&'a mut [T]; 3];

/// `x − x` is 0 for every finite `x` and NaN otherwise: a finiteness test that vectorizes to
/// one subtract and, summed over coordinates, one compare.
#[inline(always)]
#[allow(clippy::eq_op)]
pub(crate) fn zero_if_finite<T: Real>(x: T) -> T {
    x - x
}

#[inline(always)]
pub(crate) fn point_finite<T: Real>(x: T, y: T, z: T) -> bool {
    zero_if_finite(x) + zero_if_finite(y) + zero_if_finite(z) == T::ZERO
}

/// Where element `i`'s rotation comes from: `K` input arrays, read by the driver so that
/// every loop indexes slices of one known length. `quick` is the branch-free test that lets
/// a whole chunk take the fast path; `classify` and `rot_careful` serve chunks that hold a
/// bad element.
pub(crate) trait Source<T: Real, const K: usize>: Sync {
    /// Names an element in messages ("quaternion", "Euler angle triple", "time").
    const WHAT: &'static str;
    fn inputs(&self) -> [&[T]; K];
    /// (usable by `rot` under `policy`, counts as non-unit).
    fn quick(&self, v: [T; K], policy: Validation) -> (bool, bool);
    /// Rotation `q` and scale `s` for [`k::sandwich_scaled`] (`s = 2/|q|²`).
    fn rot(&self, v: [T; K]) -> ([T; 4], T);
    fn classify(&self, v: [T; K]) -> Class;
    /// `rot` for elements `classify` called non-unit, robust to tiny or huge norms.
    fn rot_careful(&self, v: [T; K]) -> ([T; 4], T);
    /// `rot` for any input `classify` calls valid, including those `quick` turned away for
    /// range reasons (large angles beyond the vectorizable sine).
    fn rot_any(&self, v: [T; K]) -> ([T; 4], T) {
        self.rot(v)
    }
}

pub(crate) struct QuatSource<'a, T: Real> {
    q: QuatBatchRef<'a, T>,
    tol: T,
    lo: T,
    hi: T,
}

impl<'a, T: Real> QuatSource<'a, T> {
    pub(crate) fn new(q: QuatBatchRef<'a, T>) -> Self {
        let e2 = T::EPSILON * T::EPSILON;
        Self { q, tol: unit_tolerance::<T>(), lo: e2, hi: T::ONE / e2 }
    }
}

impl<T: Real> Source<T, 4> for QuatSource<'_, T> {
    const WHAT: &'static str = "quaternion";
    fn inputs(&self) -> [&[T]; 4] {
        self.q.components()
    }
    #[inline(always)]
    fn quick(&self, q: [T; 4], policy: Validation) -> (bool, bool) {
        let n2 = k::norm2(q);
        let unit = (n2 - T::ONE).abs() <= self.tol;
        match policy {
            // Within [ε², 1/ε²] the plain 2/|q|² is accurate; outside, take the slow path.
            Validation::Normalize => ((self.lo <= n2) & (n2 <= self.hi), !unit),
            _ => (unit, false),
        }
    }
    #[inline(always)]
    fn rot(&self, q: [T; 4]) -> ([T; 4], T) {
        (q, T::TWO / k::norm2(q))
    }
    fn classify(&self, q: [T; 4]) -> Class {
        if q.iter().any(|c| !c.is_finite()) {
            Class::NonFinite
        } else if q.iter().all(|&c| c == T::ZERO) {
            Class::Zero
        } else if (k::norm2(q) - T::ONE).abs() <= self.tol {
            Class::Ok
        } else {
            Class::NonUnit
        }
    }
    fn rot_careful(&self, q: [T; 4]) -> ([T; 4], T) {
        let big = q.iter().fold(T::ZERO, |m, c| m.max(c.abs()));
        let q = q.map(|c| c / big);
        (q, T::TWO / k::norm2(q))
    }
}

pub(crate) struct EulerSource<'a, T: Real> {
    plan: EulerPlan,
    sigma: T,
    half: T,
    /// Largest angle (in the caller's unit) the vectorizable sine serves.
    limit: T,
    a: [&'a [T]; 3],
}

impl<'a, T: Real> EulerSource<'a, T> {
    /// `to_radians` is the unit's factor to radians.
    pub(crate) fn new(plan: EulerPlan, to_radians: T, angles: Src<'a, T>) -> Self {
        let a = if plan.reversed { [angles[2], angles[1], angles[0]] } else { angles };
        let half = to_radians * T::from_f64(0.5);
        let limit = fast_trig_limit::<T>() / half;
        Self { plan, sigma: T::from_f64(plan.parity), half, limit, a }
    }
}

impl<T: Real> Source<T, 3> for EulerSource<'_, T> {
    const WHAT: &'static str = "Euler angle triple";
    fn inputs(&self) -> [&[T]; 3] {
        self.a
    }
    #[inline(always)]
    fn quick(&self, a: [T; 3], _: Validation) -> (bool, bool) {
        // NaN fails the comparison, so this also rejects non-finite angles.
        let lim = self.limit;
        ((a[0].abs() <= lim) & (a[1].abs() <= lim) & (a[2].abs() <= lim), false)
    }
    #[inline(always)]
    fn rot(&self, a: [T; 3]) -> ([T; 4], T) {
        // Spelled out: a closure passed to `array::map` is not always inlined, and a call
        // in the body keeps the loop scalar.
        let h = [
            fast_sin_cos(a[0] * self.half),
            fast_sin_cos(a[1] * self.half),
            fast_sin_cos(a[2] * self.half),
        ];
        let c = k::euler_canonical(self.plan.proper, self.sigma, h);
        (k::scatter_euler(self.plan.slot, c), T::TWO)
    }
    fn classify(&self, a: [T; 3]) -> Class {
        if point_finite(a[0], a[1], a[2]) { Class::Ok } else { Class::NonFinite }
    }
    fn rot_careful(&self, a: [T; 3]) -> ([T; 4], T) {
        self.rot_any(a)
    }
    fn rot_any(&self, a: [T; 3]) -> ([T; 4], T) {
        if self.quick(a, Validation::Strict).0 {
            return self.rot(a);
        }
        let h = a.map(|a| (a * self.half).sin_cos());
        let c = k::euler_canonical(self.plan.proper, self.sigma, h);
        (k::scatter_euler(self.plan.slot, c), T::TWO)
    }
}

pub(crate) struct TimeSource<'a, T: Real> {
    g: Geodesic<T>,
    limit: T,
    t: &'a [T],
}

impl<'a, T: Real> TimeSource<'a, T> {
    pub(crate) fn new(g: Geodesic<T>, t: &'a [T]) -> Self {
        Self { limit: g.fast_t_limit(), g, t }
    }
}

impl<T: Real> Source<T, 1> for TimeSource<'_, T> {
    const WHAT: &'static str = "time";
    fn inputs(&self) -> [&[T]; 1] {
        [self.t]
    }
    #[inline(always)]
    fn quick(&self, t: [T; 1], _: Validation) -> (bool, bool) {
        // NaN fails the comparison, so this also rejects non-finite times.
        (t[0].abs() <= self.limit, false)
    }
    #[inline(always)]
    fn rot(&self, t: [T; 1]) -> ([T; 4], T) {
        (self.g.at_fast(t[0]), T::TWO)
    }
    fn rot_any(&self, t: [T; 1]) -> ([T; 4], T) {
        if t[0].abs() <= self.limit { self.rot(t) } else { (self.g.at(t[0]), T::TWO) }
    }
    fn classify(&self, t: [T; 1]) -> Class {
        if t[0].is_finite() { Class::Ok } else { Class::NonFinite }
    }
    fn rot_careful(&self, t: [T; 1]) -> ([T; 4], T) {
        self.rot_any(t)
    }
}

/// Tallies one element's verdict; true when it must be skipped under `policy`.
fn tally(rep: &mut BatchReport, class: Class, pt_ok: bool) {
    match class {
        Class::Ok => {}
        Class::NonUnit => rep.nonunit_rotations += 1,
        Class::Zero => rep.zero_rotations += 1,
        Class::NonFinite => rep.nonfinite_rotations += 1,
    }
    rep.nonfinite_points += usize::from(!pt_ok);
}

/// One chunk starting at element `base`: check it branch-free, then either apply the fast
/// path to all of it or go element by element.
#[inline(always)]
fn run_chunk<T: Real, const K: usize, S: Source<T, K>>(
    s: &S,
    base: usize,
    policy: Validation,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
    rep: &mut BatchReport,
) {
    let n = dst[0].len();
    let ins = s.inputs().map(|a| &a[base..base + n]);
    let (sx, sy, sz) = (&src[0][..n], &src[1][..n], &src[2][..n]);
    let [dx, dy, dz] = dst;
    let (dx, dy, dz) = (&mut dx[..n], &mut dy[..n], &mut dz[..n]);
    let mut bad = 0usize;
    let mut nonunit = 0usize;
    for i in 0..n {
        let (ok, nu) = s.quick(std::array::from_fn(|j| ins[j][i]), policy);
        // `&`, not `&&`: a short-circuit becomes a branch and keeps the loop scalar.
        bad += usize::from(!(ok & point_finite(sx[i], sy[i], sz[i])));
        nonunit += usize::from(nu);
    }
    rep.len += n;
    if bad == 0 {
        rep.nonunit_rotations += nonunit;
        for i in 0..n {
            let (q, sc) = s.rot(std::array::from_fn(|j| ins[j][i]));
            let r = k::sandwich_scaled(q, sc, [sx[i], sy[i], sz[i]]);
            dx[i] = r[0];
            dy[i] = r[1];
            dz[i] = r[2];
        }
        return;
    }
    for i in 0..n {
        let v = std::array::from_fn(|j| ins[j][i]);
        let class = s.classify(v);
        let pt_ok = sx[i].is_finite() && sy[i].is_finite() && sz[i].is_finite();
        tally(rep, class, pt_ok);
        let usable = match class {
            Class::Ok => Some(s.rot_any(v)),
            Class::NonUnit if policy == Validation::Normalize => Some(s.rot_careful(v)),
            _ => None,
        };
        match usable {
            Some((q, sc)) if pt_ok => {
                let r = k::sandwich_scaled(q, sc, [sx[i], sy[i], sz[i]]);
                dx[i] = r[0];
                dy[i] = r[1];
                dz[i] = r[2];
            }
            _ => {
                dx[i] = sx[i];
                dy[i] = sy[i];
                dz[i] = sz[i];
                rep.skipped.push(base + i);
            }
        }
    }
}

/// Elements `base..base + dst.len()`, out of place (`src` and `dst` already cut to them).
pub(crate) fn run_span<T: Real, const K: usize, S: Source<T, K>>(
    s: &S,
    base: usize,
    policy: Validation,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
) -> BatchReport {
    let mut rep = BatchReport::default();
    let [dx, dy, dz] = dst;
    for (c, ((x, y), z)) in
        dx.chunks_mut(CHUNK).zip(dy.chunks_mut(CHUNK)).zip(dz.chunks_mut(CHUNK)).enumerate()
    {
        let (a, b) = (c * CHUNK, c * CHUNK + x.len());
        let src = [&src[0][a..b], &src[1][a..b], &src[2][a..b]];
        run_chunk(s, base + a, policy, src, [x, y, z], &mut rep);
    }
    rep
}

/// Elements `base..base + pts.len()`, in place.
pub(crate) fn run_span_in_place<T: Real, const K: usize, S: Source<T, K>>(
    s: &S,
    base: usize,
    policy: Validation,
    pts: Dst<'_, T>,
) -> BatchReport {
    let mut rep = BatchReport::default();
    // Each chunk is copied to the stack (in L1) and rotated back into place, so the in-place
    // path shares the out-of-place code and skipped points come back unchanged.
    let mut buf = [[T::ZERO; CHUNK]; 3];
    let [px, py, pz] = pts;
    for (c, ((x, y), z)) in
        px.chunks_mut(CHUNK).zip(py.chunks_mut(CHUNK)).zip(pz.chunks_mut(CHUNK)).enumerate()
    {
        let m = x.len();
        buf[0][..m].copy_from_slice(x);
        buf[1][..m].copy_from_slice(y);
        buf[2][..m].copy_from_slice(z);
        let [b0, b1, b2] = &buf;
        let src = [&b0[..m], &b1[..m], &b2[..m]];
        run_chunk(s, base + c * CHUNK, policy, src, [x, y, z], &mut rep);
    }
    rep
}

/// The [`Validation::Strict`] pre-pass over all `n` elements: Ok, or the error naming the
/// first bad element with the batch's counts.
pub(crate) fn strict_check<T: Real, const K: usize, S: Source<T, K>>(
    s: &S,
    src: Src<'_, T>,
) -> Result<()> {
    let n = src[0].len();
    let ins = s.inputs().map(|a| &a[..n]);
    let (sx, sy, sz) = (&src[0][..n], &src[1][..n], &src[2][..n]);
    let mut bad = 0usize;
    for i in 0..n {
        let (ok, _) = s.quick(std::array::from_fn(|j| ins[j][i]), Validation::Strict);
        // `&`, not `&&`: a short-circuit becomes a branch and keeps the loop scalar.
        bad += usize::from(!(ok & point_finite(sx[i], sy[i], sz[i])));
    }
    if bad == 0 {
        return Ok(());
    }
    let mut rep = BatchReport { len: n, ..BatchReport::default() };
    let mut first = None;
    for i in 0..n {
        let class = s.classify(std::array::from_fn(|j| ins[j][i]));
        let pt_ok = sx[i].is_finite() && sy[i].is_finite() && sz[i].is_finite();
        tally(&mut rep, class, pt_ok);
        if first.is_none() && (class != Class::Ok || !pt_ok) {
            first = Some((i, class == Class::Ok, class));
        }
    }
    let (i, is_point, class) = first.expect("the quick pass found a bad element");
    Err(strict_error(S::WHAT, i, is_point, class, &rep))
}
