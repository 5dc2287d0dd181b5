//! The seam between the file formats and the numeric kernels: whatever turns coordinates
//! in place, chunk by chunk.

use crate::{Engine, Error, ErrorKind, Result, SoaMut};

/// A transform applied in place to structure-of-arrays coordinate chunks.
///
/// The readers hand every chunk of positions (and, separately, of normals) to one of these,
/// so the numeric engine can be swapped without touching the file formats. `float` file
/// properties go through the `f32` methods, `double` ones (and all text and LAS
/// coordinates) through the `f64` methods.
pub trait ChunkTransform: Sync {
    /// Transforms positions `(x[i], y[i], z[i])` in place.
    fn apply_f32(&self, x: &mut [f32], y: &mut [f32], z: &mut [f32]) -> Result<()>;
    /// Transforms positions in place, in double precision.
    fn apply_f64(&self, x: &mut [f64], y: &mut [f64], z: &mut [f64]) -> Result<()>;
    /// Transforms normal vectors in place (no translation; for a non-rigid transform, by the
    /// inverse transpose and re-normalized).
    fn apply_normals_f32(&self, x: &mut [f32], y: &mut [f32], z: &mut [f32]) -> Result<()>;
    /// Transforms normal vectors in place, in double precision.
    fn apply_normals_f64(&self, x: &mut [f64], y: &mut [f64], z: &mut [f64]) -> Result<()>;
    /// The transform as a row-major 3×4 affine matrix (used for LAS bounds and reports).
    /// For a timed transform ([`Self::time_field`] is `Some`) it is only an estimate, and
    /// nothing that must contain every point (LAS offsets) may be derived from it.
    fn affine(&self) -> [f64; 12];
    /// The name of the per-point time field this transform needs, or `None` for a transform
    /// that is the same for every point. When `Some`, the formats hand each chunk's times
    /// beside its coordinates to [`Self::apply_timed_f64`] instead of calling
    /// [`Self::apply_f64`], and measure bounds instead of predicting them from
    /// [`Self::affine`].
    fn time_field(&self) -> Option<&str> {
        None
    }
    /// Transforms positions in place, point `i` by the transform at time `t[i]`.
    ///
    /// # Errors
    /// The default: [`ErrorKind::Unsupported`] (the transform takes no times).
    fn apply_timed_f64(
        &self,
        t: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
    ) -> Result<()> {
        let _ = (t, x, y, z);
        Err(untimed())
    }
    /// Transforms normal vectors in place by the rotation part at time `t[i]` (no
    /// translation).
    ///
    /// # Errors
    /// The default: [`ErrorKind::Unsupported`] (the transform takes no times).
    fn apply_timed_normals_f64(
        &self,
        t: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
    ) -> Result<()> {
        let _ = (t, x, y, z);
        Err(untimed())
    }
}

fn untimed() -> Error {
    Error::new(ErrorKind::Unsupported, "this transform does not take per-point times")
}

/// A [`ChunkTransform`] from a row-major 3×4 affine matrix, run by the crate's
/// [`Engine`] (its best SIMD tier, across the current rayon pool above its threshold).
#[derive(Debug, Clone, Copy)]
pub struct AffineTransform {
    engine: Engine,
    m: [f64; 12],
    m32: [f32; 12],
    /// Inverse transpose of the 3×3 part: what normals are multiplied by.
    n: [f64; 9],
    /// Normals need re-normalizing only when the 3×3 part is not orthonormal.
    renormalize: bool,
}

/// How far from orthonormal a 3×3 part may be and still count as a rotation: a few f32 ulps,
/// so matrices printed with 7–9 significant digits are accepted.
pub const ORTHONORMAL_TOLERANCE: f64 = 1e-6;

impl AffineTransform {
    /// The identity transform.
    pub fn identity() -> Self {
        Self {
            engine: Engine::best(),
            m: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            m32: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            n: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            renormalize: false,
        }
    }

    /// Builds the transform from a row-major 3×4 matrix, on [`Engine::new`] (the best tier,
    /// or the one `ROTBATCH_TIER` names).
    ///
    /// Fails with [`ErrorKind::NonFinite`] for a non-finite coefficient,
    /// [`ErrorKind::NotARotation`] for a singular 3×3 part (normals would have no image) and
    /// [`ErrorKind::Tier`] for a bad `ROTBATCH_TIER`.
    pub fn try_from_affine(m: [f64; 12]) -> Result<Self> {
        Self::try_from_affine_on(Engine::new()?, m)
    }

