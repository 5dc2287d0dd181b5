//! The validated apply engine: a per-element rotation source, checked a chunk at a time
//! while the chunk is in L1, then rotated by the tier kernel — or, for a chunk that holds a
//! bad element, element by element under the caller's policy.
//!
//! Chunks start at multiples of [`CHUNK`] counted from element 0 whatever the thread split,
//! so which elements take the per-element path never depends on the thread count.

use super::kernels::{self as k, EulerPlan, Geodesic};
use super::store::QuatBatchRef;
use super::validate::{BatchReport, Class, Validation, strict_error, unit_tolerance};
use crate::dispatch::{self, SimdReal, Tier};
use crate::kernel::Scalar;
use crate::kernel::checked::{
    Check, CheckedApply, CheckedApplyInPlace, ChunkCheck, RangeCheck, SpanCheck, UnitCheck,
};
use crate::kernel::per_point::{AnyTier, Apply, ApplyInPlace, EulerOp, QuatOp, TimeOp};
use crate::kernel::trig::trig_limit;
use crate::{Real, Result};
use rayon::prelude::*;

/// Elements checked, then applied, while still in L1: a multiple of every lane width.
pub(crate) const CHUNK: usize = 512;

pub(crate) type Src<'a, T> = [&'a [T]; 3];
pub(crate) type Dst<'a, T> = [&'a mut [T]; 3];

/// `x − x` is 0 for every finite `x` and NaN otherwise: a finiteness test that vectorizes to
/// one subtract and, summed over coordinates, one compare.
#[inline(always)]
#[allow(clippy::eq_op)]
fn zero_if_finite<T: Real>(x: T) -> T {
    x - x
}

#[inline(always)]
fn point_finite<T: Real>(x: T, y: T, z: T) -> bool {
    zero_if_finite(x) + zero_if_finite(y) + zero_if_finite(z) == T::ZERO
}

/// Where element `i`'s rotation comes from: `K` input arrays, the tier op that rotates by
/// them, a branch-free test that lets a whole chunk use that op, and the per-element path.
pub(crate) trait Source<T: SimdReal, const K: usize>: Sync {
    type Op: AnyTier<T, K> + Copy;
    type Check: Check<T, K> + Sync;
    /// The tier-side chunk test, a sufficient condition for `quick` on every element.
    fn check(&self) -> Self::Check;
    /// Names an element in messages ("quaternion", "Euler angle triple", "time").
    const WHAT: &'static str;
    fn inputs(&self) -> [&[T]; K];
    fn op(&self) -> Self::Op;
    /// True when the tier op handles this element exactly as specified.
    fn quick(&self, v: [T; K]) -> bool;
    fn classify(&self, v: [T; K]) -> Class;
    /// Rotation `q` and scale `s` for [`k::sandwich_scaled`], for a `classify`-valid element.
    fn rot_any(&self, v: [T; K]) -> ([T; 4], T);
    /// Rotation for an element `classify` called non-unit, robust to tiny or huge norms.
    fn rot_careful(&self, v: [T; K]) -> ([T; 4], T) {
        self.rot_any(v)
    }
}

pub(crate) struct QuatSource<'a, T: Real> {
    q: QuatBatchRef<'a, T>,
    tol: T,
}

impl<'a, T: Real> QuatSource<'a, T> {
    pub(crate) fn new(q: QuatBatchRef<'a, T>) -> Self {
        Self { q, tol: unit_tolerance::<T>() }
    }
}

impl<T: SimdReal> Source<T, 4> for QuatSource<'_, T> {
    type Op = QuatOp;
    type Check = UnitCheck<T>;
    fn check(&self) -> UnitCheck<T> {
        UnitCheck(self.tol)
    }
    const WHAT: &'static str = "quaternion";
    fn inputs(&self) -> [&[T]; 4] {
        self.q.components()
    }
    fn op(&self) -> QuatOp {
        QuatOp { renorm: true }
    }
    #[inline(always)]
    fn quick(&self, q: [T; 4]) -> bool {
        // NaN and infinity fail the comparison too.
        (k::norm2(q) - T::ONE).abs() <= self.tol
    }
    fn classify(&self, q: [T; 4]) -> Class {
        if q.iter().any(|c| !c.is_finite()) {
            Class::NonFinite
        } else if q.iter().all(|&c| c == T::ZERO) {
            Class::Zero
        } else if self.quick(q) {
            Class::Ok
        } else {
            Class::NonUnit
        }
    }
    fn rot_any(&self, q: [T; 4]) -> ([T; 4], T) {
        (q, T::TWO / k::norm2(q))
    }
    fn rot_careful(&self, q: [T; 4]) -> ([T; 4], T) {
        // Scale by the largest component first so |q|² neither overflows nor underflows.
        let big = q.iter().fold(T::ZERO, |m, c| m.max(c.abs()));
        let q = q.map(|c| c / big);
        (q, T::TWO / k::norm2(q))
    }
}

