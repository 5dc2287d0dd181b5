//! Batch quaternion algebra over SoA views: products, conjugate, inverse, normalize,
//! canonical sign, angles between pairs, slerp.
//!
//! Each function checks lengths (and, where a value can be undefined, the inputs) before it
//! writes anything, then runs one branch-free loop from [`kernels`](super::kernels).

use super::kernels::{self as k, Geodesic};
use super::store::{QuatBatch, QuatBatchMut, QuatBatchRef};
use crate::{Error, ErrorKind, Real, Result};

pub(crate) fn same_len(what: &str, lens: &[usize]) -> Result<usize> {
    let n = lens[0];
    match lens.iter().position(|&l| l != n) {
        None => Ok(n),
        Some(i) => Err(Error::new(
            ErrorKind::LengthMismatch,
            format!("{what}: operand {i} has {} elements but operand 0 has {n}", lens[i]),
        )),
    }
}

/// Applies `f` to element `i` of `a` for every `i`, writing `out`. The re-slicing to `n` is
/// what lets the compiler drop bounds checks and vectorize.
#[inline(always)]
fn map1<T: Real>(a: QuatBatchRef<'_, T>, out: QuatBatchMut<'_, T>, f: impl Fn([T; 4]) -> [T; 4]) {
    let n = out.len();
    let (aw, ax, ay, az) = (&a.w[..n], &a.x[..n], &a.y[..n], &a.z[..n]);
    let (ow, ox, oy, oz) = (&mut out.w[..n], &mut out.x[..n], &mut out.y[..n], &mut out.z[..n]);
    for i in 0..n {
        let r = f([aw[i], ax[i], ay[i], az[i]]);
        ow[i] = r[0];
        ox[i] = r[1];
        oy[i] = r[2];
        oz[i] = r[3];
    }
}

#[inline(always)]
fn map1_in_place<T: Real>(q: QuatBatchMut<'_, T>, f: impl Fn([T; 4]) -> [T; 4]) {
    let n = q.len();
    let (w, x, y, z) = (&mut q.w[..n], &mut q.x[..n], &mut q.y[..n], &mut q.z[..n]);
    for i in 0..n {
        let r = f([w[i], x[i], y[i], z[i]]);
        w[i] = r[0];
        x[i] = r[1];
        y[i] = r[2];
        z[i] = r[3];
    }
}

#[inline(always)]
fn map2<T: Real>(
    a: QuatBatchRef<'_, T>,
    b: QuatBatchRef<'_, T>,
    out: QuatBatchMut<'_, T>,
    f: impl Fn([T; 4], [T; 4]) -> [T; 4],
) {
    let n = out.len();
    let (aw, ax, ay, az) = (&a.w[..n], &a.x[..n], &a.y[..n], &a.z[..n]);
    let (bw, bx, by, bz) = (&b.w[..n], &b.x[..n], &b.y[..n], &b.z[..n]);
    let (ow, ox, oy, oz) = (&mut out.w[..n], &mut out.x[..n], &mut out.y[..n], &mut out.z[..n]);
    for i in 0..n {
        let r = f([aw[i], ax[i], ay[i], az[i]], [bw[i], bx[i], by[i], bz[i]]);
        ow[i] = r[0];
        ox[i] = r[1];
        oy[i] = r[2];
        oz[i] = r[3];
    }
}

/// The first index whose quaternion has no finite, non-zero norm, with the reason.
fn first_degenerate<T: Real>(a: QuatBatchRef<'_, T>) -> Option<(usize, &'static str)> {
    (0..a.len()).find_map(|i| {
        let q = [a.w[i], a.x[i], a.y[i], a.z[i]];
        if q.iter().any(|c| !c.is_finite()) {
            Some((i, "has a NaN or infinite component"))
        } else if k::norm2(q).partial_cmp(&T::ZERO) != Some(std::cmp::Ordering::Greater) {
            Some((i, "is zero (or its squared norm underflows)"))
        } else if !k::norm2(q).is_finite() {
            Some((i, "has a squared norm that overflows"))
        } else {
            None
        }
    })
}