    /// [`Self::try_from_affine`] on a given engine.
    pub fn try_from_affine_on(engine: Engine, m: [f64; 12]) -> Result<Self> {
        if let Some(i) = m.iter().position(|v| !v.is_finite()) {
            return Err(
                Error::new(ErrorKind::NonFinite, "transform coefficient is not finite").at_index(i)
            );
        }
        let a = [m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]];
        let c = crate::rotation::matrix::cofactors(&a);
        let det = a[0] * c[0] + a[1] * c[1] + a[2] * c[2];
        // Relative to Hadamard's bound |det| ≤ ‖r₁‖‖r₂‖‖r₃‖, so the test ignores overall scale.
        let bound: f64 = (0..3)
            .map(|r| (0..3).map(|k| a[3 * r + k] * a[3 * r + k]).sum::<f64>().sqrt())
            .product();
        // Also catches a NaN determinant.
        if det.abs().partial_cmp(&(1e-12 * bound)) != Some(std::cmp::Ordering::Greater) {
            return Err(Error::new(
                ErrorKind::NotARotation,
                format!("the 3×3 part is singular (determinant {det}); it maps space onto a plane"),
            ));
        }
        // inverse = adjugate / det = cofactorᵀ / det, so inverse transpose = cofactor / det.
        let n = c.map(|v| v / det);
        Ok(Self {
            engine,
            m,
            m32: m.map(|v| v as f32),
            n,
            renormalize: !is_orthonormal(&a, ORTHONORMAL_TOLERANCE),
        })
    }

    /// The row-major 3×4 matrix.
    pub fn to_affine_coeffs(&self) -> [f64; 12] {
        self.m
    }
}

/// True when `a·aᵀ` is the identity within `tol` (entry-wise).
pub(crate) fn is_orthonormal(a: &[f64; 9], tol: f64) -> bool {
    (0..3).all(|i| {
        (0..3).all(|j| {
            let d: f64 = (0..3).map(|k| a[3 * i + k] * a[3 * j + k]).sum();
            (d - if i == j { 1.0 } else { 0.0 }).abs() <= tol
        })
    })
}

/// Scales each (x, y, z) to unit length; zero vectors (an "unknown" marker in many files)
/// stay zero.
fn renormalize<T: crate::Real>(x: &mut [T], y: &mut [T], z: &mut [T]) {
    for ((x, y), z) in x.iter_mut().zip(y.iter_mut()).zip(z.iter_mut()) {
        let len = (*x * *x + *y * *y + *z * *z).sqrt();
        if len > T::ZERO {
            *x = *x / len;
            *y = *y / len;
            *z = *z / len;
        }
    }
}

impl ChunkTransform for AffineTransform {
    fn apply_f32(&self, x: &mut [f32], y: &mut [f32], z: &mut [f32]) -> Result<()> {
        self.engine.par_affine_in_place(&self.m32, SoaMut::new(x, y, z)?)
    }
    fn apply_f64(&self, x: &mut [f64], y: &mut [f64], z: &mut [f64]) -> Result<()> {
        self.engine.par_affine_in_place(&self.m, SoaMut::new(x, y, z)?)
    }
    fn apply_normals_f32(&self, x: &mut [f32], y: &mut [f32], z: &mut [f32]) -> Result<()> {
        self.engine.par_matrix_in_place(&self.n.map(|v| v as f32), SoaMut::new(x, y, z)?)?;
        if self.renormalize {
            renormalize(x, y, z);
        }
        Ok(())
    }
    fn apply_normals_f64(&self, x: &mut [f64], y: &mut [f64], z: &mut [f64]) -> Result<()> {
        self.engine.par_matrix_in_place(&self.n, SoaMut::new(x, y, z)?)?;
        if self.renormalize {
            renormalize(x, y, z);
        }
        Ok(())
    }
    fn affine(&self) -> [f64; 12] {
        self.m
    }
}

