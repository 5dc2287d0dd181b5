//! Conversions into and out of a quaternion batch: axis-angle, rotation vectors, Euler
//! angles (any of the 24 conventions, radians or degrees), and per-element 3×3 matrices.

use super::EulerSeq;
use super::algebra::same_len;
use super::kernels::{self as k, EulerPlan};
use super::store::{MatBatch, QuatBatch, QuatBatchMut, QuatBatchRef};
use crate::dispatch::{self, Engine, SimdReal};
use crate::kernel::Scalar;
use crate::kernel::per_point::{EulerOp, EulerToQuat};
use crate::kernel::trig::{sin_cos, trig_limit};
use crate::points::aligned::AlignedBuf;
use crate::{Error, ErrorKind, Real, Result};

/// The unit of Euler angles going in or out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum AngleUnit {
    /// Radians (the default everywhere in this crate).
    #[default]
    Radians,
    /// Degrees.
    Degrees,
}

impl AngleUnit {
    /// Multiplier from this unit to radians.
    pub(crate) fn factor<T: Real>(self) -> T {
        match self {
            Self::Radians => T::ONE,
            Self::Degrees => T::from_f64(std::f64::consts::PI / 180.0),
        }
    }
}

fn first_nonfinite<T: Real>(arrays: &[&[T]]) -> Option<usize> {
    let n = arrays.first().map_or(0, |a| a.len());
    (0..n).find(|&i| arrays.iter().any(|a| !a[i].is_finite()))
}

fn nonfinite_error(what: &str, i: usize) -> Error {
    Error::new(ErrorKind::NonFinite, format!("{what} {i} has a NaN or infinite component"))
        .at_index(i)
}

/// Writes `q_i(a)·q_j(b)·q_k(c)` for every element (angles in `unit`), given a plan.
/// The plan's slot mapping is resolved here, once per call, so the loop has fixed outputs.
#[inline(always)]
pub(crate) fn euler_to_quat_slices<T: Real>(
    plan: EulerPlan,
    unit: AngleUnit,
    angles: [&[T]; 3],
    out: QuatBatchMut<'_, T>,
) {
    let n = out.len();
    let half = unit.factor::<T>() * T::from_f64(0.5);
    let [a0, a1, a2] = if plan.reversed { [angles[2], angles[1], angles[0]] } else { angles };
    let (a0, a1, a2) = (&a0[..n], &a1[..n], &a2[..n]);
    let sigma = T::from_f64(plan.parity);
    let QuatBatchMut { w, x, y, z } = out;
    let mut slots = [Some(x), Some(y), Some(z)];
    let [oi, oj, ok] = plan.slot.map(|s| slots[s - 1].take().expect("slots are a permutation"));
    let (w, oi, oj, ok) = (&mut w[..n], &mut oi[..n], &mut oj[..n], &mut ok[..n]);
    let lim = trig_limit::<T>() / half.abs();
    let in_range = (0..n).fold(true, |acc, e| {
        acc & (a0[e].abs() <= lim) & (a1[e].abs() <= lim) & (a2[e].abs() <= lim)
    });
    if in_range {
        for e in 0..n {
            let h = [
                sin_cos(Scalar, a0[e] * half),
                sin_cos(Scalar, a1[e] * half),
                sin_cos(Scalar, a2[e] * half),
            ];
            let q = k::euler_canonical(plan.proper, sigma, h);
            w[e] = q[0];
            oi[e] = q[1];
            oj[e] = q[2];
            ok[e] = q[3];
        }
        return;
    }
    for e in 0..n {
        let h = [(a0[e] * half).sin_cos(), (a1[e] * half).sin_cos(), (a2[e] * half).sin_cos()];
        let q = k::euler_canonical(plan.proper, sigma, h);
        w[e] = q[0];
        oi[e] = q[1];
        oj[e] = q[2];
        ok[e] = q[3];
    }
}

