//! One test per numbered equation of the paper, (1)–(26), and the Section 4 example. Each
//! test types the printed equation out by hand and checks the library against it.

use std::f64::consts::PI;

use glam::{DMat2, DMat3, DMat4, DVec2, DVec3, DVec4, Vec3};
use rotbatch::rotation::matrix;
use rotbatch::{DQuaternion, DRotation, DRotation2, DTransform2, ErrorKind, EulerSeq, Rotation};

/// Angles to try: zero, small, large, negative, beyond π.
const ANGLES: [f64; 7] = [0.0, 0.1, std::f64::consts::FRAC_PI_4, 1.9, -2.4, PI, 4.0];

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn close3(a: DVec3, b: DVec3, tol: f64) -> bool {
    (a - b).abs().max_element() <= tol
}

fn q(w: f64, x: f64, y: f64, z: f64) -> DQuaternion {
    DQuaternion::from_wxyz(w, x, y, z)
}

fn zyx() -> EulerSeq {
    "ZYX".parse().unwrap()
}

const P: DVec3 = DVec3::new(1.5, -2.0, 0.75);

/// (γ, β, α) triples for the three-angle equations.
const TRIPLES: [(f64, f64, f64); 4] =
    [(0.3, 0.2, 0.1), (-2.0, 1.2, 2.9), (1.0, -1.5, -0.7), (3.0, 0.4, -3.0)];

#[test]
fn eq01_rotation_in_the_plane() {
    for g in ANGLES {
        let (x, y) = (3.0, -1.25);
        let want = DVec2::new(x * g.cos() - y * g.sin(), x * g.sin() + y * g.cos());
        let r = DRotation2::from_angle(g);
        assert!((r.transform_point2(DVec2::new(x, y)) - want).length() < 1e-14);
        let m = DMat2::from_cols_array_2d(&[[g.cos(), g.sin()], [-g.sin(), g.cos()]]);
        assert!(r.to_mat2().abs_diff_eq(m, 1e-15));
        assert_eq!(r.to_matrix_coeffs(), [g.cos(), -g.sin(), g.sin(), g.cos()]);
    }
}

#[test]
fn eq02_homogeneous_plane_transform() {
    for g in ANGLES {
        // [[cos γ, −sin γ, 0], [sin γ, cos γ, 0], [0, 0, 1]], typed by rows.
        let rows = [g.cos(), -g.sin(), 0.0, g.sin(), g.cos(), 0.0, 0.0, 0.0, 1.0];
        let want = DMat3::from_cols_array(&rows).transpose();
        let t = DTransform2::from_rotation(DRotation2::from_angle(g));
        assert!(t.to_mat3().abs_diff_eq(want, 1e-15));
        assert!(DRotation2::from_angle(g).to_mat3().abs_diff_eq(want, 1e-15));
        // Composition with translation and scale, multiplied as 3×3 homogeneous matrices.
        let tr = DMat3::from_cols_array(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 4.0, -3.0, 1.0]);
        let sc = DMat3::from_diagonal(DVec3::new(2.0, 0.5, 1.0));
        let chain = t.then_scale(DVec2::new(2.0, 0.5)).then_translate(DVec2::new(4.0, -3.0));
        assert!(chain.to_mat3().abs_diff_eq(tr * sc * want, 1e-14));
        let p = DVec2::new(1.0, 2.0);
        let h = tr * sc * want * DVec3::new(p.x, p.y, 1.0);
        assert!((chain.transform_point2(p) - DVec2::new(h.x, h.y)).length() < 1e-14);
        let c = chain.to_affine_coeffs();
        let lowered = DVec2::new(c[0] * p.x + c[1] * p.y + c[2], c[3] * p.x + c[4] * p.y + c[5]);
        assert!((lowered - chain.transform_point2(p)).length() < 1e-14);
        assert_eq!(DTransform2::try_from_mat3(chain.to_mat3()).unwrap().to_affine_coeffs(), c);
        assert_eq!(DTransform2::try_from_rows23(c).unwrap().to_affine_coeffs(), c);
        let inv = chain.inverse().unwrap();
        assert!((inv.transform_point2(chain.transform_point2(p)) - p).length() < 1e-13);
        let about = t.about_pivot(DVec2::new(1.0, 1.0));
        assert!((about.transform_point2(DVec2::new(1.0, 1.0)) - DVec2::ONE).length() < 1e-14);
        assert!(
            (DRotation2::from_angle(g) * DRotation2::from_angle(0.3))
                .to_mat2()
                .abs_diff_eq(DRotation2::from_angle(g + 0.3).to_mat2(), 1e-14)
        );
    }
}

