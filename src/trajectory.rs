//! Timed poses (a sensor's trajectory) and motion compensation ("deskew"): every point is
//! moved by the pose at its own time.
//!
//! A mobile scanner measures each point in its own frame at the instant it fires; the
//! platform moves meanwhile. A [`Trajectory`] holds poses — a time, a position and an
//! orientation — and [`Trajectory::apply`] takes each point from the sensor frame at its
//! time into the world frame: `p_world = R(t)·p + T(t)`, with `R(t)` the spherical linear
//! interpolation (slerp, the shortest path) between the two poses around `t` and `T(t)` the
//! linear interpolation of their positions. [`Deskew::inverse`] maps world points back into
//! the sensor frame, `p = R(t)ᵀ·(p_world − T(t))`.
//!
//! Rotations are active, right-handed, on column vectors, as everywhere in the crate; a pose's
//! quaternion rotates sensor coordinates into world coordinates.
//!
//! # The CSV form
//! One header row names the columns, in any order and case: the time (`t`, `time`,
//! `timestamp` or `gps_time`), the position `x, y, z`, and the quaternion `qw, qx, qy, qz`
//! (so `t,x,y,z,qw,qx,qy,qz` and `time,x,y,z,qx,qy,qz,qw` both work; other columns are
//! ignored). Lines starting with `#` and blank lines are skipped. Times must be finite and
//! strictly increasing.
//!
//! ```
//! use rotbatch::trajectory::{Deskew, Trajectory};
//! use rotbatch::{Engine, Validation};
//! // Two poses a second apart: the sensor turns 90° about z and moves 2 m along x.
//! let csv = "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,2,0,0,0.7071067811865476,0,0,0.7071067811865476\n";
//! let traj = Trajectory::from_csv(csv.as_bytes(), "poses.csv", Validation::Strict)?;
//! // One point, measured 1 m ahead of the sensor, half-way through.
//! let (mut x, mut y, mut z) = (vec![1.0], vec![0.0], vec![0.0]);
//! traj.apply(&Engine::best(), &[0.5], &mut x, &mut y, &mut z, &Deskew::default())?;
//! // At t = 0.5 the sensor is at (1, 0, 0), turned 45°.
//! let h = std::f64::consts::FRAC_1_SQRT_2;
//! assert!((x[0] - (1.0 + h)).abs() < 1e-12 && (y[0] - h).abs() < 1e-12);
//! # Ok::<(), rotbatch::Error>(())
//! ```

use crate::batch::{Validation, deskew_points_in_place};
use crate::{Engine, Error, ErrorKind, Result, SoaMut};
use std::io::BufRead;

/// How [`Trajectory::apply`] treats the points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Deskew {
    /// Map world points back into the sensor frame instead.
    pub inverse: bool,
    /// Points outside the trajectory's time range take the first or last pose instead of
    /// being an error.
    pub clamp: bool,
}

/// What reading a trajectory did with poses that were not clean unit quaternions.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TrajectoryReport {
    /// Poses read.
    pub poses: usize,
    /// Non-unit quaternions rescaled (under [`Validation::Normalize`]).
    pub normalized: usize,
    /// Input lines of poses left out (under [`Validation::SkipAndFlag`]: zero, non-finite or
    /// non-unit quaternions).
    pub skipped_lines: Vec<u64>,
}

/// Timed poses: strictly increasing times, positions and unit quaternions `[w, x, y, z]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    t: Vec<f64>,
    p: Vec<[f64; 3]>,
    q: Vec<[f64; 4]>,
    report: TrajectoryReport,
}

fn bad(kind: ErrorKind, msg: String) -> Error {
    Error::new(kind, msg)
}

/// `|‖q‖² − 1|` above which a pose's quaternion is not unit: quaternions printed with 9
/// significant digits are well inside it.
const UNIT_TOLERANCE: f64 = 1e-6;

