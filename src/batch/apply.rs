//! Applying N rotations to N points: the validated functions, the fused convert-and-apply
//! paths (per-point Euler angles; per-point time between two poses), and the raw kernels the
//! benchmarks compare (direct sandwich, matrix built in register, materialized matrices).
//!
//! Points are three coordinate slices `[x, y, z]` (SoA). The validated functions go parallel
//! above [`PAR_MIN_LEN`] points; results are bit-identical whatever the thread count because
//! every element is computed by the same code whatever the split.

use super::EulerSeq;
use super::algebra::same_len;
use super::convert::AngleUnit;
use super::drive::{
    CHUNK, Dst, EulerSource, QuatSource, Source, Src, TimeSource, run_span, run_span_in_place,
    strict_check,
};
use super::kernels::{self as k, EulerPlan, Geodesic};
use super::store::{MatBatch, QuatBatchRef};
use super::validate::{BatchReport, Class, Validation, unit_tolerance};
use crate::{Error, ErrorKind, Real, Result};
use rayon::prelude::*;

/// Below this many points the validated functions and the `par_` kernels stay on the calling
/// thread: on the reference machine two threads lose below ~100k points.
pub const PAR_MIN_LEN: usize = 1 << 17;

/// Elements per rayon task: a multiple of [`CHUNK`], large enough that the ~1 µs task cost
/// is noise.
const PAR_CHUNK: usize = 64 * CHUNK;

fn check_points<T: Real>(n: usize, src: &Src<'_, T>, dst: &Dst<'_, T>) -> Result<()> {
    same_len(
        "rotating points: rotations, then x, y, z in, then x, y, z out",
        &[n, src[0].len(), src[1].len(), src[2].len(), dst[0].len(), dst[1].len(), dst[2].len()],
    )
    .map(|_| ())
}

fn check_points_in_place<T: Real>(n: usize, pts: &Dst<'_, T>) -> Result<()> {
    same_len(
        "rotating points: rotations, then x, y, z",
        &[n, pts[0].len(), pts[1].len(), pts[2].len()],
    )
    .map(|_| ())
}

// ---------------------------------------------------------------------------------------
// Raw kernels (no validation, unit quaternions assumed): the benchmark entry points.
// ---------------------------------------------------------------------------------------

#[inline(always)]
fn sandwich_loop<T: Real>(q: QuatBatchRef<'_, T>, src: Src<'_, T>, dst: Dst<'_, T>) {
    let n = dst[0].len();
    let (w, x, y, z) = (&q.w[..n], &q.x[..n], &q.y[..n], &q.z[..n]);
    let (sx, sy, sz) = (&src[0][..n], &src[1][..n], &src[2][..n]);
    let [dx, dy, dz] = dst;
    let (dx, dy, dz) = (&mut dx[..n], &mut dy[..n], &mut dz[..n]);
    for i in 0..n {
        let r = k::sandwich([w[i], x[i], y[i], z[i]], [sx[i], sy[i], sz[i]]);
        dx[i] = r[0];
        dy[i] = r[1];
        dz[i] = r[2];
    }
}

#[inline(always)]
fn sandwich_loop_in_place<T: Real>(q: QuatBatchRef<'_, T>, pts: Dst<'_, T>) {
    let n = pts[0].len();
    let (w, x, y, z) = (&q.w[..n], &q.x[..n], &q.y[..n], &q.z[..n]);
    let [px, py, pz] = pts;
    let (px, py, pz) = (&mut px[..n], &mut py[..n], &mut pz[..n]);
    for i in 0..n {
        let r = k::sandwich([w[i], x[i], y[i], z[i]], [px[i], py[i], pz[i]]);
        px[i] = r[0];
        py[i] = r[1];
        pz[i] = r[2];
    }
}

