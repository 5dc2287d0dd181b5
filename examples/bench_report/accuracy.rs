//! The figures that are computed, not timed: the error of every f32 method against an f64
//! reference, the drift of a rotation composed from many small increments, and the gimbal
//! lock of Euler angles.

use glam::{DMat3, DQuat, DVec3, Mat3, Quat, Vec3};
use nalgebra::{Matrix3, Point3, Quaternion, Rotation3, SMatrix, UnitQuaternion};

/// How big an experiment to run (the report uses the defaults; tests shrink them).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sizes {
    /// Points per accuracy measurement.
    pub(crate) points: usize,
    /// Compositions in the drift experiment.
    pub(crate) steps: usize,
    /// Re-normalize every this many compositions in the "with re-normalization" runs.
    pub(crate) renorm_every: usize,
}

impl Default for Sizes {
    fn default() -> Self {
        Self { points: 200_000, steps: 1_000_000, renorm_every: 1_000 }
    }
}

/// Error of one method, in units of |p|·ε (ε = f32::EPSILON), over all points.
#[derive(Clone, Debug)]
pub(crate) struct ErrorStat {
    /// Method name as in the benchmark tables.
    pub(crate) method: String,
    /// The SIMD tier, for rotbatch's kernels.
    pub(crate) tier: Option<String>,
    /// Largest error.
    pub(crate) max: f64,
    /// Root-mean-square error.
    pub(crate) rms: f64,
}

/// A method under test: rotates SoA points out of place with the benchmark rotation.
pub(crate) type Kernel = Box<dyn Fn(&[f32], &[f32], &[f32], &mut [f32], &mut [f32], &mut [f32])>;

/// The benchmark rotation (eq. 7 order, same angles as benches/common): matrix and quaternion
/// in f64.
pub(crate) fn reference_rotation() -> (DMat3, DQuat) {
    let (a, b, g) = (0.4f64, -0.9f64, 1.3f64);
    let q = DQuat::from_rotation_z(g) * DQuat::from_rotation_y(b) * DQuat::from_rotation_x(a);
    (DMat3::from_quat(q), q)
}

/// Deterministic points with magnitudes spread over six decades (rounding error is relative,
/// so a kernel must hold its bound at every scale).
pub(crate) fn test_points(n: usize) -> [Vec<f32>; 3] {
    let mut s = 0x0dd_ba11_u64;
    let mut next = || {
        s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((s >> 11) as f64) / (1u64 << 53) as f64
    };
    let mut out = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for i in 0..n {
        let scale = 10f64.powf(next() * 6.0 - 3.0);
        for c in &mut out {
            c[i] = ((next() * 2.0 - 1.0) * scale) as f32;
        }
    }
    out
}