fn degenerate_error(op: &str, i: usize, why: &str) -> Error {
    Error::new(ErrorKind::InvalidQuaternion, format!("{op}: quaternion {i} {why}")).at_index(i)
}

/// `out[i] = a[i]·b[i]` (Hamilton product: apply `b[i]`, then `a[i]`).
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless all three have the same length.
pub fn mul_into<T: Real>(
    a: QuatBatchRef<'_, T>,
    b: QuatBatchRef<'_, T>,
    out: QuatBatchMut<'_, T>,
) -> Result<()> {
    same_len("quaternion product", &[a.len(), b.len(), out.len()])?;
    map2(a, b, out, k::qmul);
    Ok(())
}

/// `out[i] = q·b[i]`: one rotation composed after many.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless `b` and `out` have the same length.
pub fn mul_left_into<T: Real>(
    q: [T; 4],
    b: QuatBatchRef<'_, T>,
    out: QuatBatchMut<'_, T>,
) -> Result<()> {
    same_len("quaternion product", &[b.len(), out.len()])?;
    map1(b, out, |x| k::qmul(q, x));
    Ok(())
}

/// `out[i] = a[i]·q`: one rotation composed before many.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless `a` and `out` have the same length.
pub fn mul_right_into<T: Real>(
    a: QuatBatchRef<'_, T>,
    q: [T; 4],
    out: QuatBatchMut<'_, T>,
) -> Result<()> {
    same_len("quaternion product", &[a.len(), out.len()])?;
    map1(a, out, |x| k::qmul(x, q));
    Ok(())
}

/// `out[i] = conj(a[i]) = (w, −x, −y, −z)`: the inverse rotation for unit quaternions.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless `a` and `out` have the same length.
pub fn conjugate_into<T: Real>(a: QuatBatchRef<'_, T>, out: QuatBatchMut<'_, T>) -> Result<()> {
    same_len("quaternion conjugate", &[a.len(), out.len()])?;
    map1(a, out, |q| [q[0], -q[1], -q[2], -q[3]]);
    Ok(())
}

/// `out[i] = a[i]⁻¹ = conj(a[i]) / |a[i]|²`, exact for non-unit quaternions too.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`]; [`ErrorKind::InvalidQuaternion`] naming the first zero or
/// non-finite element (nothing is written then).
pub fn inverse_into<T: Real>(a: QuatBatchRef<'_, T>, out: QuatBatchMut<'_, T>) -> Result<()> {
    same_len("quaternion inverse", &[a.len(), out.len()])?;
    if let Some((i, why)) = first_degenerate(a) {
        return Err(degenerate_error("quaternion inverse", i, why));
    }
    map1(a, out, |q| {
        let r = T::ONE / k::norm2(q);
        [q[0] * r, -q[1] * r, -q[2] * r, -q[3] * r]
    });
    Ok(())
}

/// `out[i] = a[i] / |a[i]|`.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`]; [`ErrorKind::InvalidQuaternion`] naming the first zero or
/// non-finite element (nothing is written then).
pub fn normalize_into<T: Real>(a: QuatBatchRef<'_, T>, out: QuatBatchMut<'_, T>) -> Result<()> {
    same_len("quaternion normalize", &[a.len(), out.len()])?;
    if let Some((i, why)) = first_degenerate(a) {
        return Err(degenerate_error("quaternion normalize", i, why));
    }
    map1(a, out, normalize1);
    Ok(())
}

#[inline(always)]
fn normalize1<T: Real>(q: [T; 4]) -> [T; 4] {
    let r = T::ONE / k::norm2(q).sqrt();
    [q[0] * r, q[1] * r, q[2] * r, q[3] * r]
}

