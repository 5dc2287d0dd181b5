//! Applying N rotations to N points: the validated functions, the fused convert-and-apply
//! paths (per-point Euler angles; per-point time between two poses), and the raw kernels the
//! benchmarks compare (direct sandwich, matrix built in register, materialized matrices).
//!
//! Every function runs on exactly the [`Engine`]'s tier. The validated and `par_` functions
//! split across the current rayon pool from [`Engine::par_threshold`] points on; results are
//! bit-identical whatever the thread count (same instruction sequence for every element,
//! chunk boundaries at fixed multiples of the block size).

use super::EulerSeq;
use super::algebra::same_len;
use super::convert::AngleUnit;
use super::drive::{
    CHUNK, Dst, EulerSource, Plan, QuatSource, Source, Src, TimeSource, refuse, run_span,
    run_span_in_place, strict_check,
};
use super::kernels::{self as k, EulerPlan, Geodesic};
use super::store::{MatBatch, QuatBatchRef};
use super::validate::{BatchReport, Class, Validation, unit_tolerance};
use crate::dispatch::{self, Engine, SimdReal};
use crate::kernel::per_point::{
    AnyTier, Apply, ApplyInPlace, InRegisterOp, MatOp, QuatOp, TrafficRoof,
};
use crate::points::{SoaMut, SoaRef};
use crate::{Error, ErrorKind, Real, Result};
use rayon::prelude::*;

fn check_len(what: &str, n: usize, pts: usize) -> Result<()> {
    if n == pts {
        Ok(())
    } else {
        Err(Error::new(
            ErrorKind::LengthMismatch,
            format!("{what}: {n} rotations but {pts} points"),
        ))
    }
}

fn check_points(n: usize, src: &SoaRef<'_, impl Real>, dst: &SoaMut<'_, impl Real>) -> Result<()> {
    check_len("rotating points", n, src.len())?;
    check_len("rotating points (destination)", n, dst.len())
}

/// Points per rayon task for `n` points, or `None` for one thread: the engine's split,
/// rounded up to whole check chunks so chunk boundaries do not move with the thread count.
fn par_chunk(engine: &Engine, n: usize) -> Option<usize> {
    crate::par::chunk_len(n, engine.par_threshold()).map(|c| c.div_ceil(CHUNK) * CHUNK)
}

/// Splits `dst` into tasks of `c` points and runs `f(start, src, dst)` on each, collecting
/// the results in order.
fn par_split<T: Real, R: Send>(
    c: usize,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
    f: impl Fn(usize, Src<'_, T>, Dst<'_, T>) -> R + Sync,
) -> Vec<R> {
    let [dx, dy, dz] = dst;
    dx.par_chunks_mut(c)
        .zip(dy.par_chunks_mut(c))
        .zip(dz.par_chunks_mut(c))
        .enumerate()
        .map(|(i, ((x, y), z))| {
            let (s, e) = (i * c, i * c + x.len());
            f(s, [&src[0][s..e], &src[1][s..e], &src[2][s..e]], [x, y, z])
        })
        .collect()
}

