//! Two dimensions: the rotation of eq. (1) and homogeneous 3×3 transforms with rotation,
//! translation and scale (eq. 2), including composition.
//!
//! ```
//! use rotbatch::{Rotation2, Transform2};
//! use glam::{Vec2, Vec3};
//!
//! let r = Rotation2::from_angle(90_f32.to_radians());
//! assert!((r.transform_point2(Vec2::X) - Vec2::Y).length() < 1e-6);
//! let t = Transform2::from_rotation(r).then_translate(Vec2::new(5.0, 0.0));
//! // The homogeneous form of eq. (2) maps (x, y, 1) to (x′, y′, 1).
//! let h = t.to_mat3() * Vec3::new(1.0, 0.0, 1.0);
//! assert!((h - Vec3::new(5.0, 1.0, 1.0)).length() < 1e-6);
//! ```

use std::ops::Mul;

use glam::{Affine2, DAffine2, DMat2, DMat3, DVec2, DVec3, Mat2, Mat3, Vec2, Vec3};

use super::check_finite;
use crate::{Error, ErrorKind, Result};

macro_rules! plane_types {
    (
        $R2:ident, $Tr2:ident, $T:ident, $Aff2:ident, $Mat2:ident, $Mat3:ident, $Vec2:ident,
        $Vec3:ident, $tol:expr
    ) => {
        #[doc = concat!(
            "A rotation of the plane (", stringify!($T), "), eq. (1): ",
            "x′ = x·cos γ − y·sin γ, y′ = x·sin γ + y·cos γ. Counter-clockwise for positive γ."
        )]
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct $R2 {
            cos: $T,
            sin: $T,
        }

        impl $R2 {
            /// No rotation.
            pub const IDENTITY: Self = Self { cos: 1.0, sin: 0.0 };

            /// Rotation by `gamma` radians. A non-finite angle gives a non-finite rotation;
            /// use [`Self::try_from_angle`] for untrusted input.
            #[inline]
            pub fn from_angle(gamma: $T) -> Self {
                let (sin, cos) = gamma.sin_cos();
                Self { cos, sin }
            }

            /// Rotation by `gamma` radians, rejecting NaN and infinity.
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] for a NaN or infinite angle.
            pub fn try_from_angle(gamma: $T) -> Result<Self> {
                check_finite("2D rotation angle", &[gamma])?;
                Ok(Self::from_angle(gamma))
            }

            /// Rotation by `degrees`.
            #[inline]
            pub fn from_degrees(degrees: $T) -> Self {
                Self::from_angle(degrees.to_radians())
            }

            /// The angle in (−π, π].
            #[inline]
            pub fn angle(self) -> $T {
                let a = self.sin.atan2(self.cos);
                if a == -std::$T::consts::PI { std::$T::consts::PI } else { a }
            }

            /// The 2×2 matrix of eq. (1).
            #[inline]
            pub fn to_mat2(self) -> $Mat2 {
                $Mat2::from_cols($Vec2::new(self.cos, self.sin), $Vec2::new(-self.sin, self.cos))
            }

            /// The homogeneous 3×3 matrix of eq. (2).
            #[inline]
            pub fn to_mat3(self) -> $Mat3 {
                $Mat3::from_mat2(self.to_mat2())
            }

            /// The 2×2 matrix, row-major: [cos γ, −sin γ, sin γ, cos γ].
            #[inline]
            pub fn to_matrix_coeffs(self) -> [$T; 4] {
                [self.cos, -self.sin, self.sin, self.cos]
            }

            /// Rotates a point about the origin.
            #[inline]
            pub fn transform_point2(self, p: $Vec2) -> $Vec2 {
                $Vec2::new(p.x * self.cos - p.y * self.sin, p.x * self.sin + p.y * self.cos)
            }

            /// The opposite rotation.
            #[inline]
            #[must_use]
            pub fn inverse(self) -> Self {
                Self { cos: self.cos, sin: -self.sin }
            }
        }

        impl Default for $R2 {
            #[inline]
            fn default() -> Self {
                Self::IDENTITY
            }
        }

        /// `a * b`: rotate by `b`, then by `a` (the angles add).
        impl Mul for $R2 {
            type Output = Self;
            #[inline]
            fn mul(self, o: Self) -> Self {
                let cos = self.cos * o.cos - self.sin * o.sin;
                let sin = self.sin * o.cos + self.cos * o.sin;
                // Renormalize so long chains stay on the unit circle.
                let n = (cos * cos + sin * sin).sqrt();
                Self { cos: cos / n, sin: sin / n }
            }
        }

        #[doc = concat!(
            "An affine map of the plane (", stringify!($T), "): the homogeneous 3×3 of eq. (2) ",
            "with rotation, scale and translation composed into one 2×3 matrix. `a * b` applies ",
            "`b` first; `a.then(b)` applies `a` first."
        )]
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct $Tr2(pub(crate) $Aff2);

        impl $Tr2 {
            /// The map that leaves every point in place.
            pub const IDENTITY: Self = Self($Aff2::IDENTITY);

            #[doc = concat!(
                "How far the bottom row of a homogeneous 3×3 may be from (0, 0, 1) in [`",
                stringify!($Tr2), "::try_from_mat3`]: `", stringify!($tol), "` per entry."
            )]
            pub const BOTTOM_ROW_TOLERANCE: $T = $tol;

            /// A pure rotation (eq. 2).
            #[inline]
            pub fn from_rotation(r: $R2) -> Self {
                Self($Aff2::from_mat2(r.to_mat2()))
            }

            /// A pure translation.
            #[inline]
            pub fn from_translation(t: $Vec2) -> Self {
                Self($Aff2::from_translation(t))
            }

            /// A scale along x and y.
            #[inline]
            pub fn from_scale(s: $Vec2) -> Self {
                Self($Aff2::from_scale(s))
            }

            /// `self`, then `next`.
            #[inline]
            #[must_use]
            pub fn then(self, next: Self) -> Self {
                Self(next.0 * self.0)
            }

            /// `self`, then the rotation `r` about the origin.
            #[inline]
            #[must_use]
            pub fn then_rotate(self, r: $R2) -> Self {
                self.then(Self::from_rotation(r))
            }

            /// `self`, then a scale by `s` along x and y.
            #[inline]
            #[must_use]
            pub fn then_scale(self, s: $Vec2) -> Self {
                self.then(Self::from_scale(s))
            }

            /// `self`, then a uniform scale.
            #[inline]
            #[must_use]
            pub fn then_uniform_scale(self, s: $T) -> Self {
                self.then_scale($Vec2::splat(s))
            }

            /// `self`, then a translation by `t`.
            #[inline]
            #[must_use]
            pub fn then_translate(self, t: $Vec2) -> Self {
                self.then(Self::from_translation(t))
            }

            /// The same map about `pivot` instead of the origin.
            #[inline]
            #[must_use]
            pub fn about_pivot(self, pivot: $Vec2) -> Self {
                Self::from_translation(-pivot).then(self).then_translate(pivot)
            }

            /// From a homogeneous 3×3, whose bottom row must be (0, 0, 1) within
            /// [`Self::BOTTOM_ROW_TOLERANCE`].
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] for a NaN or infinite entry;
            /// [`ErrorKind::InvalidArgument`] when the bottom row is not (0, 0, 1).
            pub fn try_from_mat3(m: $Mat3) -> Result<Self> {
                check_finite("homogeneous 3×3 (column-major)", &m.to_cols_array())?;
                let row = m.row(2);
                if (row - $Vec3::Z).abs().max_element() > Self::BOTTOM_ROW_TOLERANCE {
                    return Err(Error::new(
                        ErrorKind::InvalidArgument,
                        format!(
                            "homogeneous 3×3 bottom row is ({}, {}, {}); a 2D affine transform \
                             needs (0, 0, 1) (tolerance {})",
                            row.x,
                            row.y,
                            row.z,
                            Self::BOTTOM_ROW_TOLERANCE
                        ),
                    ));
                }
                Ok(Self($Aff2::from_mat3(m)))
            }

            /// From a row-major 2×3 (the layout of [`Self::to_affine_coeffs`]).
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] for a NaN or infinite entry.
            pub fn try_from_rows23(m: [$T; 6]) -> Result<Self> {
                check_finite("2×3 affine matrix (row-major)", &m)?;
                let lin = $Mat2::from_cols($Vec2::new(m[0], m[3]), $Vec2::new(m[1], m[4]));
                Ok(Self($Aff2::from_mat2_translation(lin, $Vec2::new(m[2], m[5]))))
            }

            /// The 2×3 matrix, row-major: `x′ = m[0]x + m[1]y + m[2]`, `y′ = m[3]x + m[4]y + m[5]`.
            pub fn to_affine_coeffs(self) -> [$T; 6] {
                let m = self.0.matrix2;
                let t = self.0.translation;
                [m.x_axis.x, m.y_axis.x, t.x, m.x_axis.y, m.y_axis.y, t.y]
            }

            /// The homogeneous 3×3 of eq. (2) (bottom row 0, 0, 1).
            #[inline]
            pub fn to_mat3(self) -> $Mat3 {
                $Mat3::from(self.0)
            }

            /// Maps a point: M·p + t.
            #[inline]
            pub fn transform_point2(self, p: $Vec2) -> $Vec2 {
                self.0.transform_point2(p)
            }

            /// Maps a direction: M·v (no translation).
            #[inline]
            pub fn transform_vector2(self, v: $Vec2) -> $Vec2 {
                self.0.transform_vector2(v)
            }

            /// The inverse map.
            ///
            /// # Errors
            /// [`ErrorKind::InvalidArgument`] when the linear part is singular.
            pub fn inverse(self) -> Result<Self> {
                let m = self.0.matrix2;
                let det = m.determinant();
                let scale = m.abs().to_cols_array().iter().fold(0.0, |a: $T, v| a.max(*v));
                if !det.is_finite() || det.abs() <= $T::EPSILON * scale * scale {
                    return Err(Error::new(
                        ErrorKind::InvalidArgument,
                        format!("2D transform is singular (determinant {det}); it has no inverse"),
                    ));
                }
                Ok(Self(self.0.inverse()))
            }
        }

        impl Default for $Tr2 {
            #[inline]
            fn default() -> Self {
                Self::IDENTITY
            }
        }

        /// `a * b`: apply `b`, then `a` (eq. 2 matrices multiplied).
        impl Mul for $Tr2 {
            type Output = Self;
            #[inline]
            fn mul(self, rhs: Self) -> Self {
                Self(self.0 * rhs.0)
            }
        }
    };
}

plane_types!(Rotation2, Transform2, f32, Affine2, Mat2, Mat3, Vec2, Vec3, 1e-6);
plane_types!(DRotation2, DTransform2, f64, DAffine2, DMat2, DMat3, DVec2, DVec3, 1e-12);