/// Checks one quaternion against the policy, as the batch functions do: `Ok(Some(unit q))`,
/// or `Ok(None)` to leave the pose out (zero or non-finite under the lenient policies,
/// non-unit under [`Validation::SkipAndFlag`]).
fn check_quat(
    q: [f64; 4],
    policy: Validation,
    what: &dyn Fn() -> String,
    report: &mut TrajectoryReport,
) -> Result<Option<[f64; 4]>> {
    let n2: f64 = q.iter().map(|c| c * c).sum();
    let why = if q.iter().any(|c| !c.is_finite()) {
        "is not finite".to_string()
    } else if n2 == 0.0 {
        "is zero".to_string()
    } else if (n2 - 1.0).abs() <= UNIT_TOLERANCE {
        return Ok(Some(q.map(|c| c / n2.sqrt())));
    } else if policy == Validation::Normalize {
        report.normalized += 1;
        return Ok(Some(q.map(|c| c / n2.sqrt())));
    } else {
        format!(
            "is not unit (norm {}); Validation::Normalize (--validation normalize) rescales it",
            n2.sqrt()
        )
    };
    if policy == Validation::Strict {
        return Err(bad(
            ErrorKind::InvalidQuaternion,
            format!("{}: quaternion {q:?} {why}", what()),
        ));
    }
    Ok(None)
}

impl Trajectory {
    /// Poses from times, positions and quaternions `[w, x, y, z]`, checked under `policy`
    /// (see [`Validation`]: `Strict` refuses a zero, non-finite or non-unit quaternion,
    /// `Normalize` rescales non-unit ones, and a pose that is not used is left out and its line
    /// listed in [`Trajectory::report`]).
    ///
    /// # Errors
    /// [`ErrorKind::LengthMismatch`]; [`ErrorKind::InvalidArgument`] for no pose or times
    /// that do not strictly increase; [`ErrorKind::NonFinite`] for a time or position that
    /// is not finite; [`ErrorKind::InvalidQuaternion`] under [`Validation::Strict`].
    pub fn new(
        times: &[f64],
        positions: &[[f64; 3]],
        quats_wxyz: &[[f64; 4]],
        policy: Validation,
    ) -> Result<Self> {
        if times.len() != positions.len() || times.len() != quats_wxyz.len() {
            return Err(bad(
                ErrorKind::LengthMismatch,
                format!(
                    "trajectory: {} times, {} positions and {} quaternions",
                    times.len(),
                    positions.len(),
                    quats_wxyz.len()
                ),
            ));
        }
        let mut b = Builder::new(policy);
        for i in 0..times.len() {
            b.push(times[i], positions[i], quats_wxyz[i], i as u64, &|| format!("pose {i}"))?;
        }
        b.finish("trajectory")
    }

    /// Reads the CSV form (see the [module docs](self)); `name` labels errors.
    ///
    /// # Errors
    /// [`ErrorKind::Parse`] naming the line and column for a missing header column, a field
    /// that is not a number or a short row; the errors of [`Trajectory::new`] naming the line.
    pub fn from_csv(input: impl BufRead, name: &str, policy: Validation) -> Result<Self> {
        let mut lines = input.lines().enumerate();
        let mut cols: Option<[usize; 8]> = None;
        let mut b = Builder::new(policy);
        for (i, line) in lines.by_ref() {
            let no = i as u64 + 1;
            let line = line.map_err(|e| Error::io(format!("{name}: line {no}"), e))?;
            let s = line.trim();
            if s.is_empty() || s.starts_with('#') {
                continue;
            }
            // Trajectories hold thousands of poses, not millions of points: a Vec per line is fine.
            let fields: Vec<&str> = s.split(',').map(str::trim).collect();
            let Some(c) = cols else {
                cols = Some(header(&fields, name, no)?);
                continue;
            };
            let num = |k: usize| -> Result<f64> {
                let f = fields.get(c[k]).ok_or_else(|| {
                    bad(
                        ErrorKind::Parse,
                        format!(
                            "{name}: line {no}: {} fields, expected at least {}",
                            fields.len(),
                            c.iter().max().unwrap() + 1
                        ),
                    )
                })?;
                f.parse::<f64>().map_err(|_| {
                    bad(
                        ErrorKind::Parse,
                        format!(
                            "{name}: line {no}, column {} ({}): {f:?} is not a number",
                            c[k] + 1,
                            HEADER_NAMES[k]
                        ),
                    )
                })
            };
            let v: [f64; 8] =
                [num(0)?, num(1)?, num(2)?, num(3)?, num(4)?, num(5)?, num(6)?, num(7)?];
            b.push(v[0], [v[1], v[2], v[3]], [v[4], v[5], v[6], v[7]], no, &|| {
                format!("{name}: line {no}")
            })?;
        }
        if cols.is_none() {
            return Err(bad(ErrorKind::Parse, format!("{name}: no header row")));
        }
        b.finish(name)
    }