fn par_split_in_place<T: Real, R: Send>(
    c: usize,
    pts: Dst<'_, T>,
    f: impl Fn(usize, Dst<'_, T>) -> R + Sync,
) -> Vec<R> {
    let [px, py, pz] = pts;
    px.par_chunks_mut(c)
        .zip(py.par_chunks_mut(c))
        .zip(pz.par_chunks_mut(c))
        .enumerate()
        .map(|(i, ((x, y), z))| f(i * c, [x, y, z]))
        .collect()
}

// ---------------------------------------------------------------------------------------
// Raw kernels (no validation): the benchmark entry points.
// ---------------------------------------------------------------------------------------

fn raw<T: SimdReal, O: AnyTier<T, K> + Copy + Sync, const K: usize>(
    engine: &Engine,
    op: O,
    ins: [&[T]; K],
    src: SoaRef<'_, T>,
    dst: SoaMut<'_, T>,
    par: bool,
) -> Result<()> {
    let (src, dst) = (src.slices(), dst.into_slices());
    let tier = engine.tier();
    // The store policy follows the whole batch: it is the batch that does or does not fit.
    let stream = engine.streams::<T>(dst[0].len());
    match par_chunk(engine, dst[0].len()).filter(|_| par) {
        None => dispatch::run(tier, Apply { op, ins, src, dst, stream }),
        Some(c) => par_split(c, src, dst, |s, src, dst| {
            let ins = ins.map(|a| &a[s..s + dst[0].len()]);
            dispatch::run(tier, Apply { op, ins, src, dst, stream })
        })
        .into_iter()
        .collect(),
    }
}

fn raw_in_place<T: SimdReal, O: AnyTier<T, K> + Copy + Sync, const K: usize>(
    engine: &Engine,
    op: O,
    ins: [&[T]; K],
    pts: SoaMut<'_, T>,
    par: bool,
) -> Result<()> {
    let pts = pts.into_slices();
    let tier = engine.tier();
    match par_chunk(engine, pts[0].len()).filter(|_| par) {
        None => dispatch::run(tier, ApplyInPlace { op, ins, pts }),
        Some(c) => par_split_in_place(c, pts, |s, pts| {
            let ins = ins.map(|a| &a[s..s + pts[0].len()]);
            dispatch::run(tier, ApplyInPlace { op, ins, pts })
        })
        .into_iter()
        .collect(),
    }
}

/// `dst[i] = q[i]·src[i]·q̄[i]` by the sandwich `v′ = v + 2w(u×v) + 2u×(u×v)` on the engine's
/// tier, one thread, no checks beyond lengths: the quaternions must be unit (a non-unit `q`
/// also scales; NaN in gives NaN out).
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `q`.
pub fn sandwich_per_point<'a, 'b, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
) -> Result<()> {
    let (src, dst) = (src.into(), dst.into());
    check_points(q.len(), &src, &dst)?;
    raw(engine, QuatOp { renorm: false }, q.components(), src, dst, false)
}

/// In-place [`sandwich_per_point`].
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `q`.
pub fn sandwich_per_point_in_place<'a, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    pts: impl Into<SoaMut<'a, T>>,
) -> Result<()> {
    let pts = pts.into();
    check_len("rotating points", q.len(), pts.len())?;
    raw_in_place(engine, QuatOp { renorm: false }, q.components(), pts, false)
}

/// The memory roof of per-point quaternion work, for "fraction of roof" figures: reads the
/// quaternions and the points (28 bytes a point in f32), writes the points unchanged (12),
/// with the same loop, thread split and store policy as [`par_sandwich_per_point`].
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `q`.
pub fn par_quat_roof<'a, 'b, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
) -> Result<()> {
    let (src, dst) = (src.into(), dst.into());
    check_points(q.len(), &src, &dst)?;
    raw(engine, TrafficRoof, q.components(), src, dst, true)
}

/// [`par_quat_roof`] for per-point Euler angles: reads three angle arrays and the points,
/// writes the points unchanged, as [`rotate_points_euler`] moves its data.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless every angle array has the length of the points.
pub fn par_euler_roof<'a, 'b, T: SimdReal>(
    engine: &Engine,
    angles: [&[T]; 3],
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
) -> Result<()> {
    let (src, dst) = (src.into(), dst.into());
    for a in angles {
        check_points(a.len(), &src, &dst)?;
    }
    raw(engine, TrafficRoof, angles, src, dst, true)
}

/// In-place [`par_quat_roof`]: reads the quaternions and the points, writes the points back
/// unchanged (40 bytes a point in f32), as [`rotate_points_in_place`] moves its data.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `q`.
pub fn par_quat_roof_in_place<'a, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    pts: impl Into<SoaMut<'a, T>>,
) -> Result<()> {
    let pts = pts.into();
    check_len("rotating points", q.len(), pts.len())?;
    raw_in_place(engine, TrafficRoof, q.components(), pts, true)
}

/// The traffic roof of [`rotate_points_in_place`] under [`Validation::Strict`], whose
/// contract (nothing written unless every element is valid) needs every rotation and point
/// read once before the first write: a read-only pass over the quaternions and the points
/// (28 bytes a point in f32, the pre-pass's scan with a plain sum for its check), then
/// [`par_quat_roof_in_place`] (40 bytes).
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `q`.
pub fn par_quat_roof_in_place_strict<'a, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    pts: impl Into<SoaMut<'a, T>>,
) -> Result<()> {
    let mut pts = pts.into();
    check_len("rotating points", q.len(), pts.len())?;
    let task = par_chunk(engine, pts.len());
    let p = pts.slices_mut();
    super::drive::strict_check_roof(engine.tier(), task, q.components(), [&*p[0], &*p[1], &*p[2]])?;
    raw_in_place(engine, TrafficRoof, q.components(), pts, true)
}