/// The peers and plain loops of benches/peers.rs, as accuracy subjects.
pub(crate) fn peer_kernels() -> Vec<(String, Kernel)> {
    let (m64, q64) = reference_rotation();
    let m = m64.as_mat3();
    let q = q64.as_quat();
    // Row-major contract array of the matrix.
    let r = m.transpose().to_cols_array();
    let (w, qx, qy, qz) = (q.w, q.x, q.y, q.z);
    let mut v: Vec<(String, Kernel)> = Vec::new();
    v.push((
        "scalar_soa_matrix".into(),
        Box::new(move |x, y, z, ox, oy, oz| {
            for i in 0..x.len() {
                ox[i] = r[0] * x[i] + r[1] * y[i] + r[2] * z[i];
                oy[i] = r[3] * x[i] + r[4] * y[i] + r[5] * z[i];
                oz[i] = r[6] * x[i] + r[7] * y[i] + r[8] * z[i];
            }
        }),
    ));
    v.push((
        "scalar_soa_quat".into(),
        Box::new(move |x, y, z, ox, oy, oz| {
            for i in 0..x.len() {
                let tx = 2.0 * (qy * z[i] - qz * y[i]);
                let ty = 2.0 * (qz * x[i] - qx * z[i]);
                let tz = 2.0 * (qx * y[i] - qy * x[i]);
                ox[i] = x[i] + w * tx + (qy * tz - qz * ty);
                oy[i] = y[i] + w * ty + (qz * tx - qx * tz);
                oz[i] = z[i] + w * tz + (qx * ty - qy * tx);
            }
        }),
    ));
    let per_point = |f: Box<dyn Fn(Vec3) -> Vec3>| -> Kernel {
        Box::new(move |x, y, z, ox, oy, oz| {
            for i in 0..x.len() {
                let p = f(Vec3::new(x[i], y[i], z[i]));
                (ox[i], oy[i], oz[i]) = (p.x, p.y, p.z);
            }
        })
    };
    v.push(("glam_mat3".into(), per_point(Box::new(move |p| m * p))));
    v.push(("glam_quat".into(), per_point(Box::new(move |p| q * p))));
    let nr = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(&r));
    let nq = UnitQuaternion::new_unchecked(Quaternion::new(w, qx, qy, qz));
    let na = |p: Point3<f32>| Vec3::new(p.x, p.y, p.z);
    v.push((
        "nalgebra_rotation3".into(),
        per_point(Box::new(move |p| na(nr * Point3::new(p.x, p.y, p.z)))),
    ));
    v.push((
        "nalgebra_unit_quaternion".into(),
        per_point(Box::new(move |p| na(nq * Point3::new(p.x, p.y, p.z)))),
    ));
    let um = ultraviolet::Mat3::new(
        ultraviolet::Vec3::new(r[0], r[3], r[6]),
        ultraviolet::Vec3::new(r[1], r[4], r[7]),
        ultraviolet::Vec3::new(r[2], r[5], r[8]),
    );
    let ur = ultraviolet::Rotor3::new(w, ultraviolet::Bivec3::new(-qz, qy, -qx));
    let uv = |p: ultraviolet::Vec3| Vec3::new(p.x, p.y, p.z);
    v.push((
        "ultraviolet_mat3x8".into(),
        per_point(Box::new(move |p| uv(um * ultraviolet::Vec3::new(p.x, p.y, p.z)))),
    ));
    v.push((
        "ultraviolet_rotor3x8".into(),
        per_point(Box::new(move |p| uv(ur * ultraviolet::Vec3::new(p.x, p.y, p.z)))),
    ));
    v
}

/// Max and RMS error of `kernel` against the f64 rotation of the same f32 inputs.
pub(crate) fn measure(method: &str, kernel: &Kernel, points: usize) -> ErrorStat {
    let [x, y, z] = test_points(points);
    let (mut ox, mut oy, mut oz) = (vec![0.0; points], vec![0.0; points], vec![0.0; points]);
    kernel(&x, &y, &z, &mut ox, &mut oy, &mut oz);
    stat(method, None, [&x, &y, &z], [&ox, &oy, &oz])
}

/// rotbatch's matrix and quaternion kernels on every tier this host runs, through the public
/// `Engine` exactly as the benches call it. A tier that fails is a warning, not a figure.
pub(crate) fn rotbatch_errors(points: usize) -> (Vec<ErrorStat>, Vec<String>) {
    use rotbatch::{Engine, PointCloud, Tier};
    let (m64, q64) = reference_rotation();
    let m = m64.as_mat3().transpose().to_cols_array();
    let q = q64.as_quat();
    let q = [q.w, q.x, q.y, q.z];
    let affine = [m[0], m[1], m[2], 0.0, m[3], m[4], m[5], 0.0, m[6], m[7], m[8], 0.0];
    let [x, y, z] = test_points(points);
    let (mut stats, mut warnings) = (Vec::new(), Vec::new());
    let Ok(src) = PointCloud::try_from_slices(&x, &y, &z) else {
        return (stats, vec!["accuracy: cannot build the test cloud".into()]);
    };
    for tier in Tier::available() {
        let e = match Engine::with_tier(tier) {
            Ok(e) => e,
            Err(err) => {
                warnings.push(format!("accuracy: tier {tier}: {err}"));
                continue;
            }
        };
        let mut dst = PointCloud::zeros(points);
        // The per-point kernels get the benchmark rotation at every point, so their error is
        // comparable with the one-rotation kernels'.
        let per_point = rotbatch::batch::QuatBatch::from_fn(points, |_| q);
        for method in [
            "rotbatch_matrix",
            "rotbatch_quat",
            "rotbatch_affine_t0",
            "per_point_sandwich",
            "per_point_matrix_in_register",
        ] {
            let run = match method {
                "rotbatch_matrix" => e.matrix(&m, &src, &mut dst),
                "rotbatch_quat" => e.quat(&q, &src, &mut dst),
                // The affine kernel with the rotation and a zero translation: its arithmetic
                // is measured against the same reference (a translation would put the error
                // on a scale set by |t|, not |p|).
                "rotbatch_affine_t0" => e.affine(&affine, &src, &mut dst),
                "per_point_sandwich" => {
                    rotbatch::batch::sandwich_per_point(&e, per_point.as_ref(), &src, &mut dst)
                }
                _ => rotbatch::batch::matrix_in_register_per_point(
                    &e,
                    per_point.as_ref(),
                    &src,
                    &mut dst,
                ),
            };
            match run {
                Ok(()) => stats.push(stat(
                    method,
                    Some(tier.name().to_owned()),
                    [&x, &y, &z],
                    [dst.x(), dst.y(), dst.z()],
                )),
                Err(err) => warnings.push(format!("accuracy: {method} on {tier}: {err}")),
            }
        }
    }
    (stats, warnings)
}

