//! Modified Rodrigues parameters and fractional powers of a rotation (f64).
//!
//! MRPs are p = v/(1 + w) for the unit quaternion (v, w): three numbers with no constraint,
//! singular only at a full turn. q and −q give two MRP sets whose norms multiply to 1; the
//! one returned here has |p| ≤ 1 (w ≥ 0), as scipy's `as_mrp` does.
//!
//! ```
//! use rotbatch::DRotation;
//! use glam::DVec3;
//! let r = DRotation::from_rotation_z(std::f64::consts::FRAC_PI_2);
//! let p = r.to_mrp();
//! assert!((p - DVec3::new(0.0, 0.0, (std::f64::consts::PI / 8.0).tan())).length() < 1e-15);
//! assert!(DRotation::try_from_mrp(p)?.angle_to(r) < 1e-15);
//! // Half of a quarter turn, twice, is the quarter turn.
//! let h = r.powf(0.5);
//! assert!((h * h).angle_to(r) < 1e-15 && (h.angle() - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
//! # Ok::<(), rotbatch::Error>(())
//! ```

use glam::DVec3;

use super::{DRotation, check_finite};
use crate::{Error, ErrorKind, Result};

impl DRotation {
    /// The modified Rodrigues parameters p = v/(1 + w), of the quaternion sign with w ≥ 0
    /// (so |p| = tan(θ/4) ≤ 1).
    pub fn to_mrp(self) -> DVec3 {
        let q = self.to_quat();
        // w < 0 picks −q; at exactly w = 0 (a half turn) both signs give |p| = 1 and q is kept.
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        DVec3::new(q.x, q.y, q.z) * (s / (1.0 + s * q.w))
    }

    /// From modified Rodrigues parameters: q = ((1 − |p|²), 2p) / (1 + |p|²). Any finite p
    /// is a rotation (|p| > 1 is the same rotation as the shadow set −p/|p|²).
    ///
    /// # Errors
    /// [`ErrorKind::NonFinite`] when a component is NaN or infinite, or |p|² overflows.
    pub fn try_from_mrp(p: DVec3) -> Result<Self> {
        check_finite("modified Rodrigues parameters", &p.to_array())?;
        let s = p.length_squared();
        if !s.is_finite() {
            return Err(Error::new(
                ErrorKind::NonFinite,
                format!("modified Rodrigues parameters {p} are too long: |p|² overflows"),
            ));
        }
        // Normalizing by the library's constructor divides by 1 + |p|² in effect.
        Self::try_from_wxyz(1.0 - s, 2.0 * p.x, 2.0 * p.y, 2.0 * p.z)
    }

    /// The rotation about the same axis by `n` times the angle (the shorter way round,
    /// angle in [0, π]): `powf(0.5)` is the half-way rotation, `powf(-1.0)` the inverse,
    /// `powf(0.0)` the identity. A NaN or infinite `n` describes no rotation; it gives the
    /// identity rather than a NaN quaternion (callers that must refuse it check `n`).
    #[must_use]
    pub fn powf(self, n: f64) -> Self {
        if n == 0.0 || !n.is_finite() {
            return Self::IDENTITY;
        }
        if n == 1.0 {
            return self;
        }
        if n == -1.0 {
            return self.inverse();
        }
        let v = self.to_rotation_vector() * n;
        // A finite rotation vector (angle ≤ π times a finite n) is always accepted.
        Self::try_from_rotation_vector(v).unwrap_or(Self::IDENTITY)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mrp_round_trips_and_picks_the_short_set() {
        for (axis, angle) in [
            (DVec3::X, 0.3),
            (DVec3::new(1.0, -2.0, 0.5).normalize(), 2.9),
            (DVec3::Z, -3.1),
            (DVec3::Y, 0.0),
        ] {
            let r = DRotation::try_from_axis_angle(axis, angle).unwrap();
            let p = r.to_mrp();
            assert!(p.length() <= 1.0 + 1e-15);
            assert!((p.length() - (angle.abs() / 4.0).tan()).abs() < 1e-12);
            assert!(DRotation::try_from_mrp(p).unwrap().angle_to(r) < 1e-12);
            // The shadow set is the same rotation.
            if p.length() > 0.0 {
                let shadow = -p / p.length_squared();
                assert!(DRotation::try_from_mrp(shadow).unwrap().angle_to(r) < 1e-12);
            }
        }
        assert!(DRotation::try_from_mrp(DVec3::new(f64::NAN, 0.0, 0.0)).is_err());
        assert!(DRotation::try_from_mrp(DVec3::splat(1e200)).is_err());
    }

    #[test]
    fn powers_scale_the_angle_about_the_axis() {
        let r = DRotation::try_from_axis_angle(DVec3::new(0.0, 3.0, 4.0) / 5.0, 1.2).unwrap();
        assert!((r.powf(2.5).angle() - 3.0).abs() < 1e-12);
        assert!(r.powf(-1.0).angle_to(r.inverse()) < 1e-15);
        assert_eq!(r.powf(0.0), DRotation::IDENTITY);
        let third = r.powf(1.0 / 3.0);
        assert!((third * third * third).angle_to(r) < 1e-12);
        // The axis is kept.
        let (axis, _) = r.powf(0.25).to_axis_angle();
        assert!((axis - DVec3::new(0.0, 0.6, 0.8)).length() < 1e-12);
    }
}