/// [`par_quat_roof`] for per-point times: reads the times and the points, writes the
/// points unchanged, as [`deskew_points`] moves its data.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `t`.
pub fn par_time_roof<'a, 'b, T: SimdReal>(
    engine: &Engine,
    t: &[T],
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
) -> Result<()> {
    let (src, dst) = (src.into(), dst.into());
    check_points(t.len(), &src, &dst)?;
    raw(engine, TrafficRoof, [t], src, dst, true)
}

/// [`sandwich_per_point`] split across the current rayon pool from
/// [`Engine::par_threshold`] points on; bit-identical to the one-thread result.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `q`.
pub fn par_sandwich_per_point<'a, 'b, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
) -> Result<()> {
    let (src, dst) = (src.into(), dst.into());
    check_points(q.len(), &src, &dst)?;
    raw(engine, QuatOp { renorm: false }, q.components(), src, dst, true)
}

/// In-place [`par_sandwich_per_point`].
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `q`.
pub fn par_sandwich_per_point_in_place<'a, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    pts: impl Into<SoaMut<'a, T>>,
) -> Result<()> {
    let pts = pts.into();
    check_len("rotating points", q.len(), pts.len())?;
    raw_in_place(engine, QuatOp { renorm: false }, q.components(), pts, true)
}

/// Like [`sandwich_per_point`], but each quaternion is turned into its 3×3 matrix inside the
/// loop (in registers) and the matrix applied: the "convert in register" alternative.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `q`.
pub fn matrix_in_register_per_point<'a, 'b, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
) -> Result<()> {
    let (src, dst) = (src.into(), dst.into());
    check_points(q.len(), &src, &dst)?;
    raw(engine, InRegisterOp, q.components(), src, dst, false)
}

/// `dst[i] = m[i]·src[i]` with materialized per-point matrices (see
/// [`QuatBatch::to_matrices`](super::QuatBatch::to_matrices)): the "convert, store, then
/// apply" alternative.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `m`.
pub fn apply_matrices<'a, 'b, T: SimdReal>(
    engine: &Engine,
    m: &MatBatch<T>,
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
) -> Result<()> {
    let (src, dst) = (src.into(), dst.into());
    check_points(m.len(), &src, &dst)?;
    raw(engine, MatOp, m.coeffs(), src, dst, false)
}

/// [`matrix_in_register_per_point`] split across the current rayon pool from
/// [`Engine::par_threshold`] points on; bit-identical to the one-thread result.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `q`.
pub fn par_matrix_in_register_per_point<'a, 'b, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
) -> Result<()> {
    let (src, dst) = (src.into(), dst.into());
    check_points(q.len(), &src, &dst)?;
    raw(engine, InRegisterOp, q.components(), src, dst, true)
}

/// [`apply_matrices`] split across the current rayon pool from [`Engine::par_threshold`]
/// points on; bit-identical to the one-thread result.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless the points have the length of `m`.
pub fn par_apply_matrices<'a, 'b, T: SimdReal>(
    engine: &Engine,
    m: &MatBatch<T>,
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
) -> Result<()> {
    let (src, dst) = (src.into(), dst.into());
    check_points(m.len(), &src, &dst)?;
    raw(engine, MatOp, m.coeffs(), src, dst, true)
}

// ---------------------------------------------------------------------------------------
// Validated application.
// ---------------------------------------------------------------------------------------

fn drive<T: SimdReal, const K: usize, S: Source<T, K>>(
    engine: &Engine,
    s: &S,
    policy: Validation,
    src: SoaRef<'_, T>,
    dst: SoaMut<'_, T>,
) -> Result<BatchReport> {
    let (src, dst) = (src.slices(), dst.into_slices());
    let task = par_chunk(engine, src[0].len());
    // No pre-pass, whatever the policy: `run_span` checks while it rotates, and under
    // `Strict` a refused batch leaves the destination unspecified.
    let plan = Plan { tier: engine.tier(), stream: engine.streams::<T>(src[0].len()), policy };
    let parts = match task {
        None => vec![run_span(s, plan, 0, src, dst)],
        Some(c) => par_split(c, src, dst, |base, src, dst| run_span(s, plan, base, src, dst)),
    };
    let mut acc = BatchReport::default();
    for r in parts {
        match r? {
            Some(r) => acc.merge(r),
            None => return Err(refuse(s, src)),
        }
    }
    Ok(acc)
}

