//! The per-point maps (matrix, affine, quaternion sandwich, planar affine, copy) and the
//! [`Kernel`] wrappers that pair a map with the arrays it runs over.
//!
//! Arithmetic order is part of the specification (the scalar tier is the reference and the
//! FMA tiers differ from it only by fusing): for the matrix row i,
//! `x'_i = m_i2·z + (m_i1·y + (m_i0·x [+ t_i]))`.

use super::drive::{Op2, Op3, map2, map2_in_place, map3, map3_aos_in_place, map3_in_place};
use super::simd::{Kernel, Simd};
use crate::Real;

/// A per-point map of 3D points, in plain coefficients, that can be prepared for any tier.
pub trait Map3<T: Real>: Copy + Send + Sync {
    /// The map with its coefficients splatted into vectors of tier `S`.
    type Op<S: Simd<T>>: Op3<T, S>;
    /// Splats the coefficients for tier `s`.
    fn prepare<S: Simd<T>>(self, s: S) -> Self::Op<S>;
    /// The plain coefficients, checked for finiteness before the map runs.
    fn coeffs(&self) -> &[T] {
        &[]
    }
}

/// A per-point map of planar points, in plain coefficients.
pub trait Map2<T: Real>: Copy + Send + Sync {
    /// The map prepared for tier `S`.
    type Op<S: Simd<T>>: Op2<T, S>;
    /// Splats the coefficients for tier `s`.
    fn prepare<S: Simd<T>>(self, s: S) -> Self::Op<S>;
    /// The plain coefficients, checked for finiteness before the map runs.
    fn coeffs(&self) -> &[T] {
        &[]
    }
}

/// 3×3 matrix, row-major `[T; 9]`: `p' = M p`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Matrix<T>(pub [T; 9]);

/// 3×4 affine, row-major `[T; 12]`: `p' = M p + t` with `t = (m[3], m[7], m[11])`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine<T>(pub [T; 12]);

/// Quaternion sandwich `q p q̄` for `q = [w, x, y, z]`, evaluated as
/// `p' = p + w·t + u × t` with `u = (x, y, z)` and `t = 2 u × p` (exact for unit `q`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuatSandwich<T>(pub [T; 4]);

impl<T: Real> Affine<T> {
    /// Rotation (or any linear map) `m` about the pivot `c`, folded into one affine map:
    /// `p' = M (p − c) + c = M p + (c − M c)`, so it costs one pass like any affine.
    pub fn about_pivot(m: &[T; 9], c: [T; 3]) -> Self {
        let t = |r: usize| c[r] - (m[3 * r] * c[0] + m[3 * r + 1] * c[1] + m[3 * r + 2] * c[2]);
        Affine([m[0], m[1], m[2], t(0), m[3], m[4], m[5], t(1), m[6], m[7], m[8], t(2)])
    }

    /// Linear map `m` followed by translation `t`.
    pub fn from_matrix_translation(m: &[T; 9], t: [T; 3]) -> Self {
        Affine([m[0], m[1], m[2], t[0], m[3], m[4], m[5], t[1], m[6], m[7], m[8], t[2]])
    }
}

impl<T: Real> Affine2<T> {
    /// Planar rotation by `angle` radians (counter-clockwise), eqs. (1)–(2) of the paper:
    /// `x' = x cos φ − y sin φ`, `y' = x sin φ + y cos φ`.
    pub fn rotation(angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        Affine2([c, -s, T::ZERO, s, c, T::ZERO])
    }
}

/// The identity: a plain copy, for the memory roof measured on the same arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Identity;

/// Rewrites every coordinate with itself (`v·1 + (−0)`, a bit-exact identity the compiler
/// cannot see through): the in-place memory roof, one load and one store per coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Touch;

/// [`Touch`] prepared for a tier.
#[derive(Clone, Copy)]
pub struct TouchOp<V>([V; 2]);

impl<T: Real> Map3<T> for Touch {
    type Op<S: Simd<T>> = TouchOp<S::V>;
    #[inline(always)]
    fn prepare<S: Simd<T>>(self, s: S) -> TouchOp<S::V> {
        // Opaque 1 and −0: an in-place identity would otherwise be deleted outright.
        let one = std::hint::black_box(T::ONE);
        let neg_zero = std::hint::black_box(-T::ZERO);
        TouchOp([s.splat(one), s.splat(neg_zero)])
    }
}

