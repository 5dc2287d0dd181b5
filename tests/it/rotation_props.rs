//! Property tests of the rotation mathematics against an independent f64 reference
//! (`reference`, written from the paper without glam), for all 24 Euler conventions, plus
//! every class of bad input.

mod errors;
pub(crate) mod reference;

use std::f64::consts::{FRAC_PI_2, PI};

use glam::{DMat3, DQuat, DVec3, Vec3};
use proptest::prelude::*;
use reference as r;
use rotbatch::rotation::matrix;
use rotbatch::{DEulerAngles, DRotation, DTransform, EulerAngles, EulerSeq, Rotation, Transform};

/// The 24 conventions spelled out independently of the library (scipy spelling).
pub(crate) const SEQS: [&str; 24] = [
    "XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ", "xyz",
    "xzy", "yxz", "yzx", "zxy", "zyx", "xyx", "xzx", "yxy", "yzy", "zxz", "zyz",
];

fn config() -> ProptestConfig {
    // No regression files: the suite writes nothing into the source tree.
    ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() }
}

fn rows(m: DMat3) -> r::M3 {
    r::from_rows9(m.transpose().to_cols_array())
}

fn v3(p: [f64; 3]) -> DVec3 {
    DVec3::from_array(p)
}

fn angle() -> impl Strategy<Value = f64> {
    -2.0 * PI..2.0 * PI
}

fn point() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-100.0..100.0f64)
}

/// A non-degenerate quaternion, not normalized.
fn quat() -> impl Strategy<Value = [f64; 4]> {
    prop::array::uniform4(-1.0..1.0f64)
        .prop_filter("not near zero", |q| q.iter().map(|v| v * v).sum::<f64>() > 0.01)
}

fn rotation() -> impl Strategy<Value = DRotation> {
    quat().prop_map(|q| DRotation::try_from_quat_coeffs(q).unwrap())
}

fn in_canonical_ranges(e: &DEulerAngles) -> bool {
    in_ranges(e.angles, e.seq.is_proper(), PI)
}

/// The canonical ranges with `pi` as the working precision rounds it.
fn in_ranges(a: [f64; 3], proper: bool, pi: f64) -> bool {
    let outer = |v: f64| v > -pi && v <= pi;
    let mid_ok =
        if proper { (0.0..=pi).contains(&a[1]) } else { (-pi / 2.0..=pi / 2.0).contains(&a[1]) };
    outer(a[0]) && outer(a[2]) && mid_ok
}

#[test]
fn sequence_strings_parse_and_print_scipy_style() {
    for (s, lib) in SEQS.iter().zip(EulerSeq::ALL) {
        let parsed: EulerSeq = s.parse().unwrap();
        assert_eq!(parsed, lib, "{s}");
        assert_eq!(parsed.to_string(), *s);
        let (axes, intrinsic) = r::parse_seq(s);
        assert_eq!(parsed.is_intrinsic(), intrinsic);
        assert_eq!(parsed.is_proper(), axes[0] == axes[2], "{s}");
        // Intrinsic "ABC" is extrinsic "cba".
        let flipped: String = s
            .chars()
            .rev()
            .map(|c| if intrinsic { c.to_ascii_lowercase() } else { c.to_ascii_uppercase() })
            .collect();
        if intrinsic {
            assert_eq!(parsed.to_extrinsic().to_string(), flipped);
        } else {
            assert_eq!(parsed.to_intrinsic().to_string(), flipped);
        }
    }
}

#[test]
fn paper_t_is_intrinsic_zyx_and_extrinsic_xyz() {
    let (alpha, beta, gamma) = (0.3, -0.7, 1.9);
    // T = Rz(γ)·Ry(β)·Rx(α), eqs. (6)–(7), from the reference.
    let t = r::mul(&r::mul(&r::rz(gamma), &r::ry(beta)), &r::rx(alpha));
    let zyx = DRotation::from_euler("ZYX".parse().unwrap(), [gamma, beta, alpha]).unwrap();
    let xyz = DRotation::from_euler("xyz".parse().unwrap(), [alpha, beta, gamma]).unwrap();
    assert!(r::max_diff(&rows(zyx.to_matrix()), &t) < 1e-15);
    assert!(r::max_diff(&rows(xyz.to_matrix()), &t) < 1e-15);
    assert_eq!(EulerSeq::PAPER_ZYX.to_string(), "ZYX");
}