    /// Reads a trajectory CSV file.
    ///
    /// # Errors
    /// [`ErrorKind::Io`] if the file cannot be read; otherwise as [`Trajectory::from_csv`].
    pub fn from_csv_path(path: &std::path::Path, policy: Validation) -> Result<Self> {
        let f = std::fs::File::open(path).map_err(|e| Error::io(path.display().to_string(), e))?;
        Self::from_csv(std::io::BufReader::new(f), &path.display().to_string(), policy)
    }

    /// Number of poses.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Always false: a trajectory has at least one pose.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// First and last pose time.
    pub fn time_range(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// What reading did with poses that were not clean.
    pub fn report(&self) -> &TrajectoryReport {
        &self.report
    }

    /// The segment `k` (poses `k`, `k + 1`) holding `t` and the fraction along it, or
    /// `None` outside the range without `clamp`.
    fn locate(&self, t: f64, hint: usize, clamp: bool) -> Option<(usize, f64)> {
        let n = self.t.len();
        if n == 1 {
            return (t == self.t[0] || clamp).then_some((0, 0.0));
        }
        let (t0, t1) = self.time_range();
        if !(t0..=t1).contains(&t) {
            if !clamp || t.is_nan() {
                return None;
            }
            return Some(if t < t0 { (0, 0.0) } else { (n - 2, 1.0) });
        }
        let k = if hint + 1 < n && self.t[hint] <= t && t <= self.t[hint + 1] {
            hint
        } else {
            // The last index with t[k] <= t, kept inside 0..n-1.
            self.t.partition_point(|&v| v <= t).saturating_sub(1).min(n - 2)
        };
        Some((k, (t - self.t[k]) / (self.t[k + 1] - self.t[k])))
    }

    /// The pose at time `t` in f64 (slerp of orientation, lerp of position): the reference
    /// [`Trajectory::apply`] is tested against. `None` outside the time range.
    pub fn pose_at(&self, t: f64) -> Option<([f64; 4], [f64; 3])> {
        let (k, u) = self.locate(t, 0, false)?;
        if self.t.len() == 1 {
            return Some((self.q[0], self.p[0]));
        }
        let (p0, p1) = (self.p[k], self.p[k + 1]);
        let p = [0, 1, 2].map(|i| p0[i] + u * (p1[i] - p0[i]));
        Some((slerp(self.q[k], self.q[k + 1], u), p))
    }

    /// Moves each point `i` by the pose at `times[i]` (sensor → world, or back with
    /// [`Deskew::inverse`]), in place, on the engine's SIMD tier. Consecutive points in the
    /// same segment go through the fused slerp-and-rotate kernel together, so time-ordered
    /// points (as scanners write them) cost one kernel call per segment.
    ///
    /// # Errors
    /// [`ErrorKind::LengthMismatch`]; [`ErrorKind::OutOfRange`] naming the first point whose
    /// time is outside the trajectory (without [`Deskew::clamp`]) or not finite;
    /// [`ErrorKind::NonFinite`] for a non-finite coordinate. On error the points' contents
    /// are unspecified.
    pub fn apply(
        &self,
        engine: &Engine,
        times: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
        opts: &Deskew,
    ) -> Result<()> {
        self.apply_impl(engine, times, x, y, z, opts, true)
    }

    /// Rotates each vector `i` (a normal, a direction) by the orientation at `times[i]`
    /// alone, without the translation (or by its transpose with [`Deskew::inverse`]).
    ///
    /// # Errors
    /// As [`Trajectory::apply`].
    pub fn rotate_vectors(
        &self,
        engine: &Engine,
        times: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
        opts: &Deskew,
    ) -> Result<()> {
        self.apply_impl(engine, times, x, y, z, opts, false)
    }

    #[allow(clippy::too_many_arguments)]
    fn apply_impl(
        &self,
        engine: &Engine,
        times: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
        opts: &Deskew,
        translate: bool,
    ) -> Result<()> {
        let n = times.len();
        if x.len() != n || y.len() != n || z.len() != n {
            return Err(bad(
                ErrorKind::LengthMismatch,
                format!("deskew: {n} times for {}, {}, {} coordinates", x.len(), y.len(), z.len()),
            ));
        }
        let mut u = Vec::with_capacity(n.min(1 << 16));
        let mut i = 0;
        let mut hint = 0;
        while i < n {
            let (k, _) =
                self.locate(times[i], hint, opts.clamp).ok_or_else(|| self.outside(i, times[i]))?;
            hint = k;
            // The run of points in segment k.
            u.clear();
            let mut j = i;
            while j < n {
                match self.locate(times[j], k, opts.clamp) {
                    Some((kj, f)) if kj == k => u.push(f),
                    Some(_) => break,
                    None => return Err(self.outside(j, times[j])),
                }
                j += 1;
            }
            let (xs, ys, zs) = (&mut x[i..j], &mut y[i..j], &mut z[i..j]);
            self.apply_run(engine, k, &u, xs, ys, zs, opts.inverse, translate)
                .map_err(|e| e.context(format_args!("deskew, points {i}..{j}")))?;
            // Finite points and poses can still overflow (a pose position near f64::MAX):
            // a moved point that is not finite is an error, never a silent infinity.
            if let Some(m) =
                (0..j - i).find(|&m| !(xs[m].is_finite() && ys[m].is_finite() && zs[m].is_finite()))
            {
                let p = i + m;
                return Err(bad(
                    ErrorKind::NonFinite,
                    format!(
                        "point {p}: moved by the pose at time {}, it is not finite ({}, {}, {}): \
                         the coordinates or the pose positions are too large",
                        times[p], xs[m], ys[m], zs[m]
                    ),
                )
                .at_index(p));
            }
            i = j;
        }
        Ok(())
    }

    fn outside(&self, i: usize, t: f64) -> Error {
        let (t0, t1) = self.time_range();
        bad(
            ErrorKind::OutOfRange,
            format!(
                "point {i}: time {t} is outside the trajectory's time range [{t0}, {t1}] \
                 (pass clamp / --clamp to use the end poses)"
            ),
        )
        .at_index(i)
    }

    #[allow(clippy::too_many_arguments)]
    fn apply_run(
        &self,
        engine: &Engine,
        k: usize,
        u: &[f64],
        x: &mut [f64],
        y: &mut [f64],
        z: &mut [f64],
        inverse: bool,
        shift: bool,
    ) -> Result<()> {
        let (q0, q1, p0, p1) = if self.t.len() == 1 {
            (self.q[0], self.q[0], self.p[0], self.p[0])
        } else {
            (self.q[k], self.q[k + 1], self.p[k], self.p[k + 1])
        };
        let d = [0, 1, 2].map(|i| p1[i] - p0[i]);
        let translate = |x: &mut [f64], y: &mut [f64], z: &mut [f64], s: f64| {
            if !shift {
                return;
            }
            for (i, &f) in u.iter().enumerate() {
                x[i] += s * (p0[0] + f * d[0]);
                y[i] += s * (p0[1] + f * d[1]);
                z[i] += s * (p0[2] + f * d[2]);
            }
        };
        if inverse {
            translate(x, y, z, -1.0);
            // slerp(q̄0, q̄1, u) is the conjugate of slerp(q0, q1, u).
            let c = |q: [f64; 4]| [q[0], -q[1], -q[2], -q[3]];
            let pts = SoaMut::new(x, y, z)?;
            deskew_points_in_place(engine, c(q0), c(q1), u, pts, Validation::Strict)?;
        } else {
            let pts = SoaMut::new(&mut *x, &mut *y, &mut *z)?;
            deskew_points_in_place(engine, q0, q1, u, pts, Validation::Strict)?;
            translate(x, y, z, 1.0);
        }
        Ok(())
    }
}

const HEADER_NAMES: [&str; 8] = ["t", "x", "y", "z", "qw", "qx", "qy", "qz"];

/// Column index of t, x, y, z, qw, qx, qy, qz in the header.
fn header(fields: &[&str], name: &str, no: u64) -> Result<[usize; 8]> {
    let find = |names: &[&str]| {
        fields.iter().position(|f| names.iter().any(|n| f.eq_ignore_ascii_case(n)))
    };
    let mut c = [0usize; 8];
    for (k, names) in [
        &["t", "time", "timestamp", "gps_time"][..],
        &["x"],
        &["y"],
        &["z"],
        &["qw"],
        &["qx"],
        &["qy"],
        &["qz"],
    ]
    .iter()
    .enumerate()
    {
        c[k] = find(names).ok_or_else(|| {
            bad(
                ErrorKind::Parse,
                format!(
                    "{name}: line {no}: the header {:?} has no {} column; expected a time \
                     (t, time, timestamp or gps_time), x, y, z, qw, qx, qy, qz in any order",
                    fields.join(","),
                    names.join("/")
                ),
            )
        })?;
    }
    Ok(c)
}

/// Collects poses, checking times and quaternions as they come.
struct Builder {
    policy: Validation,
    t: Vec<f64>,
    p: Vec<[f64; 3]>,
    q: Vec<[f64; 4]>,
    report: TrajectoryReport,
    last_what: String,
}

impl Builder {
    fn new(policy: Validation) -> Self {
        Self {
            policy,
            t: Vec::new(),
            p: Vec::new(),
            q: Vec::new(),
            report: TrajectoryReport::default(),
            last_what: String::new(),
        }
    }