/// `out[i]` = `a[i]` or `−a[i]`, whichever has `w ≥ 0` (ties at `w = 0` broken by the first
/// non-zero of `x, y, z`), so equal rotations get equal coefficients.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless `a` and `out` have the same length.
pub fn canonicalize_into<T: Real>(a: QuatBatchRef<'_, T>, out: QuatBatchMut<'_, T>) -> Result<()> {
    same_len("quaternion canonicalize", &[a.len(), out.len()])?;
    map1(a, out, k::canonical);
    Ok(())
}

/// `out[i]` = the angle in radians, in [0, π], of the rotation taking `a[i]` to `b[i]`
/// (`q` and `−q` count as the same rotation). Inputs are taken as unit.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless all three have the same length.
pub fn angle_between_into<T: Real>(
    a: QuatBatchRef<'_, T>,
    b: QuatBatchRef<'_, T>,
    out: &mut [T],
) -> Result<()> {
    let n = same_len("quaternion angle", &[a.len(), b.len(), out.len()])?;
    let out = &mut out[..n];
    for (i, o) in out.iter_mut().enumerate() {
        *o = k::angle_between([a.w[i], a.x[i], a.y[i], a.z[i]], [b.w[i], b.x[i], b.y[i], b.z[i]]);
    }
    Ok(())
}

/// `out[i]` = shortest-path spherical interpolation from `a[i]` (at `t = 0`) to `b[i]`
/// (at `t = 1`) at `t[i]`. Inputs are taken as unit.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless all four have the same length.
pub fn slerp_into<T: Real>(
    a: QuatBatchRef<'_, T>,
    b: QuatBatchRef<'_, T>,
    t: &[T],
    out: QuatBatchMut<'_, T>,
) -> Result<()> {
    let n = same_len("quaternion slerp", &[a.len(), b.len(), t.len(), out.len()])?;
    let t = &t[..n];
    let (ow, ox, oy, oz) = (&mut out.w[..n], &mut out.x[..n], &mut out.y[..n], &mut out.z[..n]);
    for i in 0..n {
        let qa = [a.w[i], a.x[i], a.y[i], a.z[i]];
        let qb = [b.w[i], b.x[i], b.y[i], b.z[i]];
        let (wa, wb) = k::slerp_weights(qa, qb, t[i]);
        ow[i] = wa * qa[0] + wb * qb[0];
        ox[i] = wa * qa[1] + wb * qb[1];
        oy[i] = wa * qa[2] + wb * qb[2];
        oz[i] = wa * qa[3] + wb * qb[3];
    }
    Ok(())
}

/// `out[i]` = shortest-path spherical interpolation from the unit quaternion `q0` (at
/// `t = 0`) to `q1` (at `t = 1`) at `t[i]`; the relative rotation is computed once.
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] unless `t` and `out` have the same length.
pub fn slerp_fixed_into<T: Real>(
    q0: [T; 4],
    q1: [T; 4],
    t: &[T],
    out: QuatBatchMut<'_, T>,
) -> Result<()> {
    let n = same_len("quaternion slerp", &[t.len(), out.len()])?;
    let g = Geodesic::new(q0, q1);
    let t = &t[..n];
    let (ow, ox, oy, oz) = (&mut out.w[..n], &mut out.x[..n], &mut out.y[..n], &mut out.z[..n]);
    for i in 0..n {
        let q = g.at(t[i]);
        ow[i] = q[0];
        ox[i] = q[1];
        oy[i] = q[2];
        oz[i] = q[3];
    }
    Ok(())
}