pub(crate) struct EulerSource<'a, T: Real> {
    op: EulerOp<T>,
    limit: T,
    a: [&'a [T]; 3],
}

impl<'a, T: Real> EulerSource<'a, T> {
    /// `to_radians` is the unit's factor to radians; `angles` in the convention's order.
    pub(crate) fn new(plan: EulerPlan, to_radians: T, angles: Src<'a, T>) -> Self {
        let a = if plan.reversed { [angles[2], angles[1], angles[0]] } else { angles };
        let op = EulerOp::new(plan.slot, plan.proper, plan.parity, to_radians);
        Self { limit: op.limit(), op, a }
    }
}

impl<T: SimdReal> Source<T, 3> for EulerSource<'_, T> {
    type Op = EulerOp<T>;
    type Check = RangeCheck<T>;
    fn check(&self) -> RangeCheck<T> {
        RangeCheck(self.limit)
    }
    const WHAT: &'static str = "Euler angle triple";
    fn inputs(&self) -> [&[T]; 3] {
        self.a
    }
    fn op(&self) -> EulerOp<T> {
        self.op
    }
    #[inline(always)]
    fn quick(&self, a: [T; 3]) -> bool {
        // NaN fails the comparison, so this also rejects non-finite angles.
        let lim = self.limit;
        (a[0].abs() <= lim) & (a[1].abs() <= lim) & (a[2].abs() <= lim)
    }
    fn classify(&self, a: [T; 3]) -> Class {
        if point_finite(a[0], a[1], a[2]) { Class::Ok } else { Class::NonFinite }
    }
    fn rot_any(&self, a: [T; 3]) -> ([T; 4], T) {
        if self.quick(a) {
            return (self.op.quat(Scalar, a), T::TWO);
        }
        // Beyond the vectorizable sine's range: the library's, then the same product.
        let half = self.op.half;
        let h = a.map(|a| (a * half).sin_cos());
        let c = k::euler_canonical(self.op.proper, self.op.sigma, h);
        let mut q = [c[0], T::ZERO, T::ZERO, T::ZERO];
        for (axis, row) in self.op.perm.iter().enumerate() {
            q[axis + 1] = row[0] * c[1] + row[1] * c[2] + row[2] * c[3];
        }
        (q, T::TWO)
    }
}

pub(crate) struct TimeSource<'a, T: Real> {
    g: Geodesic<T>,
    limit: T,
    t: &'a [T],
}

impl<'a, T: Real> TimeSource<'a, T> {
    pub(crate) fn new(g: Geodesic<T>, t: &'a [T]) -> Self {
        let limit = trig_limit::<T>() / g.half_phi.abs().max(T::EPSILON);
        Self { g, limit, t }
    }
}

impl<T: SimdReal> Source<T, 1> for TimeSource<'_, T> {
    type Op = TimeOp<T>;
    type Check = RangeCheck<T>;
    fn check(&self) -> RangeCheck<T> {
        RangeCheck(self.limit)
    }
    const WHAT: &'static str = "time";
    fn inputs(&self) -> [&[T]; 1] {
        [self.t]
    }
    fn op(&self) -> TimeOp<T> {
        TimeOp::new(self.g.q0, self.g.p, self.g.half_phi)
    }
    #[inline(always)]
    fn quick(&self, t: [T; 1]) -> bool {
        // NaN fails the comparison, so this also rejects non-finite times.
        t[0].abs() <= self.limit
    }
    fn classify(&self, t: [T; 1]) -> Class {
        if t[0].is_finite() { Class::Ok } else { Class::NonFinite }
    }
    fn rot_any(&self, t: [T; 1]) -> ([T; 4], T) {
        if self.quick(t) {
            (self.op().quat(Scalar, t[0]), T::TWO)
        } else {
            (self.g.at(t[0]), T::TWO)
        }
    }
}

fn tally(rep: &mut BatchReport, class: Class, pt_ok: bool) {
    match class {
        Class::Ok => {}
        Class::NonUnit => rep.nonunit_rotations += 1,
        Class::Zero => rep.zero_rotations += 1,
        Class::NonFinite => rep.nonfinite_rotations += 1,
    }
    rep.nonfinite_points += usize::from(!pt_ok);
}