fn mat4_rows(r: [f64; 16]) -> DMat4 {
    DMat4::from_cols_array(&r).transpose()
}

#[test]
fn eq03_rotation_about_z() {
    for g in ANGLES {
        let (c, s) = (g.cos(), g.sin());
        let want =
            mat4_rows([c, -s, 0.0, 0.0, s, c, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(matrix::drot_z_homogeneous(g).abs_diff_eq(want, 1e-15));
        assert!(DMat4::from_mat3(matrix::drot_z(g)).abs_diff_eq(want, 1e-15));
        assert!(DRotation::from_rotation_z(g).to_mat4().abs_diff_eq(want, 1e-15));
        let h = want * DVec4::new(P.x, P.y, P.z, 1.0);
        assert!(close3(DRotation::from_rotation_z(g).transform_point3(P), h.truncate(), 1e-14));
        assert!(matrix::rot_z_homogeneous(g as f32).as_dmat4().abs_diff_eq(want, 1e-6));
    }
}

#[test]
fn eq04_rotation_about_y() {
    for b in ANGLES {
        let (c, s) = (b.cos(), b.sin());
        let want =
            mat4_rows([c, 0.0, s, 0.0, 0.0, 1.0, 0.0, 0.0, -s, 0.0, c, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(matrix::drot_y_homogeneous(b).abs_diff_eq(want, 1e-15));
        assert!(DRotation::from_rotation_y(b).to_mat4().abs_diff_eq(want, 1e-15));
        assert!(matrix::rot_y_homogeneous(b as f32).as_dmat4().abs_diff_eq(want, 1e-6));
    }
}

#[test]
fn eq05_rotation_about_x() {
    for a in ANGLES {
        let (c, s) = (a.cos(), a.sin());
        let want =
            mat4_rows([1.0, 0.0, 0.0, 0.0, 0.0, c, -s, 0.0, 0.0, s, c, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(matrix::drot_x_homogeneous(a).abs_diff_eq(want, 1e-15));
        assert!(DRotation::from_rotation_x(a).to_mat4().abs_diff_eq(want, 1e-15));
        assert!(matrix::rot_x_homogeneous(a as f32).as_dmat4().abs_diff_eq(want, 1e-6));
    }
}

#[test]
fn eq06_t_is_rz_ry_rx() {
    for (g, b, a) in TRIPLES {
        let t = matrix::drot_z(g) * matrix::drot_y(b) * matrix::drot_x(a);
        let intrinsic = DRotation::from_euler(zyx(), [g, b, a]).unwrap();
        let extrinsic = DRotation::from_euler("xyz".parse().unwrap(), [a, b, g]).unwrap();
        assert!(intrinsic.to_matrix().abs_diff_eq(t, 1e-15));
        assert!(extrinsic.to_matrix().abs_diff_eq(t, 1e-15));
        let composed = DRotation::from_rotation_z(g)
            * DRotation::from_rotation_y(b)
            * DRotation::from_rotation_x(a);
        assert!(composed.to_matrix().abs_diff_eq(t, 1e-15));
    }
}

#[test]
fn eq07_the_nine_entries_of_t() {
    for (g, b, a) in TRIPLES {
        let (ca, sa, cb, sb, cg, sg) = (a.cos(), a.sin(), b.cos(), b.sin(), g.cos(), g.sin());
        let want = [
            cb * cg,
            -ca * sg + sa * sb * cg,
            sa * sg + ca * sb * cg,
            cb * sg,
            ca * cg + sa * sb * sg,
            -sa * cg + ca * sb * sg,
            -sb,
            sa * cb,
            ca * cb,
        ];
        let got = DRotation::from_euler(zyx(), [g, b, a]).unwrap().to_matrix_coeffs();
        for k in 0..9 {
            assert!(close(got[k], want[k], 1e-15), "entry {k}: {} vs {}", got[k], want[k]);
        }
        let h = DRotation::from_euler(zyx(), [g, b, a]).unwrap().to_mat4();
        assert_eq!(h.row(3), DVec4::W);
        assert_eq!(h.col(3), DVec4::W);
    }
}

#[test]
fn eq08_definition_of_a_quaternion() {
    let (q1, q2, q3, q4) = (0.5, -1.0, 2.0, 3.5);
    let a = DQuaternion::from_wxyz(q1, q2, q3, q4);
    let b = DQuaternion::from_xyzw(q2, q3, q4, q1);
    assert_eq!(a, b);
    assert_eq!((a.w, a.x, a.y, a.z), (q1, q2, q3, q4));
    assert_eq!(a.to_wxyz(), [q1, q2, q3, q4]);
    assert_eq!(a.to_xyzw(), [q2, q3, q4, q1]);
    // q = S(q) + V(q).
    assert_eq!(a.scalar(), q1);
    assert_eq!(a.vector(), DVec3::new(q2, q3, q4));
    assert_eq!(DQuaternion::from_scalar_vector(a.scalar(), a.vector()), a);
    let manual =
        DQuaternion::ONE * q1 + DQuaternion::I * q2 + DQuaternion::J * q3 + DQuaternion::K * q4;
    assert_eq!(manual, a);
    // glam stores x, y, z, w: the conversion keeps each component in its place.
    let g = a.to_glam();
    assert_eq!((g.x, g.y, g.z, g.w), (q2, q3, q4, q1));
    assert_eq!(DQuaternion::from(g), a);
}

#[test]
fn eq09_imaginary_units() {
    let (one, i, j, k) = (DQuaternion::ONE, DQuaternion::I, DQuaternion::J, DQuaternion::K);
    for sq in [i * i, j * j, k * k, i * j * k] {
        assert_eq!(sq, -one);
    }
    assert_eq!(i * j, k);
    assert_eq!(j * i, -k);
    assert_eq!(k * i, j);
    assert_eq!(i * k, -j);
    assert_eq!(j * k, i);
    assert_eq!(k * j, -i);
}

#[test]
fn eq10_addition() {
    let (p1, p2, p3, p4) = (1.0, -2.0, 3.0, 0.5);
    let (q1, q2, q3, q4) = (-0.25, 4.0, 1.0, 2.0);
    let s = q(p1, p2, p3, p4) + q(q1, q2, q3, q4);
    assert_eq!(s, q(p1 + q1, p2 + q2, p3 + q3, p4 + q4));
    assert_eq!(q(p1, p2, p3, p4) + q(q1, q2, q3, q4), q(q1, q2, q3, q4) + q(p1, p2, p3, p4));
    assert_eq!(s - q(q1, q2, q3, q4), q(p1, p2, p3, p4));
}

#[test]
fn eq11_hamilton_product() {
    let cases = [
        ([1.0, -2.0, 3.0, 0.5], [-0.25, 4.0, 1.0, 2.0]),
        ([0.3, 0.1, -0.7, 2.0], [1.5, -1.0, 0.0, 0.25]),
    ];
    for ([p1, p2, p3, p4], [q1, q2, q3, q4]) in cases {
        let got = q(p1, p2, p3, p4) * q(q1, q2, q3, q4);
        assert!(close(got.w, p1 * q1 - p2 * q2 - p3 * q3 - p4 * q4, 1e-15));
        assert!(close(got.x, p1 * q2 + p2 * q1 + p3 * q4 - p4 * q3, 1e-15));
        assert!(close(got.y, p1 * q3 + p3 * q1 + p4 * q2 - p2 * q4, 1e-15));
        assert!(close(got.z, p1 * q4 + p4 * q1 + p2 * q3 - p3 * q2, 1e-15));
        // Not commutative; associative and distributive.
        assert_ne!(got, q(q1, q2, q3, q4) * q(p1, p2, p3, p4));
        let r = q(0.2, 0.4, -0.6, 0.8);
        let (p, qq) = (q(p1, p2, p3, p4), q(q1, q2, q3, q4));
        let lhs = (p * qq) * r;
        let rhs = p * (qq * r);
        assert!((lhs - rhs).norm() < 1e-14);
        assert!((p * (qq + r) - (p * qq + p * r)).norm() < 1e-14);
        // The Rotation product is the same Hamilton product on unit quaternions.
        let (ru, su) = (
            DRotation::try_from_quaternion(p).unwrap(),
            DRotation::try_from_quaternion(qq).unwrap(),
        );
        let prod = (p * qq).try_normalize().unwrap();
        let lib = (ru * su).to_quaternion();
        assert!((lib - prod).norm() < 1e-15 || (lib + prod).norm() < 1e-15);
    }
}

#[test]
fn eq12_conjugate() {
    let a = q(0.5, -1.0, 2.0, 3.5);
    assert_eq!(a.conjugate(), q(0.5, 1.0, -2.0, -3.5));
    // q + q̄ and q·q̄ are real.
    let s = a + a.conjugate();
    assert_eq!(s, q(1.0, 0.0, 0.0, 0.0));
    let p = a * a.conjugate();
    assert_eq!((p.x, p.y, p.z), (0.0, 0.0, 0.0));
    // Conjugation distributes over addition.
    let b = q(1.0, 2.0, -3.0, 0.25);
    assert_eq!((a + b).conjugate(), a.conjugate() + b.conjugate());
}

#[test]
fn eq13_norm() {
    let (q1, q2, q3, q4) = (0.5, -1.0, 2.0, 3.5);
    let a = q(q1, q2, q3, q4);
    let want = (q1 * q1 + q2 * q2 + q3 * q3 + q4 * q4).sqrt();
    assert!(close(a.norm(), want, 1e-15));
    assert!(close((a * a.conjugate()).w, want * want, 1e-13));
    assert!(close((a.conjugate() * a).w, want * want, 1e-13));
    // Unit quaternions: |q| = |q̄| = 1, q·q̄ = 1.
    let u = a.try_normalize().unwrap();
    assert!(u.is_unit(1e-15) && u.conjugate().is_unit(1e-15));
    assert!(((u * u.conjugate()) - DQuaternion::ONE).norm() < 1e-15);
}

#[test]
fn eq14_inverse_of_a_non_unit_quaternion() {
    let (q1, q2, q3, q4) = (0.5, -1.0, 2.0, 3.5);
    let n2 = q1 * q1 + q2 * q2 + q3 * q3 + q4 * q4;
    let inv = q(q1, q2, q3, q4).try_inverse().unwrap();
    assert!((inv - q(q1 / n2, -q2 / n2, -q3 / n2, -q4 / n2)).norm() < 1e-16);
    assert!((q(q1, q2, q3, q4) * inv - DQuaternion::ONE).norm() < 1e-15);
    assert!((inv * q(q1, q2, q3, q4) - DQuaternion::ONE).norm() < 1e-15);
    assert_eq!(DQuaternion::ZERO.try_inverse().unwrap_err().kind(), ErrorKind::InvalidQuaternion);
}

#[test]
fn eq15_vector_quaternion_is_a_vector() {
    let v = DVec3::new(1.0, -2.0, 0.5);
    let vq = DQuaternion::from_scalar_vector(0.0, v);
    assert!(vq.is_pure());
    assert_eq!(vq.vector(), v);
    assert_eq!(vq, DQuaternion::I * v.x + DQuaternion::J * v.y + DQuaternion::K * v.z);
}

#[test]
fn eq16_point_as_quaternion() {
    let p = DQuaternion::from_point(P);
    assert_eq!(p, q(0.0, P.x, P.y, P.z));
}

#[test]
fn eq17_product_of_vector_quaternions() {
    let (p2, p3, p4) = (1.0, -2.0, 0.5);
    let (q2, q3, q4) = (0.25, 3.0, -1.5);
    let want =
        q(-(p2 * q2 + p3 * q3 + p4 * q4), p3 * q4 - p4 * q3, p4 * q2 - p2 * q4, p2 * q3 - p3 * q2);
    let (pv, qv) = (DVec3::new(p2, p3, p4), DVec3::new(q2, q3, q4));
    assert_eq!(DQuaternion::vector_product(pv, qv), want);
    assert_eq!(DQuaternion::from_point(pv) * DQuaternion::from_point(qv), want);
    assert_eq!(
        DQuaternion::vector_product(pv, qv),
        DQuaternion::from_scalar_vector(-pv.dot(qv), pv.cross(qv))
    );
}

#[test]
fn eq18_unit_quaternion_of_an_axis_and_angle() {
    // q = cos θ + n·sin θ turns by 2θ about n.
    let n = DVec3::new(1.0, 2.0, -2.0) / 3.0;
    for theta in [0.1, 0.6, 1.4] {
        let r = DRotation::try_from_axis_angle(n, 2.0 * theta).unwrap();
        let want = q(theta.cos(), n.x * theta.sin(), n.y * theta.sin(), n.z * theta.sin());
        assert!((r.to_quaternion() - want).norm() < 1e-15);
        let (axis, angle) = r.to_axis_angle();
        assert!((axis - n).length() < 1e-15 && close(angle, 2.0 * theta, 1e-15));
    }
}

#[test]
fn eq19_rotation_operator() {
    let rot = DRotation::from_euler(zyx(), [0.4, -0.9, 2.2]).unwrap();
    let qq = rot.to_quaternion();
    let s = qq * DQuaternion::from_point(P) * qq.conjugate();
    assert!(close(s.w, 0.0, 1e-15));
    assert!(close3(s.vector(), rot.transform_point3(P), 1e-14));
    assert_eq!(qq.sandwich(P), s);
    // A non-unit quaternion scales by |q|²; the Rotation normalizes it first.
    let big = qq * 2.0;
    assert!(close3(big.sandwich(P).vector(), rot.transform_point3(P) * 4.0, 1e-13));
    assert!(close3(
        DRotation::try_from_quaternion(big).unwrap().transform_point3(P),
        rot.transform_point3(P),
        1e-14
    ));
}

/// The half-angle factors of eqs. (20)–(22).
fn half(t: f64) -> (f64, f64) {
    ((t / 2.0).cos(), (t / 2.0).sin())
}

#[test]
fn eq20_operator_about_z() {
    let (x, y, z) = (P.x, P.y, P.z);
    for g in ANGLES {
        let (c, s) = half(g);
        let want = DVec3::new(
            x * (c * c - s * s) - 2.0 * y * s * c,
            y * (c * c - s * s) + 2.0 * x * s * c,
            z * (c * c + s * s),
        );
        let r = DRotation::from_rotation_z(g);
        assert!(close3(r.transform_point3(P), want, 1e-14));
        assert!((r.to_quaternion() - q(c, 0.0, 0.0, s)).norm() < 1e-16);
        assert!(close3(r.to_quaternion().sandwich(P).vector(), want, 1e-14));
    }
}

#[test]
fn eq21_operator_about_y() {
    let (x, y, z) = (P.x, P.y, P.z);
    for b in ANGLES {
        let (c, s) = half(b);
        let want = DVec3::new(
            x * (c * c - s * s) + 2.0 * z * s * c,
            y * (c * c + s * s),
            z * (c * c - s * s) - 2.0 * x * s * c,
        );
        let r = DRotation::from_rotation_y(b);
        assert!(close3(r.transform_point3(P), want, 1e-14));
        assert!((r.to_quaternion() - q(c, 0.0, s, 0.0)).norm() < 1e-16);
    }
}

#[test]
fn eq22_operator_about_x() {
    let (x, y, z) = (P.x, P.y, P.z);
    for a in ANGLES {
        let (c, s) = half(a);
        let want = DVec3::new(
            x * (c * c + s * s),
            y * (c * c - s * s) - 2.0 * z * s * c,
            z * (c * c - s * s) + 2.0 * y * s * c,
        );
        let r = DRotation::from_rotation_x(a);
        assert!(close3(r.transform_point3(P), want, 1e-14));
        assert!((r.to_quaternion() - q(c, s, 0.0, 0.0)).norm() < 1e-16);
    }
}

#[test]
fn eq23_composition_of_operators() {
    let q1 = DRotation::try_from_axis_angle(DVec3::new(1.0, 1.0, 0.0), 0.8).unwrap();
    let q2 = DRotation::try_from_axis_angle(DVec3::new(0.0, -1.0, 3.0), 2.1).unwrap();
    // R_q2(R_q1(p)) = (q2·q1)·p·(q̄1·q̄2) = R_(q2·q1)(p).
    let seq = q2.transform_point3(q1.transform_point3(P));
    assert!(close3((q2 * q1).transform_point3(P), seq, 1e-14));
    assert!(close3(q1.then(q2).transform_point3(P), seq, 1e-14));
    let (a, b) = (q1.to_quaternion(), q2.to_quaternion());
    let sandwich = (b * a) * DQuaternion::from_point(P) * (a.conjugate() * b.conjugate());
    assert!(close3(sandwich.vector(), seq, 1e-14));
    assert!(((b * a).conjugate() - a.conjugate() * b.conjugate()).norm() < 1e-16);
}

#[test]
fn eq24_compound_operator_zyx() {
    for (g, b, a) in TRIPLES {
        let qz = q((g / 2.0).cos(), 0.0, 0.0, (g / 2.0).sin());
        let qy = q((b / 2.0).cos(), 0.0, (b / 2.0).sin(), 0.0);
        let qx = q((a / 2.0).cos(), (a / 2.0).sin(), 0.0, 0.0);
        let compound = qz * qy * qx;
        // The conjugate of a product reverses its factors: conj(qz·qy·qx) = q̄x·q̄y·q̄z. The
        // right-hand factor of eq. (24) as printed, q̄z·q̄y·q̄x, is that only when the factors
        // commute; the "conjugated compound quaternion" printed after it is the true one.
        let conj = qx.conjugate() * qy.conjugate() * qz.conjugate();
        assert!((conj - compound.conjugate()).norm() < 1e-15);
        let printed_order = qz.conjugate() * qy.conjugate() * qx.conjugate();
        assert!((printed_order - conj).norm() > 1e-3, "the printed order differs in general");
        let rotated = compound * DQuaternion::from_point(P) * conj;
        let lib = DRotation::from_euler(zyx(), [g, b, a]).unwrap();
        assert!(close(rotated.w, 0.0, 1e-14));
        assert!(close3(rotated.vector(), lib.transform_point3(P), 1e-14));
        let lq = lib.to_quaternion();
        assert!((lq - compound).norm() < 1e-15 || (lq + compound).norm() < 1e-15);
    }
}

/// a, b, c, d of eq. (25), typed from the paper.
fn abcd(alpha: f64, beta: f64, gamma: f64) -> (f64, f64, f64, f64) {
    let (ca, sa) = ((alpha / 2.0).cos(), (alpha / 2.0).sin());
    let (cb, sb) = ((beta / 2.0).cos(), (beta / 2.0).sin());
    let (cg, sg) = ((gamma / 2.0).cos(), (gamma / 2.0).sin());
    let a = sa * cb * cg - ca * sb * sg;
    let b = ca * sb * cg + sa * cb * sg;
    let c = ca * cb * sg - sa * sb * cg;
    let d = ca * cb * cg + sa * sb * sg;
    (a, b, c, d)
}

#[test]
fn eq25_compound_quaternion() {
    for (g, b, al) in TRIPLES {
        let (a, bb, c, d) = abcd(al, b, g);
        let got = DRotation::from_euler(zyx(), [g, b, al]).unwrap().to_quat_coeffs();
        let sign = if d < 0.0 { -1.0 } else { 1.0 }; // to_quat_coeffs is canonical (w ≥ 0)
        let want = [d * sign, a * sign, bb * sign, c * sign];
        for k in 0..4 {
            assert!(close(got[k], want[k], 1e-15), "{k}: {got:?} vs {want:?}");
        }
        // The conjugated compound quaternion.
        let conj = DRotation::from_euler(zyx(), [g, b, al]).unwrap().inverse().to_quaternion();
        let wantc = q(d, -a, -bb, -c);
        assert!((conj - wantc).norm() < 1e-15 || (conj + wantc).norm() < 1e-15);
    }
}

#[test]
fn eq26_general_operator() {
    let (x, y, z) = (P.x, P.y, P.z);
    for (g, b, al) in TRIPLES {
        let (a, bb, c, d) = abcd(al, b, g);
        let want = DVec3::new(
            x * (a * a - bb * bb - c * c + d * d)
                + 2.0 * y * (a * bb - c * d)
                + 2.0 * z * (bb * d + a * c),
            2.0 * x * (a * bb + c * d)
                + y * (-a * a + bb * bb - c * c + d * d)
                + 2.0 * z * (bb * c - a * d),
            2.0 * x * (a * c - bb * d)
                + 2.0 * y * (bb * c + a * d)
                + z * (-a * a - bb * bb + c * c + d * d),
        );
        let r = DRotation::from_euler(zyx(), [g, b, al]).unwrap();
        assert!(close3(r.transform_point3(P), want, 1e-14));
        assert!(close3(r.to_matrix() * P, want, 1e-14));
        let m = r.to_matrix_coeffs();
        let lowered = DVec3::new(
            m[0] * x + m[1] * y + m[2] * z,
            m[3] * x + m[4] * y + m[5] * z,
            m[6] * x + m[7] * y + m[8] * z,
        );
        assert!(close3(lowered, want, 1e-14));
        // And it is the T of eq. (7).
        let t = matrix::drot_z(g) * matrix::drot_y(b) * matrix::drot_x(al);
        assert!(close3(t * P, want, 1e-14));
    }
}

/// Section 4: B(200, 0, 0) and C(100, 100, 0) turned by γ = 10.02895° about z.
#[test]
fn section4_example() {
    let gamma = 10.02895_f64.to_radians();
    let (b, c) = (DVec3::new(200.0, 0.0, 0.0), DVec3::new(100.0, 100.0, 0.0));
    // The paper prints 0.98472 and 0.174146 for cos γ and sin γ.
    assert!(close(gamma.cos(), 0.98472, 5e-6) && close(gamma.sin(), 0.174146, 5e-7));

    // Active, right-handed (eq. 3), by matrix and by the quaternion operator (eqs. 20, 26).
    let m = matrix::drot_z(gamma);
    let r = DRotation::from_rotation_z(gamma);
    let general = DRotation::from_euler(zyx(), [gamma, 0.0, 0.0]).unwrap();
    for bp in [m * b, r.transform_point3(b), general.transform_point3(b)] {
        assert!(close(bp.x, 196.944, 5e-4) && close(bp.y, 34.8292, 5e-5) && bp.z == 0.0, "{bp}");
    }
    for cp in [m * c, r.transform_point3(c), general.transform_point3(c)] {
        assert!(close(cp.x, 81.0574, 5e-5) && close(cp.y, 115.887, 5e-4) && cp.z == 0.0, "{cp}");
    }
    // f32 gives the same to the printed precision.
    let f = Rotation::from_rotation_z(10.02895_f32.to_radians());
    let bf = f.transform_point3(Vec3::new(200.0, 0.0, 0.0));
    assert!((bf.x - 196.944).abs() < 1e-3 && (bf.y - 34.8292).abs() < 1e-3);

    // Passive (the frame turns, points stay): the inverse rotation.
    let bp = r.inverse().transform_point3(b);
    let cp = r.inverse().transform_point3(c);
    assert!(close(bp.x, 196.944, 5e-4) && close(bp.y, -34.8292, 5e-5));
    assert!(close(cp.x, 115.887, 5e-4) && close(cp.y, 81.0574, 5e-5), "{cp}");

    // What the paper prints: B′ = (196.944, −34.8292) equals the passive result; C′ =
    // (81.0574, −115.887) matches neither the active nor the passive one. Both printed
    // values are the active result with the sign of y′ flipped.
    let (paper_b, paper_c) =
        (DVec3::new(196.944, -34.8292, 0.0), DVec3::new(81.0574, -115.887, 0.0));
    assert!(close3(bp, paper_b, 5e-4));
    assert!(!close3(m * b, paper_b, 1.0));
    assert!(!close3(m * c, paper_c, 1.0) && !close3(cp, paper_c, 1.0));
    let flip_y = DVec3::new(1.0, -1.0, 1.0);
    assert!(close3(m * b * flip_y, paper_b, 5e-4) && close3(m * c * flip_y, paper_c, 5e-4));
}