impl<T: Real> QuatBatchMut<'_, T> {
    /// Conjugates every element in place.
    pub fn conjugate_in_place(&mut self) {
        map1_in_place(self.reborrow(), |q| [q[0], -q[1], -q[2], -q[3]]);
    }

    /// Normalizes every element in place.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidQuaternion`] naming the first zero or non-finite element
    /// (nothing is changed then).
    pub fn normalize_in_place(&mut self) -> Result<()> {
        if let Some((i, why)) = first_degenerate(self.as_ref()) {
            return Err(degenerate_error("quaternion normalize", i, why));
        }
        map1_in_place(self.reborrow(), normalize1);
        Ok(())
    }

    /// Makes every element canonical (`w ≥ 0`) in place, see [`canonicalize_into`].
    pub fn canonicalize_in_place(&mut self) {
        map1_in_place(self.reborrow(), k::canonical);
    }
}

impl<T: Real> QuatBatch<T> {
    /// Pairwise products `self[i]·rhs[i]`.
    ///
    /// # Errors
    /// [`ErrorKind::LengthMismatch`] if the lengths differ.
    pub fn mul(&self, rhs: &Self) -> Result<Self> {
        let mut out = Self::identity(self.len());
        mul_into(self.as_ref(), rhs.as_ref(), out.as_mut())?;
        Ok(out)
    }

    /// Products `q·self[i]` (`q` as `[w, x, y, z]`).
    pub fn mul_left(&self, q: [T; 4]) -> Self {
        let mut out = Self::identity(self.len());
        map1(self.as_ref(), out.as_mut(), |x| k::qmul(q, x));
        out
    }

    /// Products `self[i]·q` (`q` as `[w, x, y, z]`).
    pub fn mul_right(&self, q: [T; 4]) -> Self {
        let mut out = Self::identity(self.len());
        map1(self.as_ref(), out.as_mut(), |x| k::qmul(x, q));
        out
    }

    /// Conjugates.
    pub fn conjugate(&self) -> Self {
        let mut out = self.clone();
        out.as_mut().conjugate_in_place();
        out
    }

    /// Inverses (exact for non-unit quaternions).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidQuaternion`] naming the first zero or non-finite element.
    pub fn inverse(&self) -> Result<Self> {
        let mut out = Self::identity(self.len());
        inverse_into(self.as_ref(), out.as_mut())?;
        Ok(out)
    }

    /// Unit-length copies.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidQuaternion`] naming the first zero or non-finite element.
    pub fn normalize(&self) -> Result<Self> {
        let mut out = self.clone();
        out.as_mut().normalize_in_place()?;
        Ok(out)
    }

    /// Canonical-sign copies (`w ≥ 0`).
    pub fn canonicalize(&self) -> Self {
        let mut out = self.clone();
        out.as_mut().canonicalize_in_place();
        out
    }

    /// Angles in radians between `self[i]` and `other[i]`, in [0, π].
    ///
    /// # Errors
    /// [`ErrorKind::LengthMismatch`] if the lengths differ.
    pub fn angle_between(&self, other: &Self) -> Result<Vec<T>> {
        let mut out = vec![T::ZERO; self.len()];
        angle_between_into(self.as_ref(), other.as_ref(), &mut out)?;
        Ok(out)
    }

    /// Shortest-path slerp from `self[i]` to `other[i]` at `t[i]`.
    ///
    /// # Errors
    /// [`ErrorKind::LengthMismatch`] if the lengths differ.
    pub fn slerp(&self, other: &Self, t: &[T]) -> Result<Self> {
        let mut out = Self::identity(self.len());
        slerp_into(self.as_ref(), other.as_ref(), t, out.as_mut())?;
        Ok(out)
    }

    /// The rotations along the shortest path from unit `q0` (`t = 0`) to unit `q1` (`t = 1`)
    /// at every `t[i]`.
    pub fn from_slerp(q0: [T; 4], q1: [T; 4], t: &[T]) -> Self {
        let mut out = Self::identity(t.len());
        map_t(q0, q1, t, out.as_mut());
        out
    }
}

fn map_t<T: Real>(q0: [T; 4], q1: [T; 4], t: &[T], out: QuatBatchMut<'_, T>) {
    // Lengths agree by construction.
    let _ = slerp_fixed_into(q0, q1, t, out);
}