/// Quaternions of per-element Euler angles `angles = [first, second, third]` (SoA, in the
/// order the convention names its axes) into `out`, on the engine's tier (vectorized sine
/// and cosine; angles beyond its range, over 8192 rad in f32, take the library's).
/// [`QuatBatch::from_euler`] is the same conversion as a plain loop.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`]; [`ErrorKind::NonFinite`] naming the first element with a
/// NaN or infinite angle (nothing is written then).
pub fn euler_to_quat_into<T: SimdReal>(
    engine: &Engine,
    seq: EulerSeq,
    unit: AngleUnit,
    angles: [&[T]; 3],
    out: QuatBatchMut<'_, T>,
) -> Result<()> {
    same_len("Euler angles", &[angles[0].len(), angles[1].len(), angles[2].len(), out.len()])?;
    if let Some(i) = first_nonfinite(&angles) {
        return Err(nonfinite_error("Euler angle triple", i));
    }
    let plan = EulerPlan::new(seq);
    let op = EulerOp::new(plan.slot, plan.proper, plan.parity, unit.factor());
    let lim = op.limit();
    let in_range = angles.iter().all(|a| a.iter().fold(true, |acc, v| acc & (v.abs() <= lim)));
    if !in_range {
        euler_to_quat_slices(plan, unit, angles, out);
        return Ok(());
    }
    let angles = if plan.reversed { [angles[2], angles[1], angles[0]] } else { angles };
    let QuatBatchMut { w, x, y, z } = out;
    dispatch::run(engine.tier(), EulerToQuat { op, angles, out: [w, x, y, z] })
}

/// The threshold of the gimbal-lock mask, radians: the rotation layer's
/// [`EulerAngles::GIMBAL_TOLERANCE`](crate::EulerAngles::GIMBAL_TOLERANCE) for f32 and
/// [`DEulerAngles::GIMBAL_TOLERANCE`](crate::DEulerAngles::GIMBAL_TOLERANCE) for f64 (about
/// `√ε`: closer to the singularity, the rounding error of the first and third angles' split,
/// about `ε / distance`, exceeds `√ε` itself), so batch and scalar masks agree.
pub fn gimbal_threshold<T: Real>() -> T {
    if T::EPSILON > T::from_f64(1e-10) {
        T::from_f64(f64::from(crate::EulerAngles::GIMBAL_TOLERANCE))
    } else {
        T::from_f64(crate::DEulerAngles::GIMBAL_TOLERANCE)
    }
}

/// Euler angles of every element of `q` (taken as unit) for `seq`, in `unit`, into
/// `out = [first, second, third]`, with `locked[i]` set where the middle angle is within
/// [`gimbal_threshold`] of its singularity (0 or π for proper sequences, ±π/2 for Tait–Bryan).
/// At a lock only the sum (or difference) of the outer angles is defined: the third angle is
/// set to 0 and the first carries the rotation, so the angles still reproduce `q`.
/// First and third angles lie in [−π, π]; the middle in [0, π] (proper) or [−π/2, π/2].
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless all arrays have the length of `q`.
pub fn quat_to_euler_into<T: Real>(
    q: QuatBatchRef<'_, T>,
    seq: EulerSeq,
    unit: AngleUnit,
    out: [&mut [T]; 3],
    locked: &mut [bool],
) -> Result<()> {
    let n = same_len(
        "Euler angles",
        &[q.len(), out[0].len(), out[1].len(), out[2].len(), locked.len()],
    )?;
    let mut ext = k::axis_indices(seq);
    let intrinsic = seq.is_intrinsic();
    if intrinsic {
        ext.reverse();
    }
    let proper = ext[0] == ext[2];
    if proper {
        ext[2] = 3 - ext[0] - ext[1];
    }
    let sigma = if (ext[1] + 3 - ext[0]) % 3 == 1 { T::ONE } else { -T::ONE };
    let eps = gimbal_threshold::<T>();
    let scale = T::ONE / unit.factor::<T>();
    let [o0, o1, o2] = out;
    let (o0, o1, o2, locked) = (&mut o0[..n], &mut o1[..n], &mut o2[..n], &mut locked[..n]);
    for i in 0..n {
        let (e, l) =
            k::quat_to_euler([q.w[i], q.x[i], q.y[i], q.z[i]], ext, proper, sigma, intrinsic, eps);
        o0[i] = e[0] * scale;
        o1[i] = e[1] * scale;
        o2[i] = e[2] * scale;
        locked[i] = l;
    }
    Ok(())
}

/// Per-element Euler angles of a batch, with the gimbal-lock mask, as returned by
/// [`QuatBatch::to_euler`].
#[derive(Clone, Debug)]
pub struct EulerBatch<T: Real> {
    angles: [AlignedBuf<T>; 3],
    locked: Vec<bool>,
}