    fn push(
        &mut self,
        t: f64,
        p: [f64; 3],
        q: [f64; 4],
        line: u64,
        what: &dyn Fn() -> String,
    ) -> Result<()> {
        if !t.is_finite() || p.iter().any(|c| !c.is_finite()) {
            return Err(bad(
                ErrorKind::NonFinite,
                format!("{}: time {t} and position {p:?} must be finite", what()),
            ));
        }
        if let Some(&prev) = self.t.last()
            && t <= prev
        {
            return Err(bad(
                ErrorKind::InvalidArgument,
                format!(
                    "{}: time {t} does not increase (the previous pose, {}, has time {prev}); \
                         pose times must be strictly increasing",
                    what(),
                    self.last_what
                ),
            ));
        }
        match check_quat(q, self.policy, what, &mut self.report)? {
            Some(unit) => {
                self.t.push(t);
                self.p.push(p);
                self.q.push(unit);
                self.last_what = what();
            }
            None => self.report.skipped_lines.push(line),
        }
        Ok(())
    }

    fn finish(mut self, name: &str) -> Result<Trajectory> {
        if self.t.is_empty() {
            return Err(bad(ErrorKind::InvalidArgument, format!("{name}: no poses")));
        }
        self.report.poses = self.t.len();
        Ok(Trajectory { t: self.t, p: self.p, q: self.q, report: self.report })
    }
}

/// Shortest-path slerp of unit quaternions in f64 (the scalar specification).
fn slerp(a: [f64; 4], b: [f64; 4], u: f64) -> [f64; 4] {
    let mut dot: f64 = (0..4).map(|i| a[i] * b[i]).sum();
    let b = if dot < 0.0 {
        dot = -dot;
        b.map(|c| -c)
    } else {
        b
    };
    let (wa, wb) = if dot > 1.0 - 1e-12 {
        (1.0 - u, u)
    } else {
        let th = dot.min(1.0).acos();
        let s = th.sin();
        (((1.0 - u) * th).sin() / s, (u * th).sin() / s)
    };
    let q = [0, 1, 2, 3].map(|i| wa * a[i] + wb * b[i]);
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    q.map(|c| c / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
        let [w, x, y, z] = q;
        let t =
            [2.0 * (y * v[2] - z * v[1]), 2.0 * (z * v[0] - x * v[2]), 2.0 * (x * v[1] - y * v[0])];
        [
            v[0] + w * t[0] + (y * t[2] - z * t[1]),
            v[1] + w * t[1] + (z * t[0] - x * t[2]),
            v[2] + w * t[2] + (x * t[1] - y * t[0]),
        ]
    }

    fn yaw(deg: f64) -> [f64; 4] {
        let h = deg.to_radians() / 2.0;
        [h.cos(), 0.0, 0.0, h.sin()]
    }

    fn traj() -> Trajectory {
        Trajectory::new(
            &[0.0, 1.0, 3.0],
            &[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 4.0, 1.0]],
            &[yaw(0.0), yaw(90.0), yaw(-90.0)],
            Validation::Strict,
        )
        .unwrap()
    }

