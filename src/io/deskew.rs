//! Motion compensation of files: [`DeskewTransform`] moves every point by the pose of a
//! [`Trajectory`] at the point's own time, through the same [`ChunkTransform`] seam as the
//! rigid transforms, with the times handed over beside the coordinates.

use super::transform::ChunkTransform;
use crate::trajectory::{Deskew, Trajectory};
use crate::{DRotation, DTransform, Engine, Error, ErrorKind, Result};
use glam::DVec3;

/// The point field deskew reads times from unless told otherwise: LAS's.
pub const DEFAULT_TIME_FIELD: &str = "gps_time";

/// A [`ChunkTransform`] that takes each point from the sensor frame at its time into the
/// world frame (or back, with [`Deskew::inverse`]), by [`Trajectory::apply`].
///
/// It needs every point's time: [`ChunkTransform::time_field`] names the field (LAS
/// `gps_time`, a PLY property or a CSV column, found case-insensitively), and the plain
/// `apply_*` methods, which get no times, are an error.
///
/// ```
/// use rotbatch::io::{DeskewTransform, TransformOptions, read_cloud, transform_file};
/// use rotbatch::trajectory::{Deskew, Trajectory};
/// use rotbatch::Validation;
/// # fn main() -> rotbatch::Result<()> {
/// let dir = std::env::temp_dir().join(format!("rotbatch-deskew-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let (input, output) = (dir.join("in.csv"), dir.join("out.csv"));
/// std::fs::write(&input, "x,y,z,time\n1,0,0,0\n1,0,0,1\n").unwrap();
/// // The sensor moves 2 m along y in one second without turning.
/// let csv = "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,0,2,0,1,0,0,0\n";
/// let traj = Trajectory::from_csv(csv.as_bytes(), "poses.csv", Validation::Strict)?;
/// let t = DeskewTransform::new(traj, Deskew::default())?.with_time_field("time");
/// transform_file(&input, &output, &t, &TransformOptions::default())?;
/// assert_eq!(read_cloud(&output)?.y, vec![0.0, 2.0]);
/// # std::fs::remove_dir_all(&dir).unwrap();
/// # Ok(())
/// # }
/// ```
#[derive(Debug, Clone)]
pub struct DeskewTransform {
    trajectory: Trajectory,
    engine: Engine,
    opts: Deskew,
    time_field: String,
}

impl DeskewTransform {
    /// Deskew by `trajectory` on [`Engine::new`] (the best tier, or the one `ROTBATCH_TIER`
    /// names), reading times from [`DEFAULT_TIME_FIELD`].
    ///
    /// # Errors
    /// [`ErrorKind::Tier`] for a bad `ROTBATCH_TIER`.
    pub fn new(trajectory: Trajectory, opts: Deskew) -> Result<Self> {
        Ok(Self::on(Engine::new()?, trajectory, opts))
    }

    /// [`Self::new`] on a given engine.
    pub fn on(engine: Engine, trajectory: Trajectory, opts: Deskew) -> Self {
        Self { trajectory, engine, opts, time_field: DEFAULT_TIME_FIELD.into() }
    }

    /// Reads the times from the field `name` instead.
    #[must_use]
    pub fn with_time_field(mut self, name: impl Into<String>) -> Self {
        self.time_field = name.into();
        self
    }

    /// The trajectory.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    fn no_times(&self) -> Error {
        Error::new(
            ErrorKind::Unsupported,
            format!(
                "deskew needs each point's time (field `{}`), and this path hands none",
                self.time_field
            ),
        )
    }
}