#[inline(always)]
fn in_register_loop<T: Real>(q: QuatBatchRef<'_, T>, src: Src<'_, T>, dst: Dst<'_, T>) {
    let n = dst[0].len();
    let (w, x, y, z) = (&q.w[..n], &q.x[..n], &q.y[..n], &q.z[..n]);
    let (sx, sy, sz) = (&src[0][..n], &src[1][..n], &src[2][..n]);
    let [dx, dy, dz] = dst;
    let (dx, dy, dz) = (&mut dx[..n], &mut dy[..n], &mut dz[..n]);
    for i in 0..n {
        let m = k::to_matrix_scaled([w[i], x[i], y[i], z[i]], T::TWO);
        let r = k::mat_apply(&m, [sx[i], sy[i], sz[i]]);
        dx[i] = r[0];
        dy[i] = r[1];
        dz[i] = r[2];
    }
}

/// Splits the outputs into rayon tasks of [`PAR_CHUNK`] and runs `f(start, src, dst)` on each,
/// collecting the results in order.
fn par_split<T: Real, R: Send>(
    src: Src<'_, T>,
    dst: Dst<'_, T>,
    f: impl Fn(usize, Src<'_, T>, Dst<'_, T>) -> R + Sync,
) -> Vec<R> {
    let [dx, dy, dz] = dst;
    dx.par_chunks_mut(PAR_CHUNK)
        .zip(dy.par_chunks_mut(PAR_CHUNK))
        .zip(dz.par_chunks_mut(PAR_CHUNK))
        .enumerate()
        .map(|(c, ((x, y), z))| {
            let (s, e) = (c * PAR_CHUNK, c * PAR_CHUNK + x.len());
            f(s, [&src[0][s..e], &src[1][s..e], &src[2][s..e]], [x, y, z])
        })
        .collect()
}