/// The two coordinate types of the files, routed to the matching [`ChunkTransform`] method.
pub(crate) trait Coord: crate::Real {
    /// Calls `apply_f32`/`apply_f64` (or the normal variants).
    fn apply(
        t: &dyn ChunkTransform,
        normals: bool,
        x: &mut [Self],
        y: &mut [Self],
        z: &mut [Self],
    ) -> Result<()>;
    /// True when every value is finite: `x·0` is ±0 for a finite `x` and NaN for an
    /// infinite or NaN one, and the and of the compares vectorizes on baseline x86-64
    /// (SSE2 `mulps`/`cmpeqps`), unlike a short-circuiting search. The unsigned max of the
    /// magnitude bits this replaces did not vectorize there (SSE2 has no unsigned 32- or
    /// 64-bit max): about 3 instructions a value in the PLY and text paths (callgrind); a
    /// standalone loop over 64k values runs 2–3× faster this way.
    #[inline]
    fn all_finite(v: &[Self]) -> bool {
        v.iter().fold(true, |ok, &x| ok & (x * Self::ZERO == Self::ZERO))
    }
}

impl Coord for f32 {
    fn apply(
        t: &dyn ChunkTransform,
        normals: bool,
        x: &mut [f32],
        y: &mut [f32],
        z: &mut [f32],
    ) -> Result<()> {
        if normals { t.apply_normals_f32(x, y, z) } else { t.apply_f32(x, y, z) }
    }
}

impl Coord for f64 {
    fn apply(
        t: &dyn ChunkTransform,
        normals: bool,
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
    ) -> Result<()> {
        if normals { t.apply_normals_f64(x, y, z) } else { t.apply_f64(x, y, z) }
    }
}

/// Applies the transform to a chunk after checking the input is finite, and checks the
/// output is finite too: an overflow to infinity is an error naming the point, never a
/// silent inf/NaN in the output file. `base` is the index of the chunk's first point.
pub(crate) fn apply_checked<T: Coord>(
    t: &dyn ChunkTransform,
    normals: bool,
    base: u64,
    x: &mut [T],
    y: &mut [T],
    z: &mut [T],
) -> Result<()> {
    check_finite(x, y, z, base).map_err(|i| {
        let what = if normals { "normal" } else { "coordinate" };
        Error::new(ErrorKind::NonFinite, format!("point {i}: {what} is NaN or infinite"))
    })?;
    apply_finite_input(t, normals, base, x, y, z)
}

/// [`apply_checked`] for input already known to be finite (the caller tested it while
/// decoding): only the output is scanned.
pub(crate) fn apply_finite_input<T: Coord>(
    t: &dyn ChunkTransform,
    normals: bool,
    base: u64,
    x: &mut [T],
    y: &mut [T],
    z: &mut [T],
) -> Result<()> {
    let what = if normals { "normal" } else { "coordinate" };
    T::apply(t, normals, x, y, z)?;
    check_finite(x, y, z, base).map_err(|i| {
        Error::new(
            ErrorKind::OutOfRange,
            format!("point {i}: transformed {what} overflows the {} type of the file", T::NAME),
        )
    })
}

/// [`apply_checked`] for a timed transform (f64 only: times and the neutral model are f64):
/// point `i` goes through the transform at `times[i]`. Point numbers in the transform's
/// errors are made file-wide (`base` added).
pub(crate) fn apply_checked_timed(
    t: &dyn ChunkTransform,
    normals: bool,
    base: u64,
    times: &[f64],
    x: &mut [f64],
    y: &mut [f64],
    z: &mut [f64],
) -> Result<()> {
    let what = if normals { "normal" } else { "coordinate" };
    check_finite(x, y, z, base).map_err(|i| {
        Error::new(ErrorKind::NonFinite, format!("point {i}: {what} is NaN or infinite"))
    })?;
    apply_timed_finite_input(t, normals, base, times, x, y, z)
}

/// [`apply_checked_timed`] for input already known to be finite.
pub(crate) fn apply_timed_finite_input(
    t: &dyn ChunkTransform,
    normals: bool,
    base: u64,
    times: &[f64],
    x: &mut [f64],
    y: &mut [f64],
    z: &mut [f64],
) -> Result<()> {
    let what = if normals { "normal" } else { "coordinate" };
    let r = if normals {
        t.apply_timed_normals_f64(times, x, y, z)
    } else {
        t.apply_timed_f64(times, x, y, z)
    };
    r.map_err(|e| renumber(e, base))?;
    check_finite(x, y, z, base).map_err(|i| {
        Error::new(
            ErrorKind::OutOfRange,
            format!("point {i}: transformed {what} overflows the f64 type of the file"),
        )
    })
}