impl<T: Real> EulerBatch<T> {
    /// The first, second and third angles of every element.
    pub fn angles(&self) -> [&[T]; 3] {
        [self.angles[0].as_slice(), self.angles[1].as_slice(), self.angles[2].as_slice()]
    }

    /// Element `i` as `[first, second, third]`, or `None` past the end.
    pub fn get(&self, i: usize) -> Option<[T; 3]> {
        (i < self.len()).then(|| std::array::from_fn(|k| self.angles[k].as_slice()[i]))
    }

    /// `true` where the element is at a gimbal lock (see [`quat_to_euler_into`]).
    pub fn locked(&self) -> &[bool] {
        &self.locked
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.locked.len()
    }

    /// True when there is no element.
    pub fn is_empty(&self) -> bool {
        self.locked.is_empty()
    }
}

/// Writes the row-major 3×3 matrices of unit quaternions `q` into nine coefficient slices.
#[inline(always)]
pub(crate) fn to_matrices_slices<T: Real>(q: QuatBatchRef<'_, T>, m: [&mut [T]; 9]) {
    let n = q.len();
    let [m0, m1, m2, m3, m4, m5, m6, m7, m8] = m;
    let (m0, m1, m2) = (&mut m0[..n], &mut m1[..n], &mut m2[..n]);
    let (m3, m4, m5) = (&mut m3[..n], &mut m4[..n], &mut m5[..n]);
    let (m6, m7, m8) = (&mut m6[..n], &mut m7[..n], &mut m8[..n]);
    let (w, x, y, z) = (&q.w[..n], &q.x[..n], &q.y[..n], &q.z[..n]);
    for i in 0..n {
        let r = k::to_matrix_scaled([w[i], x[i], y[i], z[i]], T::TWO);
        m0[i] = r[0];
        m1[i] = r[1];
        m2[i] = r[2];
        m3[i] = r[3];
        m4[i] = r[4];
        m5[i] = r[5];
        m6[i] = r[6];
        m7[i] = r[7];
        m8[i] = r[8];
    }
}

impl<'a, T: Real> QuatBatchRef<'a, T> {
    /// Per-element rotation matrices (row-major SoA, see [`MatBatch`]); the quaternions are
    /// taken as unit (normalize first if unsure).
    pub fn to_matrices(&self) -> MatBatch<T> {
        let mut m = MatBatch::zeroed(self.len());
        to_matrices_slices(*self, m.coeffs_mut());
        m
    }

    /// Per-element Euler angles for `seq`, in `unit`, with the gimbal-lock mask; see
    /// [`quat_to_euler_into`].
    pub fn to_euler(&self, seq: EulerSeq, unit: AngleUnit) -> EulerBatch<T> {
        let n = self.len();
        let mut angles = std::array::from_fn(|_| AlignedBuf::filled(n, T::ZERO));
        let mut locked = vec![false; n];
        let [a, b, c] = &mut angles;
        // Lengths agree by construction.
        let _ = quat_to_euler_into(
            *self,
            seq,
            unit,
            [a.as_mut_slice(), b.as_mut_slice(), c.as_mut_slice()],
            &mut locked,
        );
        EulerBatch { angles, locked }
    }
}

impl<T: Real> QuatBatch<T> {
    /// Per-element rotation matrices, see [`QuatBatchRef::to_matrices`].
    pub fn to_matrices(&self) -> MatBatch<T> {
        self.as_ref().to_matrices()
    }

    /// Per-element Euler angles, see [`QuatBatchRef::to_euler`].
    pub fn to_euler(&self, seq: EulerSeq, unit: AngleUnit) -> EulerBatch<T> {
        self.as_ref().to_euler(seq, unit)
    }

    /// Rotations of per-element Euler angles `[first, second, third]` in radians, for any of
    /// the 24 conventions. Intrinsic `"XYZ"` with angles `(a, b, c)` is
    /// `q_x(a)·q_y(b)·q_z(c)`; extrinsic `"xyz"` is `q_z(c)·q_y(b)·q_x(a)`.
    ///
    /// ```
    /// use rotbatch::batch::{EulerSeq, QuatBatch};
    /// let seq: EulerSeq = "ZYX".parse()?;
    /// let q = QuatBatch::<f64>::from_euler(seq, &[[std::f64::consts::FRAC_PI_2, 0.0, 0.0]])?;
    /// let [w, _, _, z] = q.get(0).unwrap();
    /// assert!((w - z).abs() < 1e-15 && (w - 0.5f64.sqrt()).abs() < 1e-15);
    /// # Ok::<(), rotbatch::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`ErrorKind::NonFinite`] naming the first element with a NaN or infinite angle.
    pub fn from_euler(seq: EulerSeq, angles: &[[T; 3]]) -> Result<Self> {
        Self::from_euler_in(seq, AngleUnit::Radians, angles)
    }