fn stat(method: &str, tier: Option<String>, p: [&[f32]; 3], out: [&[f32]; 3]) -> ErrorStat {
    let ([x, y, z], [ox, oy, oz]) = (p, out);
    let points = x.len();
    let (m, _) = reference_rotation();
    let eps = f64::from(f32::EPSILON);
    let (mut max, mut sum) = (0.0f64, 0.0f64);
    for i in 0..points {
        let p = DVec3::new(x[i].into(), y[i].into(), z[i].into());
        let want = m * p;
        let got = DVec3::new(ox[i].into(), oy[i].into(), oz[i].into());
        let e = (got - want).length() / (p.length() * eps);
        // A NaN must not hide behind max(): it is reported as infinitely wrong.
        let e = if e.is_nan() { f64::INFINITY } else { e };
        max = max.max(e);
        sum += e * e;
    }
    ErrorStat { method: method.to_owned(), tier, max, rms: (sum / points.max(1) as f64).sqrt() }
}

/// One checkpoint of the drift experiment.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct DriftPoint {
    /// Compositions so far.
    pub(crate) steps: usize,
    /// ‖RᵀR − I‖ (Frobenius) of the matrix composed without re-normalization.
    pub(crate) mat_defect: f64,
    /// |‖q‖ − 1| of the quaternion composed without re-normalization.
    pub(crate) quat_defect: f64,
    /// Same, re-normalized (Gram–Schmidt) periodically.
    pub(crate) mat_defect_renorm: f64,
    /// Same, re-normalized periodically.
    pub(crate) quat_defect_renorm: f64,
    /// Largest error of a unit vector rotated by the composed matrix, against the f64
    /// composition of the same increments.
    pub(crate) mat_point_err: f64,
    /// Same for the composed quaternion (applied as glam applies it).
    pub(crate) quat_point_err: f64,
    /// Same, periodically re-normalized matrix.
    pub(crate) mat_point_err_renorm: f64,
    /// Same, periodically re-normalized quaternion.
    pub(crate) quat_point_err_renorm: f64,
}

/// Gram–Schmidt on the columns; the third is the cross product, so the result is a rotation.
pub(crate) fn orthonormalize(m: Mat3) -> Mat3 {
    let x = m.x_axis.normalize();
    let y = (m.y_axis - x * x.dot(m.y_axis)).normalize();
    Mat3::from_cols(x, y, x.cross(y))
}

fn defect(m: Mat3) -> f64 {
    let d = m.as_dmat3().transpose() * m.as_dmat3() - DMat3::IDENTITY;
    (d.x_axis.length_squared() + d.y_axis.length_squared() + d.z_axis.length_squared()).sqrt()
}

const PROBES: [DVec3; 3] = [DVec3::X, DVec3::Y, DVec3::Z];

fn point_err(apply: impl Fn(Vec3) -> Vec3, reference: DQuat) -> f64 {
    let probes = PROBES.iter().chain(&[DVec3::new(0.6, -0.48, 0.64)]).copied().collect::<Vec<_>>();
    probes
        .iter()
        .map(|&p| (apply(p.as_vec3()).as_dvec3() - reference * p).length())
        .fold(0.0, f64::max)
}

