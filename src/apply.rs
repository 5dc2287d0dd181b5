//! The user-facing way to move points: a rotation or transform value in, the fastest kernel
//! out.
//!
//! One rotation applied to many points runs the 3×3 matrix kernel: the quaternion is
//! converted once (eq. 26), because the sandwich product costs 1.4–1.5× the matrix kernel
//! per point in cache and the same from ~100k points on, where memory bounds both. The
//! sandwich kernel stays available as [`Engine::quat`] for comparison and per-point work.
//!
//! ```
//! use rotbatch::{PointCloud, Rotation, Transform};
//! use glam::Vec3;
//!
//! let mut cloud = PointCloud::<f32>::from_aos(&[[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]]);
//! let quarter_turn = Rotation::from_rotation_z(std::f32::consts::FRAC_PI_2);
//! cloud.rotate(&quarter_turn)?;
//! let p = cloud.get(0).unwrap();
//! assert!((p[0] - 0.0).abs() < 1e-6 && (p[1] - 1.0).abs() < 1e-6);
//!
//! // A chain of steps composes into one 3×4 matrix first: one pass over the points.
//! let t = Transform::from_rotation(quarter_turn.inverse()).then_translate(Vec3::new(0.0, 0.0, 5.0));
//! cloud.transform(&t)?;
//! let p = cloud.get(0).unwrap();
//! assert!((p[0] - 1.0).abs() < 1e-6 && (p[2] - 5.0).abs() < 1e-6);
//! # Ok::<(), rotbatch::Error>(())
//! ```

use crate::dispatch::{Engine, SimdReal};
use crate::points::{AosPoints, PointCloud, SoaMut, SoaRef};
use crate::{DRotation, DTransform, Result, Rotation, Transform};

/// A linear map of 3D points that lowers to a row-major 3×3 matrix in precision `T`:
/// the rotation types of this crate and glam's `Quat`/`Mat3` (and f64 twins).
pub trait ToMatrix3<T> {
    /// The row-major coefficients: `x' = m[0]x + m[1]y + m[2]z`, and so on.
    fn to_matrix3(&self) -> [T; 9];
}

/// An affine map of 3D points that lowers to a row-major 3×4 matrix in precision `T`.
/// Every [`ToMatrix3`] type is one (with zero translation).
pub trait ToAffine3<T> {
    /// The row-major coefficients: `x' = m[0]x + m[1]y + m[2]z + m[3]`, and so on.
    fn to_affine3(&self) -> [T; 12];
}

fn linear_to_affine<T: Copy + Default>(m: [T; 9]) -> [T; 12] {
    let z = T::default();
    [m[0], m[1], m[2], z, m[3], m[4], m[5], z, m[6], m[7], m[8], z]
}

macro_rules! lowering {
    ($t:ty, $rot:ty, $tr:ty, $quat:ty, $mat3:ty) => {
        impl ToMatrix3<$t> for $rot {
            fn to_matrix3(&self) -> [$t; 9] {
                self.to_matrix_coeffs()
            }
        }
        impl ToMatrix3<$t> for $quat {
            fn to_matrix3(&self) -> [$t; 9] {
                <$mat3>::from_quat(*self).transpose().to_cols_array()
            }
        }
        impl ToMatrix3<$t> for $mat3 {
            fn to_matrix3(&self) -> [$t; 9] {
                // glam stores columns; the transpose's columns are our rows.
                self.transpose().to_cols_array()
            }
        }
        impl ToAffine3<$t> for $rot {
            fn to_affine3(&self) -> [$t; 12] {
                linear_to_affine(self.to_matrix3())
            }
        }
        impl ToAffine3<$t> for $quat {
            fn to_affine3(&self) -> [$t; 12] {
                linear_to_affine(self.to_matrix3())
            }
        }
        impl ToAffine3<$t> for $mat3 {
            fn to_affine3(&self) -> [$t; 12] {
                linear_to_affine(self.to_matrix3())
            }
        }
        impl ToAffine3<$t> for $tr {
            fn to_affine3(&self) -> [$t; 12] {
                self.to_affine_coeffs()
            }
        }
    };
}
lowering!(f32, Rotation, Transform, glam::Quat, glam::Mat3);
lowering!(f64, DRotation, DTransform, glam::DQuat, glam::DMat3);