fn par_split_in_place<T: Real, R: Send>(
    pts: Dst<'_, T>,
    f: impl Fn(usize, Dst<'_, T>) -> R + Sync,
) -> Vec<R> {
    let [px, py, pz] = pts;
    px.par_chunks_mut(PAR_CHUNK)
        .zip(py.par_chunks_mut(PAR_CHUNK))
        .zip(pz.par_chunks_mut(PAR_CHUNK))
        .enumerate()
        .map(|(c, ((x, y), z))| f(c * PAR_CHUNK, [x, y, z]))
        .collect()
}

/// `dst[i] = q[i]·src[i]·q̄[i]` by the sandwich `v′ = v + 2w(u×v) + 2u×(u×v)`, one thread,
/// no checks beyond lengths: the quaternions must be unit (a non-unit `q` also scales).
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless all arrays have the length of `q`.
pub fn sandwich_per_point<T: Real>(
    q: QuatBatchRef<'_, T>,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
) -> Result<()> {
    check_points(q.len(), &src, &dst)?;
    sandwich_loop(q, src, dst);
    Ok(())
}

/// In-place [`sandwich_per_point`].
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless all arrays have the length of `q`.
pub fn sandwich_per_point_in_place<T: Real>(q: QuatBatchRef<'_, T>, pts: Dst<'_, T>) -> Result<()> {
    check_points_in_place(q.len(), &pts)?;
    sandwich_loop_in_place(q, pts);
    Ok(())
}

/// [`sandwich_per_point`] split over the rayon pool when there are at least [`PAR_MIN_LEN`]
/// points; bit-identical to the serial result.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless all arrays have the length of `q`.
pub fn par_sandwich_per_point<T: Real>(
    q: QuatBatchRef<'_, T>,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
) -> Result<()> {
    check_points(q.len(), &src, &dst)?;
    if q.len() < PAR_MIN_LEN {
        sandwich_loop(q, src, dst);
    } else {
        par_split(src, dst, |s, src, dst| {
            sandwich_loop(q.slice(s, s + dst[0].len()), src, dst);
        });
    }
    Ok(())
}

/// In-place [`par_sandwich_per_point`].
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless all arrays have the length of `q`.
pub fn par_sandwich_per_point_in_place<T: Real>(
    q: QuatBatchRef<'_, T>,
    pts: Dst<'_, T>,
) -> Result<()> {
    check_points_in_place(q.len(), &pts)?;
    if q.len() < PAR_MIN_LEN {
        sandwich_loop_in_place(q, pts);
    } else {
        par_split_in_place(pts, |s, p| sandwich_loop_in_place(q.slice(s, s + p[0].len()), p));
    }
    Ok(())
}

/// Like [`sandwich_per_point`], but each quaternion is turned into its 3×3 matrix inside the
/// loop (in registers) and the matrix applied: the "convert in register" alternative.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless all arrays have the length of `q`.
pub fn matrix_in_register_per_point<T: Real>(
    q: QuatBatchRef<'_, T>,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
) -> Result<()> {
    check_points(q.len(), &src, &dst)?;
    in_register_loop(q, src, dst);
    Ok(())
}

/// `dst[i] = m[i]·src[i]` with materialized per-point matrices (see
/// [`QuatBatch::to_matrices`](super::QuatBatch::to_matrices)): the "convert, store, then
/// apply" alternative.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless all arrays have the length of `m`.
pub fn apply_matrices<T: Real>(m: &MatBatch<T>, src: Src<'_, T>, dst: Dst<'_, T>) -> Result<()> {
    let n = m.len();
    check_points(n, &src, &dst)?;
    let c = m.coeffs();
    let c: [&[T]; 9] = std::array::from_fn(|j| &c[j][..n]);
    let (sx, sy, sz) = (&src[0][..n], &src[1][..n], &src[2][..n]);
    let [dx, dy, dz] = dst;
    let (dx, dy, dz) = (&mut dx[..n], &mut dy[..n], &mut dz[..n]);
    for i in 0..n {
        let (x, y, z) = (sx[i], sy[i], sz[i]);
        dx[i] = c[0][i] * x + c[1][i] * y + c[2][i] * z;
        dy[i] = c[3][i] * x + c[4][i] * y + c[5][i] * z;
        dz[i] = c[6][i] * x + c[7][i] * y + c[8][i] * z;
    }
    Ok(())
}

fn drive<T: Real, const K: usize, S: Source<T, K>>(
    s: &S,
    n: usize,
    policy: Validation,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
) -> Result<BatchReport> {
    check_points(n, &src, &dst)?;
    if policy == Validation::Strict {
        strict_check(s, src)?;
    }
    if n < PAR_MIN_LEN {
        return Ok(run_span(s, 0, policy, src, dst));
    }
    let parts = par_split(src, dst, |base, src, dst| run_span(s, base, policy, src, dst));
    Ok(merge(parts))
}

fn drive_in_place<T: Real, const K: usize, S: Source<T, K>>(
    s: &S,
    n: usize,
    policy: Validation,
    pts: Dst<'_, T>,
) -> Result<BatchReport> {
    check_points_in_place(n, &pts)?;
    if policy == Validation::Strict {
        strict_check(s, [&*pts[0], &*pts[1], &*pts[2]])?;
    }
    if n < PAR_MIN_LEN {
        return Ok(run_span_in_place(s, 0, policy, pts));
    }
    let parts = par_split_in_place(pts, |base, p| run_span_in_place(s, base, policy, p));
    Ok(merge(parts))
}

fn merge(parts: Vec<BatchReport>) -> BatchReport {
    parts.into_iter().fold(BatchReport::default(), |mut acc, r| {
        acc.merge(r);
        acc
    })
}

/// Rotates point `i` by quaternion `i`: `dst[i] = q̂[i]·src[i]·q̂̄[i]` with `q̂ = q/|q|`, under
/// the caller's [`Validation`] policy; parallel from [`PAR_MIN_LEN`] points.
///
/// ```
/// use rotbatch::batch::{rotate_points, QuatBatch, Validation};
/// let h = 0.5f32.sqrt();
/// // A quarter turn about z, and a zero quaternion.
/// let q = QuatBatch::from_wxyz(&[[h, 0.0, 0.0, h], [0.0; 4]]);
/// let (x, y, z) = ([1.0f32, 1.0], [0.0f32, 0.0], [0.0f32, 0.0]);
/// let (mut ox, mut oy, mut oz) = ([0.0f32; 2], [0.0f32; 2], [0.0f32; 2]);
/// let report = rotate_points(q.as_ref(), [&x, &y, &z], [&mut ox, &mut oy, &mut oz],
///                            Validation::SkipAndFlag)?;
/// assert!(ox[0].abs() < 1e-6 && (oy[0] - 1.0).abs() < 1e-6);
/// assert_eq!((ox[1], report.zero_rotations, report.skipped.clone()), (1.0, 1, vec![1]));
/// assert!(rotate_points(q.as_ref(), [&x, &y, &z], [&mut ox, &mut oy, &mut oz],
///                       Validation::Strict).is_err());
/// # Ok::<(), rotbatch::Error>(())
/// ```
///
/// # Errors
/// [`ErrorKind::LengthMismatch`]; under [`Validation::Strict`],
/// [`ErrorKind::InvalidQuaternion`] or [`ErrorKind::NonFinite`] naming the first bad index
/// (nothing written then).
pub fn rotate_points<T: Real>(
    q: QuatBatchRef<'_, T>,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
    policy: Validation,
) -> Result<BatchReport> {
    drive(&QuatSource::new(q), q.len(), policy, src, dst)
}

/// In-place [`rotate_points`].
///
/// # Errors
/// As [`rotate_points`]; under [`Validation::Strict`] the points are unchanged on error.
pub fn rotate_points_in_place<T: Real>(
    q: QuatBatchRef<'_, T>,
    pts: Dst<'_, T>,
    policy: Validation,
) -> Result<BatchReport> {
    drive_in_place(&QuatSource::new(q), q.len(), policy, pts)
}

/// Fused convert-and-apply: rotates point `i` by the Euler angles
/// `[angles[0][i], angles[1][i], angles[2][i]]` of `seq` (in `unit`), building each rotation
/// in registers — no batch of N rotations is stored. Non-finite angles count as non-finite
/// rotations; [`Validation::Normalize`] acts as [`Validation::SkipAndFlag`] (Euler rotations
/// are unit by construction).
///
/// # Errors
/// [`ErrorKind::LengthMismatch`]; under [`Validation::Strict`], [`ErrorKind::NonFinite`]
/// naming the first bad index (nothing written then).
pub fn rotate_points_euler<T: Real>(
    seq: EulerSeq,
    unit: AngleUnit,
    angles: Src<'_, T>,
    src: Src<'_, T>,
    dst: Dst<'_, T>,
    policy: Validation,
) -> Result<BatchReport> {
    let n = same_len("Euler angles", &[angles[0].len(), angles[1].len(), angles[2].len()])?;
    drive(&EulerSource::new(EulerPlan::new(seq), unit.factor(), angles), n, policy, src, dst)
}

/// In-place [`rotate_points_euler`].
///
/// # Errors
/// As [`rotate_points_euler`].
pub fn rotate_points_euler_in_place<T: Real>(
    seq: EulerSeq,
    unit: AngleUnit,
    angles: Src<'_, T>,
    pts: Dst<'_, T>,
    policy: Validation,
) -> Result<BatchReport> {
    let n = same_len("Euler angles", &[angles[0].len(), angles[1].len(), angles[2].len()])?;
    drive_in_place(&EulerSource::new(EulerPlan::new(seq), unit.factor(), angles), n, policy, pts)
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
/// (`t = 1`), built in registers from one precomputed relative rotation (one `sin_cos` per
/// point). Non-finite times count as non-finite rotations.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`]; [`ErrorKind::InvalidQuaternion`] if a pose is zero or not
/// finite, or (except under [`Validation::Normalize`]) not unit; under
/// [`Validation::Strict`], [`ErrorKind::NonFinite`] naming the first bad index.
pub fn deskew_points<T: Real>(
    q0: [T; 4],
    q1: [T; 4],
    t: &[T],
    src: Src<'_, T>,
    dst: Dst<'_, T>,
    policy: Validation,
) -> Result<BatchReport> {
    let g = Geodesic::new(pose(q0, "q0", policy)?, pose(q1, "q1", policy)?);
    drive(&TimeSource::new(g, t), t.len(), policy, src, dst)
}

/// In-place [`deskew_points`].
///
/// # Errors
/// As [`deskew_points`].
pub fn deskew_points_in_place<T: Real>(
    q0: [T; 4],
    q1: [T; 4],
    t: &[T],
    pts: Dst<'_, T>,
    policy: Validation,
) -> Result<BatchReport> {
    let g = Geodesic::new(pose(q0, "q0", policy)?, pose(q1, "q1", policy)?);
    drive_in_place(&TimeSource::new(g, t), t.len(), policy, pts)
}