/// Composes `sizes.steps` small rotations (deterministic axes, angles around 1 mrad) as glam
/// `Mat3` and `Quat` f32, with and without periodic re-normalization, against an f64
/// quaternion composition of the same increments. Checkpoints are log-spaced.
pub(crate) fn drift(sizes: Sizes) -> Vec<DriftPoint> {
    let mut s = 0x00c0_ffee_u64;
    let mut next = || {
        s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((s >> 11) as f64) / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut checkpoints = Vec::new();
    let mut c = 1usize;
    while c < sizes.steps {
        for k in [1, 2, 5] {
            if c * k < sizes.steps {
                checkpoints.push(c * k);
            }
        }
        c *= 10;
    }
    checkpoints.push(sizes.steps);
    let (mut m, mut q) = (Mat3::IDENTITY, Quat::IDENTITY);
    let (mut mr, mut qr) = (Mat3::IDENTITY, Quat::IDENTITY);
    let mut exact = DQuat::IDENTITY;
    let mut out = Vec::new();
    let mut next_cp = 0;
    for step in 1..=sizes.steps {
        let axis = DVec3::new(next(), next(), next() + 1.5).normalize();
        let inc = DQuat::from_axis_angle(axis, 1e-3 * (1.0 + 0.5 * next()));
        let (im, iq) = (DMat3::from_quat(inc).as_mat3(), inc.as_quat());
        m = im * m;
        q = iq * q;
        mr = im * mr;
        qr = iq * qr;
        exact = inc * exact;
        if step % sizes.renorm_every == 0 {
            mr = orthonormalize(mr);
            qr = qr.normalize();
        }
        if next_cp < checkpoints.len() && step == checkpoints[next_cp] {
            next_cp += 1;
            let exact = exact.normalize();
            out.push(DriftPoint {
                steps: step,
                mat_defect: defect(m),
                quat_defect: (q.as_dquat().length() - 1.0).abs(),
                mat_defect_renorm: defect(mr),
                quat_defect_renorm: (qr.as_dquat().length() - 1.0).abs(),
                mat_point_err: point_err(|p| m * p, exact),
                quat_point_err: point_err(|p| q * p, exact),
                mat_point_err_renorm: point_err(|p| mr * p, exact),
                quat_point_err_renorm: point_err(|p| qr * p, exact),
            });
        }
    }
    out
}

/// Gimbal lock, measured: the smallest singular value of d vec(T)/d(α, β, γ) for the eq. (7)
/// matrix, at several pitches β (radians). Zero means one degree of freedom is lost.
pub(crate) fn euler_jacobian_min_sv(beta: f64) -> f64 {
    let t = |a: f64, b: f64, g: f64| {
        let q = DQuat::from_rotation_z(g) * DQuat::from_rotation_y(b) * DQuat::from_rotation_x(a);
        DMat3::from_quat(q).to_cols_array()
    };
    let (a0, g0) = (0.4, 1.3);
    let h = 1e-6;
    let mut j = SMatrix::<f64, 9, 3>::zeros();
    for k in 0..3 {
        let mut d = [0.0; 3];
        d[k] = h;
        let p = t(a0 + d[0], beta + d[1], g0 + d[2]);
        let mm = t(a0 - d[0], beta - d[1], g0 - d[2]);
        for r in 0..9 {
            j[(r, k)] = (p[r] - mm[r]) / (2.0 * h);
        }
    }
    j.singular_values().min()
}

/// The same measure for a quaternion moved by a small rotation vector ω (q·exp(ω/2)): its
/// smallest singular value, which does not depend on the orientation.
pub(crate) fn quat_jacobian_min_sv(beta: f64) -> f64 {
    let q0 =
        DQuat::from_rotation_z(1.3) * DQuat::from_rotation_y(beta) * DQuat::from_rotation_x(0.4);
    let h = 1e-6;
    let mut j = SMatrix::<f64, 4, 3>::zeros();
    for k in 0..3 {
        let mut w = DVec3::ZERO;
        w[k] = h;
        let p = q0 * DQuat::from_scaled_axis(w);
        let m = q0 * DQuat::from_scaled_axis(-w);
        let d = (p - m) * (1.0 / (2.0 * h));
        for (r, v) in d.to_array().into_iter().enumerate() {
            j[(r, k)] = v;
        }
    }
    j.singular_values().min()
}

/// At β = 90° the eq. (7) matrix depends on α and γ only through one combination: the
/// largest change of T when α and γ move together by `delta` in the degenerate direction.
pub(crate) fn gimbal_lock_change(delta: f64) -> f64 {
    let t = |a: f64, g: f64| {
        let b = std::f64::consts::FRAC_PI_2;
        let q = DQuat::from_rotation_z(g) * DQuat::from_rotation_y(b) * DQuat::from_rotation_x(a);
        DMat3::from_quat(q)
    };
    let base = t(0.4, 1.3);
    let gap = |m: DMat3| (m - base).to_cols_array().iter().fold(0.0f64, |a, v| a.max(v.abs()));
    gap(t(0.4 + delta, 1.3 + delta)).min(gap(t(0.4 + delta, 1.3 - delta)))
}