impl<T: Real, S: Simd<T>> Op3<T, S> for TouchOp<S::V> {
    #[inline(always)]
    fn apply(&self, s: S, x: S::V, y: S::V, z: S::V) -> (S::V, S::V, S::V) {
        let [one, nz] = self.0;
        (s.mul_add(x, one, nz), s.mul_add(y, one, nz), s.mul_add(z, one, nz))
    }
}

/// Planar affine, row-major `[T; 6]`: `x' = m0 x + m1 y + m2`, `y' = m3 x + m4 y + m5`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine2<T>(pub [T; 6]);

/// [`Matrix`] prepared for a tier.
#[derive(Clone, Copy)]
pub struct MatrixOp<V>([V; 9]);
/// [`Affine`] prepared for a tier.
#[derive(Clone, Copy)]
pub struct AffineOp<V>([V; 12]);
/// [`QuatSandwich`] prepared for a tier: `[w, 2x, 2y, 2z, x, y, z]`.
#[derive(Clone, Copy)]
pub struct QuatOp<V>([V; 7]);
/// [`Affine2`] prepared for a tier.
#[derive(Clone, Copy)]
pub struct Affine2Op<V>([V; 6]);

#[inline(always)]
fn splat_all<T: Real, S: Simd<T>, const N: usize>(s: S, c: [T; N]) -> [S::V; N] {
    c.map(|v| s.splat(v))
}

impl<T: Real> Map3<T> for Matrix<T> {
    fn coeffs(&self) -> &[T] {
        &self.0
    }
    type Op<S: Simd<T>> = MatrixOp<S::V>;
    #[inline(always)]
    fn prepare<S: Simd<T>>(self, s: S) -> MatrixOp<S::V> {
        MatrixOp(splat_all(s, self.0))
    }
}

impl<T: Real, S: Simd<T>> Op3<T, S> for MatrixOp<S::V> {
    #[inline(always)]
    fn apply(&self, s: S, x: S::V, y: S::V, z: S::V) -> (S::V, S::V, S::V) {
        let m = &self.0;
        let row = |a, b, c| s.mul_add(c, z, s.mul_add(b, y, s.mul(a, x)));
        (row(m[0], m[1], m[2]), row(m[3], m[4], m[5]), row(m[6], m[7], m[8]))
    }
}

impl<T: Real> Map3<T> for Affine<T> {
    fn coeffs(&self) -> &[T] {
        &self.0
    }
    type Op<S: Simd<T>> = AffineOp<S::V>;
    #[inline(always)]
    fn prepare<S: Simd<T>>(self, s: S) -> AffineOp<S::V> {
        AffineOp(splat_all(s, self.0))
    }
}

impl<T: Real, S: Simd<T>> Op3<T, S> for AffineOp<S::V> {
    #[inline(always)]
    fn apply(&self, s: S, x: S::V, y: S::V, z: S::V) -> (S::V, S::V, S::V) {
        let m = &self.0;
        let row = |a, b, c, t| s.mul_add(c, z, s.mul_add(b, y, s.mul_add(a, x, t)));
        (row(m[0], m[1], m[2], m[3]), row(m[4], m[5], m[6], m[7]), row(m[8], m[9], m[10], m[11]))
    }
}

impl<T: Real> Map3<T> for QuatSandwich<T> {
    fn coeffs(&self) -> &[T] {
        &self.0
    }
    type Op<S: Simd<T>> = QuatOp<S::V>;
    #[inline(always)]
    fn prepare<S: Simd<T>>(self, s: S) -> QuatOp<S::V> {
        let [w, x, y, z] = self.0;
        // Doubling is exact, so folding the 2 of t = 2 u × p into u costs no accuracy.
        let two = T::TWO;
        QuatOp(splat_all(s, [w, two * x, two * y, two * z, x, y, z]))
    }
}

impl<T: Real, S: Simd<T>> Op3<T, S> for QuatOp<S::V> {
    #[inline(always)]
    fn apply(&self, s: S, x: S::V, y: S::V, z: S::V) -> (S::V, S::V, S::V) {
        let [w, u2x, u2y, u2z, ux, uy, uz] = self.0;
        // t = 2 u × p
        let tx = s.neg_mul_add(u2z, y, s.mul(u2y, z));
        let ty = s.neg_mul_add(u2x, z, s.mul(u2z, x));
        let tz = s.neg_mul_add(u2y, x, s.mul(u2x, y));
        // p' = p + w t + u × t
        let ox = s.neg_mul_add(uz, ty, s.mul_add(uy, tz, s.mul_add(w, tx, x)));
        let oy = s.neg_mul_add(ux, tz, s.mul_add(uz, tx, s.mul_add(w, ty, y)));
        let oz = s.neg_mul_add(uy, tx, s.mul_add(ux, ty, s.mul_add(w, tz, z)));
        (ox, oy, oz)
    }
}

