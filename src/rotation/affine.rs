//! Affine transforms in three dimensions: rotation, scale and translation composed into one
//! 3×4 matrix (the upper rows of the paper's homogeneous 4×4 form, eqs. 3–7) before any
//! point is touched.
//!
//! ```
//! use rotbatch::{Rotation, Transform};
//! use glam::Vec3;
//!
//! let r = Rotation::from_rotation_z(90_f32.to_radians());
//! // Scale by 2, then turn, then move: one 3×4 matrix.
//! let t = Transform::IDENTITY.then_uniform_scale(2.0).then_rotate(r).then_translate(Vec3::new(1.0, 0.0, 0.0));
//! let p = t.transform_point3(Vec3::X);
//! assert!((p - Vec3::new(1.0, 2.0, 0.0)).length() < 1e-6);
//! // Turning about a pivot other than the origin.
//! let about = r.about_pivot(Vec3::new(1.0, 1.0, 0.0));
//! assert!((about.transform_point3(Vec3::new(2.0, 1.0, 0.0)) - Vec3::new(1.0, 2.0, 0.0)).length() < 1e-6);
//! let m: [f32; 12] = t.to_affine_coeffs(); // row-major 3×4 for the kernels
//! assert!((m[3] - 1.0).abs() < 1e-6);
//! ```

use std::ops::Mul;

use glam::{Affine3A, DAffine3, DMat3, DMat4, DVec3, DVec4, Mat3, Mat4, Vec3, Vec4};

use super::{DRotation, Rotation, check_finite};
use crate::{Error, ErrorKind, Result};