/// How a span runs: the tier, the store policy, the caller's validation.
#[derive(Clone, Copy)]
pub(crate) struct Plan {
    pub(crate) tier: Tier,
    pub(crate) stream: bool,
    pub(crate) policy: Validation,
}

/// Count of elements among `ins`/`src` (one length) the tier op must not take.
#[inline(always)]
fn count_bad<T: SimdReal, const K: usize, S: Source<T, K>>(
    s: &S,
    ins: &[&[T]; K],
    src: &Src<'_, T>,
) -> usize {
    let n = src[0].len();
    let ins: [&[T]; K] = std::array::from_fn(|j| &ins[j][..n]);
    let (sx, sy, sz) = (&src[0][..n], &src[1][..n], &src[2][..n]);
    let mut bad = 0usize;
    for i in 0..n {
        let ok = s.quick(std::array::from_fn(|j| ins[j][i]));
        // `&`, not `&&`: a short-circuit becomes a branch and keeps the loop scalar.
        bad += usize::from(!(ok & point_finite(sx[i], sy[i], sz[i])));
    }
    bad
}

/// Whether every element can take the tier op: the tier-side sum test on the whole vectors
/// and the exact test on the tail, or, if the sum test is inconclusive, the exact test on all.
fn is_clean<T: SimdReal, const K: usize, S: Source<T, K>>(
    s: &S,
    tier: Tier,
    ins: &[&[T]; K],
    src: &Src<'_, T>,
) -> Result<bool> {
    let n = src[0].len();
    let body = dispatch::run(tier, ChunkCheck { check: s.check(), ins: *ins, src: *src })?;
    Ok(match body {
        Some(b) => {
            let tail_ins: [&[T]; K] = std::array::from_fn(|j| &ins[j][b..n]);
            count_bad(s, &tail_ins, &[&src[0][b..n], &src[1][b..n], &src[2][b..n]]) == 0
        }
        None => count_bad(s, ins, src) == 0,
    })
}

/// One chunk: the tier op if every element is clean, else element by element.
fn run_chunk<T: SimdReal, const K: usize, S: Source<T, K>>(
    s: &S,
    plan: Plan,
    base: usize,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
    rep: &mut BatchReport,
) -> Result<()> {
    let Plan { tier, stream, policy } = plan;
    let n = dst[0].len();
    let ins: [&[T]; K] = s.inputs().map(|a| &a[base..base + n]);
    if is_clean(s, tier, &ins, &src)? {
        return dispatch::run(tier, Apply { op: s.op(), ins, src, dst, stream });
    }
    let [dx, dy, dz] = dst;
    for i in 0..n {
        let v = std::array::from_fn(|j| ins[j][i]);
        let p = [src[0][i], src[1][i], src[2][i]];
        let class = s.classify(v);
        let pt_ok = p.iter().all(|c| c.is_finite());
        tally(rep, class, pt_ok);
        let usable = match class {
            Class::Ok => Some(s.rot_any(v)),
            Class::NonUnit if policy == Validation::Normalize => Some(s.rot_careful(v)),
            _ => None,
        };
        let r = match usable {
            Some((q, sc)) if pt_ok => k::sandwich_scaled(q, sc, p),
            _ => {
                rep.skipped.push(base + i);
                p
            }
        };
        dx[i] = r[0];
        dy[i] = r[1];
        dz[i] = r[2];
    }
    Ok(())
}

/// Whether any element of `a..b` is one the policy refuses (a bad rotation or point).
fn any_bad<T: SimdReal, const K: usize, S: Source<T, K>>(
    s: &S,
    ins: &[&[T]; K],
    src: &Src<'_, T>,
    a: usize,
    b: usize,
) -> bool {
    (a..b).any(|i| {
        s.classify(std::array::from_fn(|j| ins[j][i])) != Class::Ok
            || !src.iter().all(|c| c[i].is_finite())
    })
}