impl Engine {
    /// Rotates every point in place by `r`, on one thread (matrix kernel).
    pub fn rotate<'a, T: SimdReal>(
        &self,
        r: &impl ToMatrix3<T>,
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        self.matrix_in_place(&r.to_matrix3(), pts)
    }

    /// [`Engine::rotate`] across the current rayon pool (split above the parallel threshold).
    pub fn par_rotate<'a, T: SimdReal>(
        &self,
        r: &impl ToMatrix3<T>,
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        self.par_matrix_in_place(&r.to_matrix3(), pts)
    }

    /// `dst = r · src`, across the current rayon pool.
    pub fn par_rotate_into<'a, 'b, T: SimdReal>(
        &self,
        r: &impl ToMatrix3<T>,
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        self.par_matrix(&r.to_matrix3(), src, dst)
    }

    /// Applies the affine `t` to every point in place, on one thread (one fused pass).
    pub fn transform<'a, T: SimdReal>(
        &self,
        t: &impl ToAffine3<T>,
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        self.affine_in_place(&t.to_affine3(), pts)
    }

    /// [`Engine::transform`] across the current rayon pool.
    pub fn par_transform<'a, T: SimdReal>(
        &self,
        t: &impl ToAffine3<T>,
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        self.par_affine_in_place(&t.to_affine3(), pts)
    }

    /// `dst = t(src)`, across the current rayon pool.
    pub fn par_transform_into<'a, 'b, T: SimdReal>(
        &self,
        t: &impl ToAffine3<T>,
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        self.par_affine(&t.to_affine3(), src, dst)
    }

    /// Rotates interleaved points (`[[T; 3]]`, glam `Vec3`/`DVec3` slices) in place,
    /// across the current rayon pool.
    pub fn par_rotate_aos<T: SimdReal, P: AosPoints<T> + ?Sized>(
        &self,
        r: &impl ToMatrix3<T>,
        pts: &mut P,
    ) -> Result<()> {
        self.par_aos_matrix_in_place(&r.to_matrix3(), pts)
    }
}

impl<T: SimdReal> PointCloud<T> {
    /// Rotates the cloud in place with the default engine ([`Engine::new`]: the best tier,
    /// or the one `ROTBATCH_TIER` names), across the current rayon pool above the threshold.
    pub fn rotate(&mut self, r: &impl ToMatrix3<T>) -> Result<()> {
        Engine::new()?.par_rotate(r, self)
    }

    /// Applies the affine `t` in place with the default engine, in one fused pass.
    pub fn transform(&mut self, t: &impl ToAffine3<T>) -> Result<()> {
        Engine::new()?.par_transform(t, self)
    }

    /// A rotated copy of the cloud (the input is untouched).
    pub fn rotated(&self, r: &impl ToMatrix3<T>) -> Result<Self> {
        let mut out = PointCloud::zeros(self.len());
        Engine::new()?.par_rotate_into(r, self, &mut out)?;
        Ok(out)
    }

    /// A transformed copy of the cloud (the input is untouched).
    pub fn transformed(&self, t: &impl ToAffine3<T>) -> Result<Self> {
        let mut out = PointCloud::zeros(self.len());
        Engine::new()?.par_transform_into(t, self, &mut out)?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DMat3, DQuat, DVec3, Mat3, Vec3};

    #[test]
    fn glam_and_crate_types_lower_to_the_same_rows() {
        let r = DRotation::from_euler_degrees("ZYX".parse().unwrap(), [30.0, -20.0, 75.0]).unwrap();
        let q: DQuat = r.to_quat();
        let m: DMat3 = r.to_matrix();
        let rows = r.to_matrix3();
        for (a, b) in rows.iter().zip(ToMatrix3::<f64>::to_matrix3(&q)) {
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(rows, ToMatrix3::<f64>::to_matrix3(&m));
        // Row-major: applying the rows by hand equals glam's column-vector product.
        let p = DVec3::new(1.0, -2.0, 3.0);
        let by_rows = DVec3::new(
            rows[0] * p.x + rows[1] * p.y + rows[2] * p.z,
            rows[3] * p.x + rows[4] * p.y + rows[5] * p.z,
            rows[6] * p.x + rows[7] * p.y + rows[8] * p.z,
        );
        assert!((by_rows - m * p).length() < 1e-12);
        let a = ToAffine3::<f64>::to_affine3(&r);
        assert_eq!([a[3], a[7], a[11]], [0.0; 3]);
    }

    #[test]
    fn cloud_methods_match_scalar_math() {
        let pts: Vec<[f32; 3]> = (0..1000).map(|i| [i as f32, (i % 7) as f32, -1.0]).collect();
        let r = Rotation::from_rotation_x(0.3).then(Rotation::from_rotation_y(-1.1));
        let t = Transform::from_rotation(r).then_translate(Vec3::new(1.0, 2.0, 3.0));
        let cloud = PointCloud::from_aos(&pts);
        let rotated = cloud.rotated(&r).unwrap();
        let moved = cloud.transformed(&t).unwrap();
        let mut by_quat = cloud.clone();
        by_quat.rotate(&r.to_quat()).unwrap();
        let mut by_mat = cloud.clone();
        by_mat.rotate(&Mat3::from_quat(r.to_quat())).unwrap();
        for (i, p) in pts.iter().enumerate() {
            let p = Vec3::from(*p);
            let want = r.transform_point3(p);
            let tol = 1e-5 * (1.0 + p.length());
            assert!((Vec3::from(rotated.get(i).unwrap()) - want).length() < tol);
            assert!((Vec3::from(by_quat.get(i).unwrap()) - want).length() < tol);
            assert!((Vec3::from(by_mat.get(i).unwrap()) - want).length() < tol);
            let want = t.transform_point3(p);
            assert!((Vec3::from(moved.get(i).unwrap()) - want).length() < tol);
        }
    }
}
