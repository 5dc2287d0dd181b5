//! Axis–angle (eq. 18) and rotation-vector forms, both ways.

use glam::{DVec3, Vec3};

use super::{DRotation, Rotation, check_finite};
use crate::{Error, ErrorKind, Result};

macro_rules! axis_angle_impl {
    ($Rot:ident, $T:ident, $Vec3:ident) => {
        impl $Rot {
            /// Rotation by `angle` (radians, right-hand rule) about `axis`:
            /// q = cos(θ/2) + n·sin(θ/2) with n = axis/|axis| (eq. 18 with θ/2 for the paper's
            /// θ, since the operator turns by twice the quaternion's angle, eq. 19).
            /// The axis need not be unit length.
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] for a NaN or infinite axis component or angle;
            /// [`ErrorKind::InvalidArgument`] for a zero axis.
            pub fn try_from_axis_angle(axis: $Vec3, angle: $T) -> Result<Self> {
                check_finite("rotation axis", &axis.to_array())?;
                check_finite("rotation angle", &[angle])?;
                // Scale before normalizing so that tiny or huge axes do not under/overflow.
                let m = axis.abs().max_element();
                if m == 0.0 {
                    return Err(Error::new(
                        ErrorKind::InvalidArgument,
                        "rotation axis is the zero vector; it has no direction",
                    ));
                }
                let n = (axis / m).normalize();
                let (s, c) = (angle * 0.5).sin_cos();
                Ok(Self::from_unit_array([c, n.x * s, n.y * s, n.z * s]))
            }

            /// [`Self::try_from_axis_angle`] with the angle in degrees.
            ///
            /// # Errors
            /// As [`Self::try_from_axis_angle`].
            pub fn try_from_axis_angle_degrees(axis: $Vec3, degrees: $T) -> Result<Self> {
                Self::try_from_axis_angle(axis, degrees.to_radians())
            }

            /// The unit axis and the angle in [0, π]. For the identity the angle is 0 and the
            /// axis is x by convention.
            pub fn to_axis_angle(self) -> ($Vec3, $T) {
                let c = self.canonical().0;
                let v = $Vec3::new(c.x, c.y, c.z);
                let s = v.length();
                if s == 0.0 {
                    return ($Vec3::X, 0.0);
                }
                (v / s, 2.0 * s.atan2(c.w))
            }

            /// From a rotation vector: direction = axis, length = angle in radians. The zero
            /// vector is the identity.
            ///
            /// # Errors
            /// [`ErrorKind::NonFinite`] for a NaN or infinite component.
            pub fn try_from_rotation_vector(v: $Vec3) -> Result<Self> {
                check_finite("rotation vector", &v.to_array())?;
                let angle = v.length();
                if !angle.is_finite() {
                    return Err(Error::new(
                        ErrorKind::NonFinite,
                        format!("rotation vector {v} is too long: its length overflows"),
                    ));
                }
                let half = angle * 0.5;
                // sin(θ/2)/θ → 1/2 − θ²/48 as θ → 0; the series avoids 0/0 near the identity.
                let k = if angle < 1e-4 { 0.5 - angle * angle / 48.0 } else { half.sin() / angle };
                let q = [half.cos(), v.x * k, v.y * k, v.z * k];
                // Normalize: cos and the series are each rounded.
                let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
                Ok(Self::from_unit_array(q.map(|c| c / n)))
            }

            /// The rotation vector: unit axis times the angle, length in [0, π].
            pub fn to_rotation_vector(self) -> $Vec3 {
                let c = self.canonical().0;
                let v = $Vec3::new(c.x, c.y, c.z);
                let s = v.length();
                if s == 0.0 {
                    return $Vec3::ZERO;
                }
                let angle = 2.0 * s.atan2(c.w);
                v * (angle / s)
            }
        }
    };
}

axis_angle_impl!(Rotation, f32, Vec3);
axis_angle_impl!(DRotation, f64, DVec3);