impl<T: Real> Map3<T> for Identity {
    type Op<S: Simd<T>> = Identity;
    #[inline(always)]
    fn prepare<S: Simd<T>>(self, _: S) -> Identity {
        Identity
    }
}

impl<T: Real, S: Simd<T>> Op3<T, S> for Identity {
    #[inline(always)]
    fn apply(&self, _: S, x: S::V, y: S::V, z: S::V) -> (S::V, S::V, S::V) {
        (x, y, z)
    }
}

impl<T: Real> Map2<T> for Affine2<T> {
    fn coeffs(&self) -> &[T] {
        &self.0
    }
    type Op<S: Simd<T>> = Affine2Op<S::V>;
    #[inline(always)]
    fn prepare<S: Simd<T>>(self, s: S) -> Affine2Op<S::V> {
        Affine2Op(splat_all(s, self.0))
    }
}

impl<T: Real, S: Simd<T>> Op2<T, S> for Affine2Op<S::V> {
    #[inline(always)]
    fn apply(&self, s: S, x: S::V, y: S::V) -> (S::V, S::V) {
        let m = &self.0;
        (s.mul_add(m[1], y, s.mul_add(m[0], x, m[2])), s.mul_add(m[4], y, s.mul_add(m[3], x, m[5])))
    }
}

/// Kernel: `map` over (x, y, z) in place.
pub struct InPlace3<'a, T, M> {
    /// The map.
    pub map: M,
    /// The coordinate arrays (equal lengths).
    pub xyz: [&'a mut [T]; 3],
}

impl<T: Real, M: Map3<T>> Kernel<T> for InPlace3<'_, T, M> {
    type Output = ();
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) {
        let op = self.map.prepare(s);
        let [x, y, z] = self.xyz;
        map3_in_place(s, &op, x, y, z);
    }
}

/// Kernel: `map` from `src` into `dst`, optionally with streaming stores.
pub struct OutOfPlace3<'a, T, M> {
    /// The map.
    pub map: M,
    /// Source arrays.
    pub src: [&'a [T]; 3],
    /// Destination arrays (same length as `src`).
    pub dst: [&'a mut [T]; 3],
    /// Use streaming (non-temporal) stores.
    pub stream: bool,
}

impl<T: Real, M: Map3<T>> Kernel<T> for OutOfPlace3<'_, T, M> {
    type Output = ();
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) {
        let op = self.map.prepare(s);
        map3(s, &op, self.src, self.dst, self.stream);
    }
}

/// Kernel: `map` over interleaved points in place.
pub struct AosInPlace3<'a, T, M> {
    /// The map.
    pub map: M,
    /// The points.
    pub pts: &'a mut [[T; 3]],
}

impl<T: Real, M: Map3<T>> Kernel<T> for AosInPlace3<'_, T, M> {
    type Output = ();
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) {
        let op = self.map.prepare(s);
        map3_aos_in_place(s, &op, self.pts);
    }
}

/// Kernel: planar `map` over (x, y) in place.
pub struct InPlace2<'a, T, M> {
    /// The map.
    pub map: M,
    /// The coordinate arrays (equal lengths).
    pub xy: [&'a mut [T]; 2],
}

impl<T: Real, M: Map2<T>> Kernel<T> for InPlace2<'_, T, M> {
    type Output = ();
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) {
        let op = self.map.prepare(s);
        let [x, y] = self.xy;
        map2_in_place(s, &op, x, y);
    }
}

/// Kernel: planar `map` from `src` into `dst`.
pub struct OutOfPlace2<'a, T, M> {
    /// The map.
    pub map: M,
    /// Source arrays.
    pub src: [&'a [T]; 2],
    /// Destination arrays.
    pub dst: [&'a mut [T]; 2],
}

impl<T: Real, M: Map2<T>> Kernel<T> for OutOfPlace2<'_, T, M> {
    type Output = ();
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) {
        let op = self.map.prepare(s);
        map2(s, &op, self.src, self.dst);
    }
}