/// Elements `base..base + dst.len()`, out of place (`src` and `dst` already cut to them;
/// `base` a multiple of [`CHUNK`]). `None` under [`Validation::Strict`] when an element is
/// bad: the caller then builds the error from the whole batch ([`refuse`]), and `dst` holds
/// whatever the pass wrote.
///
/// One fused pass tests and rotates every chunk (inputs read once); the chunks that fail
/// the test — rare: a bad element, or a valid one outside the tier op's range — are then
/// redone element by element, in ascending order, so `skipped` stays sorted. Which chunks
/// those are depends only on their contents, never on the thread split. `Strict` costs
/// nothing extra here: the source is never written, so checking while rotating loses
/// nothing when the batch is refused.
pub(crate) fn run_span<T: SimdReal, const K: usize, S: Source<T, K>>(
    s: &S,
    plan: Plan,
    base: usize,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
) -> Result<Option<BatchReport>> {
    let n = dst[0].len();
    let mut rep = BatchReport { len: n, ..BatchReport::default() };
    let ins = s.inputs().map(|a| &a[base..base + n]);
    let [dx, dy, dz] = dst;
    let redo = dispatch::run(
        plan.tier,
        CheckedApply {
            op: s.op(),
            check: s.check(),
            ins,
            src,
            dst: [&mut *dx, &mut *dy, &mut *dz],
            stream: plan.stream,
            chunk: CHUNK,
        },
    )?;
    let bounds = |c: usize| (c * CHUNK, (c * CHUNK + CHUNK).min(n));
    if plan.policy == Validation::Strict
        && redo.iter().any(|&c| {
            let (a, b) = bounds(c);
            any_bad(s, &ins, &src, a, b)
        })
    {
        return Ok(None);
    }
    for c in redo {
        let (a, b) = bounds(c);
        let src = [&src[0][a..b], &src[1][a..b], &src[2][a..b]];
        let dst = [&mut dx[a..b], &mut dy[a..b], &mut dz[a..b]];
        run_chunk(s, Plan { stream: false, ..plan }, base + a, src, dst, &mut rep)?;
    }
    Ok(Some(rep))
}

/// Elements `base..base + pts.len()`, in place: as [`run_span`], the clean chunks rotated
/// in the fused pass (tested, then rotated from L1), the others redone element by element.
///
/// With `known`, the chunks of this span that the [`strict_check`] pre-pass found
/// suspect (global indices, ascending): every element is then known to be valid, so the
/// other chunks take the plain tier op with no second test, and the suspects the
/// per-element path.
pub(crate) fn run_span_in_place<T: SimdReal, const K: usize, S: Source<T, K>>(
    s: &S,
    plan: Plan,
    base: usize,
    pts: Dst<'_, T>,
    known: Option<&[usize]>,
) -> Result<BatchReport> {
    let n = pts[0].len();
    let mut rep = BatchReport { len: n, ..BatchReport::default() };
    let ins = s.inputs().map(|a| &a[base..base + n]);
    let [px, py, pz] = pts;
    let redo = match known {
        None => dispatch::run(
            plan.tier,
            CheckedApplyInPlace {
                op: s.op(),
                check: s.check(),
                ins,
                pts: [&mut *px, &mut *py, &mut *pz],
                chunk: CHUNK,
            },
        )?,
        Some(all) => {
            // This span's suspects, as local chunk indices.
            let (c0, c1) = (base / CHUNK, (base + n).div_ceil(CHUNK));
            let lo = all.partition_point(|&c| c < c0);
            let hi = all.partition_point(|&c| c < c1);
            let local: Vec<usize> = all[lo..hi].iter().map(|&c| c - c0).collect();
            // The clean runs between suspects, each in one dispatch.
            let mut a = 0;
            for &c in local.iter().chain(std::iter::once(&n.div_ceil(CHUNK))) {
                let b = (c * CHUNK).min(n);
                if b > a {
                    let ins = ins.map(|v| &v[a..b]);
                    let pts = [&mut px[a..b], &mut py[a..b], &mut pz[a..b]];
                    dispatch::run(plan.tier, ApplyInPlace { op: s.op(), ins, pts })?;
                }
                a = ((c + 1) * CHUNK).min(n);
            }
            local
        }
    };
    // Each redone chunk is copied to the stack (in L1) and rotated back into place, so the
    // in-place path shares the out-of-place code and skipped points come back unchanged.
    let mut buf = [[T::ZERO; CHUNK]; 3];
    for c in redo {
        let (a, b) = (c * CHUNK, (c * CHUNK + CHUNK).min(n));
        let m = b - a;
        let (x, y, z) = (&mut px[a..b], &mut py[a..b], &mut pz[a..b]);
        buf[0][..m].copy_from_slice(x);
        buf[1][..m].copy_from_slice(y);
        buf[2][..m].copy_from_slice(z);
        let [b0, b1, b2] = &buf;
        let src = [&b0[..m], &b1[..m], &b2[..m]];
        let plan = Plan { stream: false, ..plan };
        run_chunk(s, plan, base + a, src, [x, y, z], &mut rep)?;
    }
    Ok(rep)
}