macro_rules! transform_type {
    (
        $Tr:ident, $T:ident, $Aff:ident, $Mat3:ident, $Mat4:ident, $Vec3:ident, $Vec4:ident,
        $Rot:ident, $tol:expr
    ) => {
        #[doc = concat!(
            "An affine map p ↦ M·p + t in three dimensions (", stringify!($T), "): rotation, ",
            "scale (uniform or per axis) and translation, held as one 3×4 matrix.\n\n",
            "Build a chain with the `then_*` methods, which compose immediately, so a chain of ",
            "any length costs one matrix–vector product per point. `a * b` applies `b` first; ",
            "`a.then(b)` applies `a` first."
        )]
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct $Tr(pub(crate) $Aff);

        impl $Tr {
            /// The map that leaves every point in place.
            pub const IDENTITY: Self = Self($Aff::IDENTITY);

            #[doc = concat!(
                "How far the bottom row of a 4×4 may be from (0, 0, 0, 1) in [`", stringify!($Tr),
                "::try_from_mat4`]: `", stringify!($tol), "` per entry."
            )]
            pub const BOTTOM_ROW_TOLERANCE: $T = $tol;

            /// A pure rotation.
            #[inline]
            pub fn from_rotation(r: $Rot) -> Self {
                Self($Aff::from_quat(r.0))
            }

            /// A pure translation.
            #[inline]
            pub fn from_translation(t: $Vec3) -> Self {
                Self($Aff::from_translation(t))
            }

            /// A scale along x, y and z (negative factors mirror).
            #[inline]
            pub fn from_scale(s: $Vec3) -> Self {
                Self($Aff::from_scale(s))
            }

            /// Scale first, then rotate, then translate: p ↦ R·(s ⊙ p) + t.
            #[inline]
            pub fn from_scale_rotation_translation(s: $Vec3, r: $Rot, t: $Vec3) -> Self {
                Self($Aff::from_scale_rotation_translation(s, r.0, t))
            }

            /// From the linear part (any 3×3) and the translation.
            #[inline]
            pub fn from_mat3_translation(m: $Mat3, t: $Vec3) -> Self {
                Self($Aff::from_mat3_translation(m, t))
            }

            /// `self`, then `next`.
            #[inline]
            #[must_use]
            pub fn then(self, next: Self) -> Self {
                Self(next.0 * self.0)
            }

            /// `self`, then the rotation `r` (about the origin).
            #[inline]
            #[must_use]
            pub fn then_rotate(self, r: $Rot) -> Self {
                self.then(Self::from_rotation(r))
            }

            /// `self`, then a scale by `s` along x, y, z (about the origin).
            #[inline]
            #[must_use]
            pub fn then_scale(self, s: $Vec3) -> Self {
                self.then(Self::from_scale(s))
            }

            /// `self`, then a uniform scale by `s` (about the origin).
            #[inline]
            #[must_use]
            pub fn then_uniform_scale(self, s: $T) -> Self {
                self.then_scale($Vec3::splat(s))
            }

            /// `self`, then a translation by `t`.
            #[inline]
            #[must_use]
            pub fn then_translate(self, t: $Vec3) -> Self {
                self.then(Self::from_translation(t))
            }

            /// The same map performed about `pivot` instead of the origin:
            /// p ↦ pivot + A·(p − pivot), where A is `self`.
            #[inline]
            #[must_use]
            pub fn about_pivot(self, pivot: $Vec3) -> Self {
                Self::from_translation(-pivot).then(self).then_translate(pivot)
            }

            /// From a homogeneous 4×4 matrix, whose bottom row must be (0, 0, 0, 1) within
            /// [`Self::BOTTOM_ROW_TOLERANCE`].
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] for a NaN or infinite entry;
            /// [`ErrorKind::NotARotation`] when the bottom row is not (0, 0, 0, 1) (a
            /// projective matrix is not affine).
            pub fn try_from_mat4(m: $Mat4) -> Result<Self> {
                check_finite("4×4 matrix (column-major)", &m.to_cols_array())?;
                let row = m.row(3);
                let want = $Vec4::new(0.0, 0.0, 0.0, 1.0);
                if (row - want).abs().max_element() > Self::BOTTOM_ROW_TOLERANCE {
                    return Err(Error::new(
                        ErrorKind::NotARotation,
                        format!(
                            "4×4 matrix bottom row is ({}, {}, {}, {}); an affine transform needs \
                             (0, 0, 0, 1) (tolerance {})",
                            row.x,
                            row.y,
                            row.z,
                            row.w,
                            Self::BOTTOM_ROW_TOLERANCE
                        ),
                    ));
                }
                Ok(Self($Aff::from_mat4(m)))
            }

            /// From a row-major 3×4 (the layout of [`Self::to_affine_coeffs`]).
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] for a NaN or infinite entry.
            pub fn try_from_rows34(m: [$T; 12]) -> Result<Self> {
                check_finite("3×4 affine matrix (row-major)", &m)?;
                let lin = $Mat3::from_cols(
                    $Vec3::new(m[0], m[4], m[8]),
                    $Vec3::new(m[1], m[5], m[9]),
                    $Vec3::new(m[2], m[6], m[10]),
                );
                Ok(Self::from_mat3_translation(lin, $Vec3::new(m[3], m[7], m[11])))
            }

            /// The 3×4 matrix, row-major: `x′ = m[0]x + m[1]y + m[2]z + m[3]`,
            /// `y′ = m[4]x + m[5]y + m[6]z + m[7]`, `z′ = m[8]x + m[9]y + m[10]z + m[11]`.
            /// This is what the affine kernels consume.
            pub fn to_affine_coeffs(self) -> [$T; 12] {
                let m = self.matrix3();
                let t = self.translation();
                let (r0, r1, r2) = (m.row(0), m.row(1), m.row(2));
                [r0.x, r0.y, r0.z, t.x, r1.x, r1.y, r1.z, t.y, r2.x, r2.y, r2.z, t.z]
            }

            /// The homogeneous 4×4 matrix (bottom row 0, 0, 0, 1).
            #[inline]
            pub fn to_mat4(self) -> $Mat4 {
                $Mat4::from(self.0)
            }

            /// The linear part M.
            #[inline]
            pub fn matrix3(self) -> $Mat3 {
                $Mat3::from(self.0.matrix3)
            }

            /// The translation t.
            #[inline]
            pub fn translation(self) -> $Vec3 {
                $Vec3::from(self.0.translation)
            }

            /// Maps a point: M·p + t.
            #[inline]
            pub fn transform_point3(self, p: $Vec3) -> $Vec3 {
                self.0.transform_point3(p)
            }

            /// Maps a direction: M·v (no translation).
            #[inline]
            pub fn transform_vector3(self, v: $Vec3) -> $Vec3 {
                self.0.transform_vector3(v)
            }

            /// True when every entry is finite.
            #[inline]
            pub fn is_finite(self) -> bool {
                self.0.is_finite()
            }

            /// The inverse map.
            ///
            /// # Errors
            /// [`ErrorKind::InvalidArgument`] when the linear part is singular (a zero scale,
            /// for instance) or the inverse is not finite.
            pub fn inverse(self) -> Result<Self> {
                let m = self.matrix3();
                let det = m.determinant();
                let scale = m.abs().to_cols_array().iter().fold(0.0, |a: $T, v| a.max(*v));
                if !det.is_finite() || det.abs() <= $T::EPSILON * scale * scale * scale {
                    return Err(Error::new(
                        ErrorKind::InvalidArgument,
                        format!("transform is singular (determinant {det}); it has no inverse"),
                    ));
                }
                let inv = self.0.inverse();
                if !inv.is_finite() {
                    return Err(Error::new(
                        ErrorKind::InvalidArgument,
                        "transform inverse is not finite",
                    ));
                }
                Ok(Self(inv))
            }
        }

        impl Default for $Tr {
            #[inline]
            fn default() -> Self {
                Self::IDENTITY
            }
        }

        /// `a * b`: apply `b`, then `a`.
        impl Mul for $Tr {
            type Output = Self;
            #[inline]
            fn mul(self, rhs: Self) -> Self {
                Self(self.0 * rhs.0)
            }
        }

        impl From<$Rot> for $Tr {
            #[inline]
            fn from(r: $Rot) -> Self {
                Self::from_rotation(r)
            }
        }

        impl $Rot {
            /// This rotation performed about `pivot` instead of the origin, as a transform:
            /// p ↦ pivot + R·(p − pivot).
            #[inline]
            pub fn about_pivot(self, pivot: $Vec3) -> $Tr {
                $Tr::from_rotation(self).about_pivot(pivot)
            }
        }
    };
}

transform_type!(Transform, f32, Affine3A, Mat3, Mat4, Vec3, Vec4, Rotation, 1e-6);
transform_type!(DTransform, f64, DAffine3, DMat3, DMat4, DVec3, DVec4, DRotation, 1e-12);

impl Transform {
    /// The same transform in f64.
    #[inline]
    pub fn as_dtransform(self) -> DTransform {
        DTransform(self.0.as_daffine3())
    }
}

impl DTransform {
    /// The same transform in f32 (rounded).
    #[inline]
    pub fn as_transform(self) -> Transform {
        Transform(self.0.as_affine3a())
    }
}