impl ChunkTransform for DeskewTransform {
    fn apply_f32(&self, _: &mut [f32], _: &mut [f32], _: &mut [f32]) -> Result<()> {
        Err(self.no_times())
    }
    fn apply_f64(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64]) -> Result<()> {
        Err(self.no_times())
    }
    fn apply_normals_f32(&self, _: &mut [f32], _: &mut [f32], _: &mut [f32]) -> Result<()> {
        Err(self.no_times())
    }
    fn apply_normals_f64(&self, _: &mut [f64], _: &mut [f64], _: &mut [f64]) -> Result<()> {
        Err(self.no_times())
    }
    /// The pose at the middle of the time range: an estimate for reports, not a bound.
    fn affine(&self) -> [f64; 12] {
        let (t0, t1) = self.trajectory.time_range();
        let (q, p) = self
            .trajectory
            .pose_at(t0 + (t1 - t0) / 2.0)
            .unwrap_or(([1.0, 0.0, 0.0, 0.0], [0.0; 3]));
        let Ok(r) = DRotation::try_from_quat_coeffs(q) else {
            return [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        };
        let t = DTransform::from_rotation(r).then_translate(DVec3::from_array(p));
        // A rigid transform always has an inverse; the fallback is never taken.
        let t = if self.opts.inverse { t.inverse().unwrap_or(t) } else { t };
        t.to_affine_coeffs()
    }
    fn time_field(&self) -> Option<&str> {
        Some(&self.time_field)
    }
    fn apply_timed_f64(
        &self,
        t: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
    ) -> Result<()> {
        self.trajectory.apply(&self.engine, t, x, y, z, &self.opts)
    }
    fn apply_timed_normals_f64(
        &self,
        t: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
    ) -> Result<()> {
        self.trajectory.rotate_vectors(&self.engine, t, x, y, z, &self.opts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Validation;

    fn two_poses() -> Trajectory {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        Trajectory::new(
            &[0.0, 1.0],
            &[[0.0; 3], [2.0, 0.0, 0.0]],
            &[[1.0, 0.0, 0.0, 0.0], [h, 0.0, 0.0, h]],
            Validation::Strict,
        )
        .unwrap()
    }

    fn affine_of(m: &[f64; 12], p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2]
            .map(|r| m[4 * r] * p[0] + m[4 * r + 1] * p[1] + m[4 * r + 2] * p[2] + m[4 * r + 3])
    }

    #[test]
    fn untimed_calls_are_errors_naming_the_field() {
        let t = DeskewTransform::new(two_poses(), Deskew::default()).unwrap();
        assert_eq!(t.time_field(), Some(DEFAULT_TIME_FIELD));
        let t = t.with_time_field("stamp");
        let e = t.apply_f64(&mut [0.0], &mut [0.0], &mut [0.0]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Unsupported);
        assert!(e.to_string().contains("`stamp`"), "{e}");
        assert!(t.apply_normals_f32(&mut [0.0], &mut [0.0], &mut [0.0]).is_err());
    }

    #[test]
    fn timed_calls_move_points_and_turn_normals_only_and_affine_is_the_middle_pose() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let t = DeskewTransform::new(two_poses(), Deskew::default()).unwrap();
        let (mut x, mut y, mut z) = (vec![1.0, 1.0], vec![0.0, 0.0], vec![0.0, 0.0]);
        t.apply_timed_f64(&[0.5, 1.0], &mut x, &mut y, &mut z).unwrap();
        assert!((x[0] - (1.0 + h)).abs() < 1e-12 && (y[0] - h).abs() < 1e-12);
        assert!((x[1] - 2.0).abs() < 1e-12 && (y[1] - 1.0).abs() < 1e-12);
        let (mut x, mut y, mut z) = (vec![1.0], vec![0.0], vec![0.0]);
        t.apply_timed_normals_f64(&[1.0], &mut x, &mut y, &mut z).unwrap();
        assert!(x[0].abs() < 1e-12 && (y[0] - 1.0).abs() < 1e-12 && z[0] == 0.0);
        // The estimate: the pose at t = 0.5, and its inverse under `inverse`.
        let m = t.affine();
        let p = affine_of(&m, [1.0, 0.0, 0.0]);
        assert!((p[0] - (1.0 + h)).abs() < 1e-12 && (p[1] - h).abs() < 1e-12, "{p:?}");
        let inv =
            DeskewTransform::new(two_poses(), Deskew { inverse: true, clamp: false }).unwrap();
        let b = affine_of(&inv.affine(), p);
        assert!((b[0] - 1.0).abs() < 1e-12 && b[1].abs() < 1e-12 && b[2].abs() < 1e-12, "{b:?}");
    }
}