fn drive_in_place<T: SimdReal, const K: usize, S: Source<T, K>>(
    engine: &Engine,
    s: &S,
    policy: Validation,
    pts: SoaMut<'_, T>,
) -> Result<BatchReport> {
    let pts = pts.into_slices();
    let task = par_chunk(engine, pts[0].len());
    let known = match policy {
        Validation::Strict => {
            Some(strict_check(s, engine.tier(), task, [&*pts[0], &*pts[1], &*pts[2]])?)
        }
        _ => None,
    };
    let known = known.as_deref();
    let plan = Plan { tier: engine.tier(), stream: false, policy };
    match task {
        None => run_span_in_place(s, plan, 0, pts, known),
        Some(c) => {
            merge(par_split_in_place(c, pts, |base, p| run_span_in_place(s, plan, base, p, known)))
        }
    }
}

fn merge(parts: Vec<Result<BatchReport>>) -> Result<BatchReport> {
    let mut acc = BatchReport::default();
    for r in parts {
        acc.merge(r?);
    }
    Ok(acc)
}

/// Rotates point `i` by quaternion `i`: `dst[i] = q̂[i]·src[i]·q̂̄[i]` with `q̂ = q/|q|`, under
/// the caller's [`Validation`] policy, on the engine's tier; parallel from
/// [`Engine::par_threshold`] points.
///
/// ```
/// use rotbatch::batch::{rotate_points, QuatBatch, Validation};
/// use rotbatch::{Engine, PointCloud};
/// let engine = Engine::best();
/// let h = 0.5f32.sqrt();
/// // A quarter turn about z, and a zero quaternion.
/// let q = QuatBatch::from_wxyz(&[[h, 0.0, 0.0, h], [0.0; 4]]);
/// let src = PointCloud::from_aos(&[[1.0f32, 0.0, 0.0], [1.0, 0.0, 0.0]]);
/// let mut dst = PointCloud::from_aos(&[[0.0f32; 3]; 2]);
/// let report = rotate_points(&engine, q.as_ref(), &src, &mut dst, Validation::SkipAndFlag)?;
/// let out = dst.to_aos();
/// assert!(out[0][0].abs() < 1e-6 && (out[0][1] - 1.0).abs() < 1e-6);
/// assert_eq!((out[1], report.zero_rotations, report.skipped.clone()), ([1.0, 0.0, 0.0], 1, vec![1]));
/// assert!(rotate_points(&engine, q.as_ref(), &src, &mut dst, Validation::Strict).is_err());
/// # Ok::<(), rotbatch::Error>(())
/// ```
///
/// # Errors
/// [`ErrorKind::LengthMismatch`]; under [`Validation::Strict`],
/// [`ErrorKind::InvalidQuaternion`] or [`ErrorKind::NonFinite`] naming the first bad index.
/// The destination's contents are then unspecified: checking happens in the same pass as
/// rotating (the source is never written, so nothing is lost), which makes `Strict` cost
/// no more than the other policies out of place.
pub fn rotate_points<'a, 'b, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
    policy: Validation,
) -> Result<BatchReport> {
    let (src, dst) = (src.into(), dst.into());
    check_points(q.len(), &src, &dst)?;
    drive(engine, &QuatSource::new(q), policy, src, dst)
}

/// In-place [`rotate_points`].
///
/// # Errors
/// As [`rotate_points`]; under [`Validation::Strict`] the points are unchanged on error.
pub fn rotate_points_in_place<'a, T: SimdReal>(
    engine: &Engine,
    q: QuatBatchRef<'_, T>,
    pts: impl Into<SoaMut<'a, T>>,
    policy: Validation,
) -> Result<BatchReport> {
    let pts = pts.into();
    check_len("rotating points", q.len(), pts.len())?;
    drive_in_place(engine, &QuatSource::new(q), policy, pts)
}

fn euler_source<'a, T: SimdReal>(
    seq: EulerSeq,
    unit: AngleUnit,
    angles: Src<'a, T>,
) -> Result<(EulerSource<'a, T>, usize)> {
    let n = same_len("Euler angles", &[angles[0].len(), angles[1].len(), angles[2].len()])?;
    Ok((EulerSource::new(EulerPlan::new(seq), unit.factor(), angles), n))
}