/// The chunks (global indices, ascending) of `ins` and `src` that fail `check`'s
/// branch-free test, split into rayon tasks of `task` elements: the read-only scan of the
/// in-place pre-pass.
fn span_suspects<T: SimdReal, C: Check<T, K> + Sync, const K: usize>(
    tier: Tier,
    task: Option<usize>,
    check: C,
    ins: [&[T]; K],
    src: Src<'_, T>,
) -> Result<Vec<usize>> {
    let n = src[0].len();
    // Chunks that fail the test in `a..b` (a multiple of CHUNK), as global chunk indices.
    let suspects = |a: usize, b: usize| -> Result<Vec<usize>> {
        let ci: [&[T]; K] = std::array::from_fn(|j| &ins[j][a..b]);
        let cs = [&src[0][a..b], &src[1][a..b], &src[2][a..b]];
        let v = dispatch::run(tier, SpanCheck { check, ins: ci, src: cs, chunk: CHUNK })?;
        Ok(v.into_iter().map(|c| a / CHUNK + c).collect())
    };
    Ok(match task {
        None => suspects(0, n)?,
        Some(c) => (0..n.div_ceil(c))
            .into_par_iter()
            .map(|t| suspects(t * c, ((t + 1) * c).min(n)))
            .collect::<Result<Vec<_>>>()?
            .concat(),
    })
}

/// The read roof of the [`strict_check`] pre-pass: the same scan of the same streams, split
/// alike, with the least check there is (the inputs' plain sum, whose verdict never fails on
/// finite data), for "fraction of roof" figures of in-place `Strict`.
pub(crate) fn strict_check_roof<T: SimdReal, const K: usize>(
    tier: Tier,
    task: Option<usize>,
    ins: [&[T]; K],
    src: Src<'_, T>,
) -> Result<()> {
    span_suspects(tier, task, SumCheck, ins, src).map(drop)
}

/// The plain sum of the first input with a budget of +∞: the pre-pass loop's memory traffic
/// with one add of work.
#[derive(Clone, Copy)]
struct SumCheck;

impl<T: Real, const K: usize> Check<T, K> for SumCheck {
    #[inline(always)]
    fn accumulate<S: crate::kernel::Simd<T>>(&self, s: S, acc: S::V, v: [S::V; K]) -> S::V {
        s.add(acc, v[0])
    }
    fn budget(&self) -> T {
        T::from_f64(f64::INFINITY)
    }
}

/// The [`Validation::Strict`] pre-pass of the in-place functions: the error naming the
/// first bad element with the batch's counts, or the chunks (global indices, ascending)
/// the apply pass must take element by element — valid elements outside the tier op's
/// range, such as huge angles.
///
/// In place, `Strict` must write nothing when any element is bad, so every input is read
/// once here before the first store, and again by the apply pass. This pass reads the
/// rotations and the points once and writes nothing (the chunk test's sums, one dispatch
/// per rayon task); the apply pass after it skips the test. Out of place needs no
/// pre-pass ([`run_span`]).
pub(crate) fn strict_check<T: SimdReal, const K: usize, S: Source<T, K>>(
    s: &S,
    tier: Tier,
    task: Option<usize>,
    src: Src<'_, T>,
) -> Result<Vec<usize>> {
    let n = src[0].len();
    let ins = s.inputs().map(|a| &a[..n]);
    let suspects = span_suspects(tier, task, s.check(), ins, src)?;
    // The exact test, on the suspects only.
    if suspects.iter().any(|&c| any_bad(s, &ins, &src, c * CHUNK, (c * CHUNK + CHUNK).min(n))) {
        return Err(refuse(s, src));
    }
    Ok(suspects)
}

/// The [`Validation::Strict`] error for a batch known to hold a bad element: the first
/// one, why, and the counts of every kind (a full pass, on the error path only).
pub(crate) fn refuse<T: SimdReal, const K: usize, S: Source<T, K>>(
    s: &S,
    src: Src<'_, T>,
) -> crate::Error {
    let n = src[0].len();
    let ins = s.inputs().map(|a| &a[..n]);
    let mut rep = BatchReport { len: n, ..BatchReport::default() };
    let mut first = None;
    for i in 0..n {
        let class = s.classify(std::array::from_fn(|j| ins[j][i]));
        let pt_ok = src.iter().all(|c| c[i].is_finite());
        tally(&mut rep, class, pt_ok);
        if first.is_none() && (class != Class::Ok || !pt_ok) {
            first = Some((i, class == Class::Ok, class));
        }
    }
    let (i, is_point, class) = first.unwrap_or((0, false, Class::NonFinite));
    strict_error(S::WHAT, i, is_point, class, &rep)
}