    /// As [`from_euler`](Self::from_euler), angles in degrees.
    ///
    /// # Errors
    /// [`ErrorKind::NonFinite`] naming the first element with a NaN or infinite angle.
    pub fn from_euler_degrees(seq: EulerSeq, angles: &[[T; 3]]) -> Result<Self> {
        Self::from_euler_in(seq, AngleUnit::Degrees, angles)
    }

    fn from_euler_in(seq: EulerSeq, unit: AngleUnit, angles: &[[T; 3]]) -> Result<Self> {
        let split: [Vec<T>; 3] = std::array::from_fn(|k| angles.iter().map(|a| a[k]).collect());
        let split = [&split[0][..], &split[1][..], &split[2][..]];
        if let Some(i) = first_nonfinite(&split) {
            return Err(nonfinite_error("Euler angle triple", i));
        }
        let mut out = Self::identity(angles.len());
        euler_to_quat_slices(EulerPlan::new(seq), unit, split, out.as_mut());
        Ok(out)
    }

    /// Rotations by `angles[i]` radians about `axes[i]` (right-handed; the axis need not be
    /// unit, it is normalized).
    ///
    /// # Errors
    /// [`ErrorKind::LengthMismatch`]; [`ErrorKind::NonFinite`] for a NaN or infinite axis or
    /// angle; [`ErrorKind::InvalidArgument`] for a zero axis — each naming the first bad index.
    pub fn from_axis_angle(axes: &[[T; 3]], angles: &[T]) -> Result<Self> {
        let n = same_len("axis-angle", &[axes.len(), angles.len()])?;
        let mut out = Self::identity(n);
        let mut m = out.as_mut();
        for i in 0..n {
            let [ax, ay, az] = axes[i];
            if !(ax.is_finite() && ay.is_finite() && az.is_finite() && angles[i].is_finite()) {
                return Err(nonfinite_error("axis-angle", i));
            }
            // Scale by the largest component first so the squared norm cannot overflow or
            // underflow for finite axes.
            let big = ax.abs().max(ay.abs()).max(az.abs());
            if big == T::ZERO {
                return Err(Error::new(
                    ErrorKind::InvalidArgument,
                    format!("axis-angle {i}: the axis is zero, expected a non-zero direction"),
                )
                .at_index(i));
            }
            let (ux, uy, uz) = (ax / big, ay / big, az / big);
            let len = (ux * ux + uy * uy + uz * uz).sqrt();
            let (s, c) = (angles[i] * T::from_f64(0.5)).sin_cos();
            let f = s / len;
            m.set(i, [c, ux * f, uy * f, uz * f]);
        }
        Ok(out)
    }

    /// Rotations from rotation vectors (axis × angle in radians; zero is the identity).
    ///
    /// # Errors
    /// [`ErrorKind::NonFinite`] naming the first vector with a NaN or infinite component;
    /// [`ErrorKind::OutOfRange`] for a vector whose length overflows.
    pub fn from_rotation_vectors(v: &[[T; 3]]) -> Result<Self> {
        let mut out = Self::identity(v.len());
        let mut m = out.as_mut();
        for (i, &[x, y, z]) in v.iter().enumerate() {
            if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                return Err(nonfinite_error("rotation vector", i));
            }
            let angle = (x * x + y * y + z * z).sqrt();
            if !angle.is_finite() {
                return Err(Error::new(
                    ErrorKind::OutOfRange,
                    format!("rotation vector {i}: its length overflows {}", T::NAME),
                )
                .at_index(i));
            }
            let half = angle * T::from_f64(0.5);
            let (s, c) = half.sin_cos();
            // sin(θ/2)/θ → 1/2 − θ²/48 as θ → 0: the series avoids 0/0 and is exact to
            // rounding below the fourth root of ε.
            let f = if angle < T::EPSILON.sqrt().sqrt() {
                T::from_f64(0.5) - angle * angle / T::from_f64(48.0)
            } else {
                s / angle
            };
            m.set(i, [c, x * f, y * f, z * f]);
        }
        Ok(out)
    }
}