/// An error about "point i" of a chunk, renumbered as point `base + i` of the file: the
/// seam sees chunks, the user sees the file.
pub(crate) fn renumber(e: Error, base: u64) -> Error {
    let Some(i) = e.index() else { return e };
    let prefix = format!("point {i}:");
    match e.message().strip_prefix(&prefix) {
        Some(rest) if base > 0 => {
            let at = base + i as u64;
            let n = Error::new(e.kind(), format!("point {at}:{rest}"));
            match usize::try_from(at) {
                Ok(at) => n.at_index(at),
                Err(_) => n,
            }
        }
        _ => e,
    }
}

fn check_finite<T: Coord>(x: &[T], y: &[T], z: &[T], base: u64) -> Result<(), u64> {
    // Branch-free passes; the search for the culprit only runs on failure.
    let ok = T::all_finite(x) & T::all_finite(y) & T::all_finite(z);
    if ok {
        return Ok(());
    }
    let i = (0..x.len()).find(|&i| !(x[i].is_finite() && y[i].is_finite() && z[i].is_finite()));
    Err(base + i.unwrap_or(0) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn affine_matches_hand_computation_and_normals_use_inverse_transpose() {
        // Scale x by 2, translate by (1, 2, 3).
        let m = [2.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 2.0, 0.0, 0.0, 1.0, 3.0];
        let t = AffineTransform::try_from_affine(m).unwrap();
        let (mut x, mut y, mut z) = (vec![1.0f64], vec![1.0], vec![1.0]);
        t.apply_f64(&mut x, &mut y, &mut z).unwrap();
        assert_eq!((x[0], y[0], z[0]), (3.0, 3.0, 4.0));
        // A normal (1,1,0)/√2 on the plane x = y becomes ∝ (1/2, 1, 0), unit length.
        let s = 0.5f64.sqrt();
        let (mut x, mut y, mut z) = (vec![s], vec![s], vec![0.0]);
        t.apply_normals_f64(&mut x, &mut y, &mut z).unwrap();
        let r = 1.0 / 1.25f64.sqrt();
        assert!((x[0] - 0.5 * r).abs() < 1e-15 && (y[0] - r).abs() < 1e-15 && z[0] == 0.0);
    }

    /// `all_finite` against `is_finite` at every position of short and long slices, with
    /// the edge values that are finite (±0, ±MAX, subnormals) beside those that are not.
    #[test]
    fn all_finite_agrees_with_is_finite() {
        fn check<T: Coord + std::fmt::Debug>(finite: &[T], bad: &[T]) {
            for n in (0..40).chain([1000, 1001]) {
                let base: Vec<T> = (0..n).map(|i| finite[i % finite.len()]).collect();
                assert!(T::all_finite(&base), "{base:?}");
                for at in 0..n {
                    for &b in bad {
                        let mut v = base.clone();
                        v[at] = b;
                        assert!(!T::all_finite(&v), "{b:?} at {at} of {n}");
                    }
                }
            }
        }
        let f32s = [0.0, -0.0, 1.5, -f32::MAX, f32::MAX, f32::MIN_POSITIVE, 1e-45, -3e-44];
        check(&f32s, &[f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -f32::NAN]);
        let f64s = [0.0, -0.0, 1.5, -f64::MAX, f64::MAX, f64::MIN_POSITIVE, 5e-324, -1e-320];
        check(&f64s, &[f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -f64::NAN]);
    }

    #[test]
    fn singular_and_non_finite_are_errors() {
        let mut m = AffineTransform::identity().to_affine_coeffs();
        m[10] = 0.0;
        assert_eq!(
            AffineTransform::try_from_affine(m).unwrap_err().kind(),
            ErrorKind::NotARotation
        );
        m[10] = f64::NAN;
        assert_eq!(AffineTransform::try_from_affine(m).unwrap_err().kind(), ErrorKind::NonFinite);
    }

    #[test]
    fn overflow_to_infinity_names_the_point() {
        let mut m = AffineTransform::identity().to_affine_coeffs();
        m[0] = 1e30;
        let t = AffineTransform::try_from_affine(m).unwrap();
        let (mut x, mut y, mut z) = (vec![1.0f32, 1e20], vec![0.0; 2], vec![0.0; 2]);
        let e = apply_checked(&t, false, 40, &mut x, &mut y, &mut z).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::OutOfRange);
        assert!(e.to_string().contains("point 41"), "{e}");
    }
}