    #[test]
    fn apply_matches_the_f64_pose_and_inverse_undoes_it() {
        let tr = traj();
        let n = 1000;
        let times: Vec<f64> = (0..n).map(|i| 3.0 * i as f64 / (n - 1) as f64).collect();
        let p0: Vec<[f64; 3]> =
            (0..n).map(|i| [1.0 + i as f64 * 0.01, -0.5, 0.25 * (i % 7) as f64]).collect();
        let (mut x, mut y, mut z): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            p0.iter().map(|p| p[0]).collect(),
            p0.iter().map(|p| p[1]).collect(),
            p0.iter().map(|p| p[2]).collect(),
        );
        let e = Engine::best();
        tr.apply(&e, &times, &mut x, &mut y, &mut z, &Deskew::default()).unwrap();
        for i in 0..n {
            let (q, t) = tr.pose_at(times[i]).unwrap();
            let r = rotate(q, p0[i]);
            let want = [r[0] + t[0], r[1] + t[1], r[2] + t[2]];
            let got = [x[i], y[i], z[i]];
            for k in 0..3 {
                assert!((got[k] - want[k]).abs() < 1e-9, "point {i}: {got:?} vs {want:?}");
            }
        }
        tr.apply(&e, &times, &mut x, &mut y, &mut z, &Deskew { inverse: true, clamp: false })
            .unwrap();
        for i in 0..n {
            assert!((x[i] - p0[i][0]).abs() < 1e-9 && (y[i] - p0[i][1]).abs() < 1e-9);
        }
    }

    #[test]
    fn a_move_that_overflows_is_an_error_naming_the_point() {
        let tr = Trajectory::new(
            &[0.0],
            &[[1e308, 5.0, 0.0]],
            &[[0.5, 0.5, 0.5, 0.5]],
            Validation::Strict,
        )
        .unwrap();
        let (mut x, mut y, mut z) = (vec![1.0, 1.0], vec![0.0, 0.0], vec![0.0, 1e308]);
        let e = tr
            .apply(&Engine::best(), &[0.0, 0.0], &mut x, &mut y, &mut z, &Deskew::default())
            .unwrap_err();
        assert_eq!((e.kind(), e.index()), (ErrorKind::NonFinite, Some(1)));
        assert!(e.to_string().contains("point 1: moved by the pose at time 0"), "{e}");
    }

    #[test]
    fn slerp_is_the_shortest_path_and_poses_interpolate() {
        let (q, p) = traj().pose_at(0.5).unwrap();
        let w = yaw(45.0);
        assert!((0..4).all(|i| (q[i] - w[i]).abs() < 1e-12), "{q:?}");
        assert_eq!(p, [1.0, 0.0, 0.0]);
        // 90° to −90° about z: 180° apart; half-way is yaw 0.
        let (q, _) = traj().pose_at(2.0).unwrap();
        assert!((q[0].abs() - 1.0).abs() < 1e-12, "{q:?}");
    }

    #[test]
    fn out_of_range_needs_clamp_and_names_the_point() {
        let tr = traj();
        let (mut x, mut y, mut z) = (vec![1.0; 3], vec![0.0; 3], vec![0.0; 3]);
        let e = tr
            .apply(&Engine::best(), &[0.0, 3.5, 1.0], &mut x, &mut y, &mut z, &Deskew::default())
            .unwrap_err();
        assert_eq!(e.kind(), ErrorKind::OutOfRange);
        assert!(e.to_string().contains("point 1: time 3.5"), "{e}");
        let clamp = Deskew { inverse: false, clamp: true };
        let (mut x, mut y, mut z) = (vec![1.0; 2], vec![0.0; 2], vec![0.0; 2]);
        tr.apply(&Engine::best(), &[-1.0, 9.0], &mut x, &mut y, &mut z, &clamp).unwrap();
        // Clamped to pose 0 (identity at the origin) and pose 2 (yaw −90 at (2, 4, 1)).
        assert!((x[0] - 1.0).abs() < 1e-12 && y[0].abs() < 1e-12);
        assert!(
            (x[1] - 2.0).abs() < 1e-12 && (y[1] - 3.0).abs() < 1e-12 && (z[1] - 1.0).abs() < 1e-12
        );
        let e = tr.apply(&Engine::best(), &[f64::NAN], &mut [0.0], &mut [0.0], &mut [0.0], &clamp);
        assert_eq!(e.unwrap_err().kind(), ErrorKind::OutOfRange);
    }

    #[test]
    fn csv_columns_in_any_order_and_bad_rows_are_named() {
        let a = "# poses\ntime,qx,qy,qz,qw,x,y,z\n0,0,0,0,1,0,0,0\n1,0,0,0.7071067811865476,0.7071067811865476,2,0,0\n";
        let tr = Trajectory::from_csv(a.as_bytes(), "a.csv", Validation::Strict).unwrap();
        assert_eq!(
            tr,
            Trajectory::new(
                &[0.0, 1.0],
                &[[0.0; 3], [2.0, 0.0, 0.0]],
                &[
                    [1.0, 0.0, 0.0, 0.0],
                    [std::f64::consts::FRAC_1_SQRT_2, 0.0, 0.0, std::f64::consts::FRAC_1_SQRT_2]
                ],
                Validation::Strict
            )
            .unwrap()
        );
        let err = |s: &str, p: Validation| {
            Trajectory::from_csv(s.as_bytes(), "b.csv", p).unwrap_err().to_string()
        };
        let h = "t,x,y,z,qw,qx,qy,qz\n";
        let e = err(&format!("{h}0,0,0,0,1,0,0,0\n0,0,0,0,1,0,0,0\n"), Validation::Strict);
        assert!(
            e.contains("line 3") && e.contains("does not increase") && e.contains("line 2"),
            "{e}"
        );
        let e = err(&format!("{h}0,0,0,0,0,0,0,0\n"), Validation::Strict);
        assert!(e.contains("line 2") && e.contains("is zero"), "{e}");
        let e = err(&format!("{h}0,0,0,0,2,0,0,0\n"), Validation::Strict);
        assert!(e.contains("line 2") && e.contains("not unit (norm 2)"), "{e}");
        let e = err(&format!("{h}0,0,0,zero,1,0,0,0\n"), Validation::Strict);
        assert!(e.contains("line 2, column 4 (z)") && e.contains("\"zero\""), "{e}");
        let e = err("t,x,y,z,qw,qx,qy\n", Validation::Strict);
        assert!(e.contains("line 1") && e.contains("no qz column"), "{e}");
        let e = err(&format!("{h}0,0,0\n"), Validation::Strict);
        assert!(e.contains("line 2: 3 fields"), "{e}");
        // Normalize rescales, SkipAndFlag leaves the pose out; both say so.
        let s = format!("{h}0,0,0,0,2,0,0,0\n1,0,0,0,1,0,0,0\n");
        let n = Trajectory::from_csv(s.as_bytes(), "c", Validation::Normalize).unwrap();
        assert_eq!((n.len(), n.report().normalized), (2, 1));
        let k = Trajectory::from_csv(s.as_bytes(), "c", Validation::SkipAndFlag).unwrap();
        assert_eq!((k.len(), k.report().skipped_lines.clone()), (1, vec![2]));
    }
}