#[test]
fn long_chains_stay_unit() {
    let step = DRotation::from_euler("zxz".parse().unwrap(), [0.1, 0.7, -0.3]).unwrap();
    let fstep = step.as_rotation();
    let (mut d, mut f) = (DRotation::IDENTITY, Rotation::IDENTITY);
    for _ in 0..10_000 {
        d *= step;
        f = f.then(fstep);
    }
    let n = |q: [f64; 4]| q.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((n(d.to_quat_coeffs()) - 1.0).abs() < 1e-15);
    assert!((n(f.to_quat_coeffs().map(f64::from)) - 1.0).abs() < 1e-6);
    let m = rows(d.to_matrix());
    let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    assert!(r::max_diff(&r::mul(&r::transpose(&m), &m), &id) < 1e-14);
}

proptest! {
    #![proptest_config(config())]

    /// Angles → quaternion → matrix equals the product of the elemental rotations, in f64
    /// and f32, and agrees with glam's EulerRot.
    #[test]
    fn euler_matrix_is_product_of_elementals(i in 0..24usize, a in prop::array::uniform3(angle())) {
        let seq: EulerSeq = SEQS[i].parse().unwrap();
        let want = r::euler_matrix(SEQS[i], a);
        let d = DRotation::from_euler(seq, a).unwrap();
        prop_assert!(r::max_diff(&rows(d.to_matrix()), &want) < 1e-14);
        prop_assert!(r::max_diff(&r::from_rows9(d.to_matrix_coeffs()), &want) < 1e-14);
        let f = Rotation::from_euler(seq, a.map(|v| v as f32)).unwrap();
        let fm = r::from_rows9(f.to_matrix_coeffs().map(f64::from));
        prop_assert!(r::max_diff(&fm, &want) < 2e-6);
        let g = DQuat::from_euler(seq.to_glam(), a[0], a[1], a[2]);
        prop_assert!(d.angle_to(DRotation::try_from_quat(g).unwrap()) < 1e-14);
        // Degrees in, the same rotation.
        let deg = DRotation::from_euler_degrees(seq, a.map(f64::to_degrees)).unwrap();
        prop_assert!(d.angle_to(deg) < 1e-14);
    }

    /// Rotation → angles → rotation is the identity map on rotations, the angles are in
    /// canonical ranges, and away from gimbal lock no flag is set.
    #[test]
    fn euler_round_trip(i in 0..24usize, rot in rotation()) {
        let seq: EulerSeq = SEQS[i].parse().unwrap();
        let e = rot.to_euler(seq);
        prop_assert!(in_canonical_ranges(&e), "{e:?}");
        let back = r::euler_matrix(SEQS[i], e.angles);
        let tol = if e.gimbal_lock { 4.0 * DEulerAngles::GIMBAL_TOLERANCE } else { 1e-13 };
        prop_assert!(r::max_diff(&back, &rows(rot.to_matrix())) < tol, "{e:?}");
        prop_assert!(e.to_rotation().unwrap().angle_to(rot) < tol);
        // From a matrix, the same angles.
        let m = DRotation::try_from_matrix(rot.to_matrix()).unwrap().to_euler(seq);
        prop_assert!(r::max_diff(&r::euler_matrix(SEQS[i], m.angles), &back) < tol.max(1e-12));

        let f = rot.as_rotation();
        let ef = f.to_euler(seq);
        prop_assert!(in_ranges(ef.angles.map(f64::from), seq.is_proper(), f64::from(std::f32::consts::PI)), "{ef:?}");
        let ftol = if ef.gimbal_lock { 4.0 * f64::from(EulerAngles::GIMBAL_TOLERANCE) } else { 2e-5 };
        prop_assert!(r::max_diff(&r::euler_matrix(SEQS[i], ef.angles.map(f64::from)), &rows(rot.to_matrix())) < ftol);
    }

    /// At gimbal lock, exactly and nearly, the flag is set, the third angle is 0, and the
    /// angles still give the same rotation. Clearly away from it, no flag.
    #[test]
    fn euler_gimbal_lock(i in 0..24usize, a0 in angle(), a2 in angle(), which in 0..2usize, k in 0..4usize) {
        let seq: EulerSeq = SEQS[i].parse().unwrap();
        let singular = match (seq.is_proper(), which) {
            (true, 0) => 0.0,
            (true, _) => PI,
            (false, 0) => -FRAC_PI_2,
            (false, _) => FRAC_PI_2,
        };
        let tol = DEulerAngles::GIMBAL_TOLERANCE;
        // Exactly at, nearly at (inside the tolerance), and well away (outside it).
        let offset = [0.0, 0.25 * tol, 0.9 * tol, 20.0 * tol][k];
        let inward = if singular > 0.0 { -1.0 } else { 1.0 };
        let mid = singular + inward * offset;
        let angles = [a0, mid, a2];
        let rot = DRotation::from_euler(seq, angles).unwrap();
        let e = rot.to_euler(seq);
        prop_assert!(in_canonical_ranges(&e), "{e:?}");
        let want = r::euler_matrix(SEQS[i], angles);
        let got = r::euler_matrix(SEQS[i], e.angles);
        if k < 3 {
            prop_assert!(e.gimbal_lock, "{e:?}");
            prop_assert_eq!(e.angles[2], 0.0);
            prop_assert!(r::max_diff(&got, &want) < 2.0 * offset + 1e-12, "{:?} vs {:?}", e, angles);
        } else {
            prop_assert!(!e.gimbal_lock, "{e:?}");
            prop_assert!(r::max_diff(&got, &want) < 1e-12);
        }

        // f32, exactly at the singularity.
        let f = Rotation::from_euler(seq, [a0 as f32, singular as f32, a2 as f32]).unwrap();
        let ef = f.to_euler(seq);
        prop_assert!(ef.gimbal_lock && ef.angles[2] == 0.0, "{ef:?}");
        let fm = r::euler_matrix(SEQS[i], ef.angles.map(f64::from));
        prop_assert!(r::max_diff(&fm, &r::from_rows9(f.to_matrix_coeffs().map(f64::from))) < 1e-5);
    }

    /// q and −q are the same rotation: same action, same matrix, equal under `==`.
    #[test]
    fn q_and_minus_q_rotate_alike(q in quat(), p in point()) {
        let a = DRotation::try_from_quat_coeffs(q).unwrap();
        let b = DRotation::try_from_quat_coeffs(q.map(|v| -v)).unwrap();
        prop_assert_eq!(a, b);
        prop_assert_eq!(a.to_quat_coeffs(), b.to_quat_coeffs());
        prop_assert!(a.to_quat_coeffs()[0] >= 0.0);
        prop_assert!((a.transform_point3(v3(p)) - b.transform_point3(v3(p))).length() < 1e-12);
        prop_assert!(r::max_diff(&rows(a.to_matrix()), &rows(b.to_matrix())) < 1e-15);
        prop_assert!(a.angle_to(b) < 1e-7);
        // The reference sandwich agrees with the library for either sign.
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        let unit = q.map(|v| v / n);
        let want = r::qrotate(unit, p);
        prop_assert!(r::dist([0, 1, 2].map(|k| a.transform_point3(v3(p))[k]), want) < 1e-12);
        let minus = r::qrotate(unit.map(|v| -v), p);
        prop_assert!(r::dist(minus, want) < 1e-12);
    }

    /// Composition matches sequential application, in both spellings, and the matrix of a
    /// product is the product of the matrices.
    #[test]
    fn composition_is_sequential_application(a in rotation(), b in rotation(), p in point()) {
        let p = v3(p);
        let seq = a.transform_point3(b.transform_point3(p));
        prop_assert!(((a * b).transform_point3(p) - seq).length() < 1e-11);
        prop_assert!((b.then(a).transform_point3(p) - seq).length() < 1e-11);
        prop_assert!(r::max_diff(&rows((a * b).to_matrix()), &r::mul(&rows(a.to_matrix()), &rows(b.to_matrix()))) < 1e-14);
        prop_assert!(((a * a.inverse()).angle()) < 1e-7);
        let mut c = a;
        c *= b;
        prop_assert_eq!(c.to_quat_coeffs(), (a * b).to_quat_coeffs());
    }

    /// Rotations keep lengths and dot products; their matrices are orthonormal with det 1.
    #[test]
    fn rotations_are_isometries(rot in rotation(), p in point(), q in point()) {
        let (pr, qr) = (rot.transform_point3(v3(p)), rot.transform_point3(v3(q)));
        prop_assert!((pr.length() - v3(p).length()).abs() < 1e-11);
        prop_assert!((pr.dot(qr) - r::dot(p, q)).abs() < 1e-9);
        let m = rows(rot.to_matrix());
        let mtm = r::mul(&r::transpose(&m), &m);
        let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        prop_assert!(r::max_diff(&mtm, &id) < 4e-15);
        prop_assert!((r::det(&m) - 1.0).abs() < 4e-15);
        let f = r::from_rows9(rot.as_rotation().to_matrix_coeffs().map(f64::from));
        prop_assert!(r::max_diff(&r::mul(&r::transpose(&f), &f), &id) < 1e-6);
        prop_assert!((r::det(&f) - 1.0).abs() < 1e-6);
        // The matrix is the reference's eq. (26) of the stored quaternion.
        prop_assert!(r::max_diff(&m, &r::qmatrix(rot.to_quat_coeffs())) < 1e-15);
    }

    /// Matrix → quaternion (Shepperd) recovers every rotation, including near half turns.
    #[test]
    fn matrix_round_trip(rot in rotation(), axis in prop::array::uniform3(-1.0..1.0f64), eps in -1e-6..1e-6f64) {
        let back = DRotation::try_from_matrix(rot.to_matrix()).unwrap();
        prop_assert!(back.angle_to(rot) < 1e-14);
        let coeffs = DRotation::try_from_matrix_coeffs(rot.to_matrix_coeffs()).unwrap();
        prop_assert!(coeffs.angle_to(rot) < 1e-14);
        let f = Rotation::try_from_matrix(rot.as_rotation().to_matrix()).unwrap();
        prop_assert!(f.as_drotation().angle_to(rot) < 1e-6);
        // Half turns (trace −1, w = 0) and near them.
        let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        prop_assume!(n > 0.1);
        let u = axis.map(|v| v / n);
        let m = r::axis_angle_matrix(u, PI + eps);
        let flat = [m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]];
        let h = DRotation::try_from_matrix_coeffs(flat).unwrap();
        prop_assert!(r::max_diff(&rows(h.to_matrix()), &m) < 1e-14);
        // And the library's axis-angle agrees with Rodrigues' formula.
        let aa = DRotation::try_from_axis_angle(v3(u), PI + eps).unwrap();
        prop_assert!(r::max_diff(&rows(aa.to_matrix()), &m) < 1e-14);
    }

    /// A drifted or scaled matrix is re-orthonormalized on request to the nearest rotation.
    #[test]
    fn orthonormalize_on_request(rot in rotation(), noise in prop::array::uniform9(-1e-4..1e-4f64), scale in 0.1..10.0f64) {
        let m = rot.to_matrix_coeffs();
        let noisy: Vec<f64> = m.iter().zip(noise).map(|(v, n)| v + n).collect();
        let noisy = DMat3::from_cols_array(&noisy.try_into().unwrap()).transpose();
        prop_assert!(DRotation::try_from_matrix(noisy).is_err());
        let fixed = DRotation::from_matrix_orthonormalized(noisy).unwrap();
        prop_assert!(fixed.angle_to(rot) < 1e-3);
        let scaled = DRotation::from_matrix_orthonormalized(rot.to_matrix() * scale).unwrap();
        prop_assert!(scaled.angle_to(rot) < 1e-13);
    }

    /// Axis–angle and rotation vector, both ways.
    #[test]
    fn axis_angle_and_rotation_vector(rot in rotation(), tiny in -1e-9..1e-9f64) {
        let (axis, ang) = rot.to_axis_angle();
        prop_assert!((0.0..=PI).contains(&ang));
        prop_assert!((axis.length() - 1.0).abs() < 1e-14);
        let m = r::axis_angle_matrix(axis.to_array(), ang);
        prop_assert!(r::max_diff(&m, &rows(rot.to_matrix())) < 1e-14);
        prop_assert!(DRotation::try_from_axis_angle(axis * 7.0, ang).unwrap().angle_to(rot) < 1e-14);
        let v = rot.to_rotation_vector();
        prop_assert!((v.length() - ang).abs() < 1e-14);
        prop_assert!(DRotation::try_from_rotation_vector(v).unwrap().angle_to(rot) < 1e-14);
        // Near the identity the rotation vector stays accurate.
        let small = DRotation::try_from_rotation_vector(DVec3::new(tiny, 2.0 * tiny, -tiny)).unwrap();
        prop_assert!((small.to_rotation_vector() - DVec3::new(tiny, 2.0 * tiny, -tiny)).length() <= 1e-24 + 1e-15 * tiny.abs());
    }

    /// The change of handedness is S·M·S, an involution, and turns θ about an unmirrored
    /// axis into −θ.
    #[test]
    fn handedness_flip(rot in rotation(), t in angle()) {
        let s = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]];
        let m = rows(rot.to_matrix());
        let want = r::mul(&r::mul(&s, &m), &s);
        prop_assert!(r::max_diff(&rows(matrix::dflip_handedness(rot.to_matrix())), &want) < 1e-15);
        prop_assert!(r::max_diff(&rows(rot.flip_handedness().to_matrix()), &want) < 1e-15);
        prop_assert_eq!(rot.flip_handedness().flip_handedness(), rot);
        prop_assert!(matrix::dflip_handedness(matrix::drot_x(t)).abs_diff_eq(matrix::drot_x(-t), 1e-15));
        prop_assert!(matrix::dflip_handedness(matrix::drot_y(t)).abs_diff_eq(matrix::drot_y(-t), 1e-15));
        prop_assert!(matrix::dflip_handedness(matrix::drot_z(t)).abs_diff_eq(matrix::drot_z(t), 1e-15));
        let h = matrix::dflip_handedness_homogeneous(matrix::drot_x_homogeneous(t));
        prop_assert!(h.abs_diff_eq(matrix::drot_x_homogeneous(-t), 1e-15));
    }

    /// A chain of affine steps composes to one 3×4 that matches applying the steps in turn,
    /// and the lowered coefficients follow the documented row-major layout.
    #[test]
    fn affine_chain(rot in rotation(), s in prop::array::uniform3(0.1..3.0f64), t in point(), pivot in point(), p in point()) {
        let (s, t, pivot, p) = (v3(s), v3(t), v3(pivot), v3(p));
        let chain = DTransform::IDENTITY.then_rotate(rot).then_scale(s).then_translate(t);
        let step = rot.transform_point3(p) * s + t;
        prop_assert!((chain.transform_point3(p) - step).length() < 1e-10);
        prop_assert!((chain.transform_vector3(p) - rot.transform_point3(p) * s).length() < 1e-10);
        let c = chain.to_affine_coeffs();
        let lowered = DVec3::new(
            c[0] * p.x + c[1] * p.y + c[2] * p.z + c[3],
            c[4] * p.x + c[5] * p.y + c[6] * p.z + c[7],
            c[8] * p.x + c[9] * p.y + c[10] * p.z + c[11],
        );
        prop_assert!((lowered - step).length() < 1e-10);
        prop_assert_eq!(DTransform::try_from_rows34(c).unwrap().to_affine_coeffs(), c);
        prop_assert!(DTransform::try_from_mat4(chain.to_mat4()).unwrap().to_affine_coeffs().iter().zip(c).all(|(a, b)| (a - b).abs() < 1e-12));
        let inv = chain.inverse().unwrap();
        prop_assert!((inv.transform_point3(chain.transform_point3(p)) - p).length() < 1e-9);
        let about = rot.about_pivot(pivot);
        prop_assert!((about.transform_point3(p) - (pivot + rot.transform_point3(p - pivot))).length() < 1e-10);
        prop_assert!((rot.transform_point3_about(pivot, p) - about.transform_point3(p)).length() < 1e-10);
        prop_assert!((pivot - about.transform_point3(pivot)).length() < 1e-10);
        prop_assert_eq!((DTransform::from_rotation(rot) * DTransform::from_translation(t)).to_affine_coeffs(),
            DTransform::from_translation(t).then(DTransform::from_rotation(rot)).to_affine_coeffs());
        let srt = DTransform::from_scale_rotation_translation(s, rot, t);
        prop_assert!((srt.transform_point3(p) - rot.transform_point3(p * s) - t).length() < 1e-10);
        prop_assert!((chain.as_transform().as_dtransform().transform_point3(p) - step).length() < 1e-3);
        // The f32 chain agrees.
        let fr = rot.as_rotation();
        let fchain = Transform::IDENTITY.then_rotate(fr).then_scale(s.as_vec3()).then_translate(t.as_vec3());
        let fp: Vec3 = fchain.transform_point3(p.as_vec3());
        prop_assert!((fp.as_dvec3() - step).length() < 1e-3);
    }

    /// f32 and f64 agree on the same rotation.
    #[test]
    fn f32_matches_f64(q in quat(), p in point()) {
        let d = DRotation::try_from_quat_coeffs(q).unwrap();
        let f = Rotation::try_from_quat_coeffs(q.map(|v| v as f32)).unwrap();
        prop_assert!(f.as_drotation().angle_to(d) < 1e-6);
        let pf = f.transform_point3(v3(p).as_vec3()).as_dvec3();
        prop_assert!((pf - d.transform_point3(v3(p))).length() < 1e-4);
    }

    /// The quaternion of Euler angles is the product of the elemental quaternions of eqs.
    /// (20)–(22) in the order of eq. (24), built by the reference for every convention.
    #[test]
    fn euler_quaternion_is_product_of_elementals(i in 0..24usize, a in prop::array::uniform3(angle())) {
        let (axes, intrinsic) = r::parse_seq(SEQS[i]);
        let e = [0, 1, 2].map(|k| {
            let mut q = [(a[k] / 2.0).cos(), 0.0, 0.0, 0.0];
            q[1 + axes[k]] = (a[k] / 2.0).sin();
            q
        });
        let want = if intrinsic { r::qmul(r::qmul(e[0], e[1]), e[2]) } else { r::qmul(r::qmul(e[2], e[1]), e[0]) };
        let got = DRotation::from_euler(SEQS[i].parse().unwrap(), a).unwrap().to_quat_coeffs();
        let sign = if want[0] < 0.0 { -1.0 } else { 1.0 };
        for k in 0..4 {
            prop_assert!((got[k] - sign * want[k]).abs() < 1e-14, "{got:?} vs {want:?}");
        }
        prop_assert!(r::max_diff(&r::qmatrix(want), &r::euler_matrix(SEQS[i], a)) < 1e-14);
    }

    /// The plane: eq. (1) by hand, composition, inverse and the 2×3 lowering.
    #[test]
    fn plane_rotation_and_transform(g in angle(), h in angle(), p in prop::array::uniform2(-100.0..100.0f64), t in prop::array::uniform2(-10.0..10.0f64), s in prop::array::uniform2(0.1..3.0f64)) {
        use glam::DVec2;
        use rotbatch::{DRotation2, DTransform2};
        let (x, y) = (p[0], p[1]);
        let rg = DRotation2::from_angle(g);
        let want = DVec2::new(x * g.cos() - y * g.sin(), x * g.sin() + y * g.cos());
        prop_assert!((rg.transform_point2(DVec2::new(x, y)) - want).length() < 1e-12);
        let rh = DRotation2::from_angle(h);
        prop_assert!(((rg * rh).transform_point2(DVec2::new(x, y)) - rg.transform_point2(rh.transform_point2(DVec2::new(x, y)))).length() < 1e-11);
        prop_assert!(((rg * rg.inverse()).angle()).abs() < 1e-15);
        let a = rg.angle();
        prop_assert!(a > -PI && a <= PI && (a.sin() - g.sin()).abs() < 1e-12 && (a.cos() - g.cos()).abs() < 1e-12);
        let chain = DTransform2::from_rotation(rg).then_scale(DVec2::from_array(s)).then_translate(DVec2::from_array(t));
        let step = rg.transform_point2(DVec2::new(x, y)) * DVec2::from_array(s) + DVec2::from_array(t);
        prop_assert!((chain.transform_point2(DVec2::new(x, y)) - step).length() < 1e-11);
        let c = chain.to_affine_coeffs();
        prop_assert!((DVec2::new(c[0] * x + c[1] * y + c[2], c[3] * x + c[4] * y + c[5]) - step).length() < 1e-11);
        let inv = chain.inverse().unwrap();
        prop_assert!((inv.transform_point2(step) - DVec2::new(x, y)).length() < 1e-9);
        let piv = DVec2::from_array(t);
        prop_assert!((DTransform2::from_rotation(rg).about_pivot(piv).transform_point2(piv) - piv).length() < 1e-12);
    }
}