/// Fused convert-and-apply: rotates point `i` by the Euler angles
/// `[angles[0][i], angles[1][i], angles[2][i]]` of `seq` (in `unit`), each rotation built in
/// registers (vectorized sine and cosine) — no batch of N rotations is stored. Non-finite
/// angles count as non-finite rotations; [`Validation::Normalize`] acts as
/// [`Validation::SkipAndFlag`] (Euler rotations are unit by construction).
///
/// # Errors
/// [`ErrorKind::LengthMismatch`]; under [`Validation::Strict`], [`ErrorKind::NonFinite`]
/// naming the first bad index (the destination's contents then unspecified, as for
/// [`rotate_points`]).
pub fn rotate_points_euler<'a, 'b, T: SimdReal>(
    engine: &Engine,
    seq: EulerSeq,
    unit: AngleUnit,
    angles: Src<'_, T>,
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
    policy: Validation,
) -> Result<BatchReport> {
    let (src, dst) = (src.into(), dst.into());
    let (s, n) = euler_source(seq, unit, angles)?;
    check_points(n, &src, &dst)?;
    drive(engine, &s, policy, src, dst)
}

/// In-place [`rotate_points_euler`].
///
/// # Errors
/// As [`rotate_points_euler`].
pub fn rotate_points_euler_in_place<'a, T: SimdReal>(
    engine: &Engine,
    seq: EulerSeq,
    unit: AngleUnit,
    angles: Src<'_, T>,
    pts: impl Into<SoaMut<'a, T>>,
    policy: Validation,
) -> Result<BatchReport> {
    let pts = pts.into();
    let (s, n) = euler_source(seq, unit, angles)?;
    check_len("rotating points", n, pts.len())?;
    drive_in_place(engine, &s, policy, pts)
}

/// Checks one pose of a deskew, returning it normalized.
fn pose<T: Real>(q: [T; 4], name: &str, policy: Validation) -> Result<[T; 4]> {
    let bad =
        |why: &str| Error::new(ErrorKind::InvalidQuaternion, format!("deskew pose {name} {why}"));
    if q.iter().any(|c| !c.is_finite()) {
        return Err(bad(Class::NonFinite.why()));
    }
    let big = q.iter().fold(T::ZERO, |m, c| m.max(c.abs()));
    if big == T::ZERO {
        return Err(bad(Class::Zero.why()));
    }
    if policy != Validation::Normalize && (k::norm2(q) - T::ONE).abs() > unit_tolerance::<T>() {
        return Err(bad(Class::NonUnit.why()));
    }
    let s = q.map(|c| c / big);
    let r = T::ONE / k::norm2(s).sqrt();
    Ok(s.map(|c| c * r))
}

/// Fused slerp-and-apply (motion compensation, "deskew"): rotates point `i` by the rotation
/// a fraction `t[i]` of the way along the shortest path from pose `q0` (`t = 0`) to `q1`
/// (`t = 1`), built in registers from one precomputed relative rotation (one vectorized
/// sine and cosine per point). Non-finite times count as non-finite rotations.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`]; [`ErrorKind::InvalidQuaternion`] if a pose is zero or not
/// finite, or (except under [`Validation::Normalize`]) not unit; under
/// [`Validation::Strict`], [`ErrorKind::NonFinite`] naming the first bad index (the
/// destination's contents then unspecified, as for [`rotate_points`]).
pub fn deskew_points<'a, 'b, T: SimdReal>(
    engine: &Engine,
    q0: [T; 4],
    q1: [T; 4],
    t: &[T],
    src: impl Into<SoaRef<'a, T>>,
    dst: impl Into<SoaMut<'b, T>>,
    policy: Validation,
) -> Result<BatchReport> {
    let (src, dst) = (src.into(), dst.into());
    let g = Geodesic::new(pose(q0, "q0", policy)?, pose(q1, "q1", policy)?);
    check_points(t.len(), &src, &dst)?;
    drive(engine, &TimeSource::new(g, t), policy, src, dst)
}

/// In-place [`deskew_points`].
///
/// # Errors
/// As [`deskew_points`].
pub fn deskew_points_in_place<'a, T: SimdReal>(
    engine: &Engine,
    q0: [T; 4],
    q1: [T; 4],
    t: &[T],
    pts: impl Into<SoaMut<'a, T>>,
    policy: Validation,
) -> Result<BatchReport> {
    let pts = pts.into();
    let g = Geodesic::new(pose(q0, "q0", policy)?, pose(q1, "q1", policy)?);
    check_len("rotating points", t.len(), pts.len())?;
    drive_in_place(engine, &TimeSource::new(g, t), policy, pts)
}
