//! Every class of bad input gives a clear `Error` of the right kind: never a panic, never
//! a silent NaN.

use glam::{DMat3, DMat4, DVec3, DVec4, Mat3, Vec3};
use rotbatch::{
    DQuaternion, DRotation, DRotation2, DTransform, DTransform2, ErrorKind, EulerSeq, Quaternion,
    Rotation, Rotation2, Transform,
};

const BAD: [f64; 3] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

#[test]
fn bad_quaternions() {
    let e = DRotation::try_from_wxyz(0.0, 0.0, 0.0, 0.0).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidQuaternion);
    assert!(e.to_string().contains("zero quaternion"), "{e}");
    assert_eq!(
        Rotation::try_from_xyzw(0.0, 0.0, 0.0, 0.0).unwrap_err().kind(),
        ErrorKind::InvalidQuaternion
    );
    for bad in BAD {
        for k in 0..4 {
            let mut q = [0.5; 4];
            q[k] = bad;
            let e = DRotation::try_from_quat_coeffs(q).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::InvalidQuaternion, "{q:?}");
            assert!(e.to_string().contains("not finite"), "{e}");
            assert!(DRotation::try_from_wxyz(q[0], q[1], q[2], q[3]).is_err());
            assert!(DRotation::try_from_xyzw(q[0], q[1], q[2], q[3]).is_err());
            let f = q.map(|v| v as f32);
            assert!(Rotation::try_from_quat_coeffs(f).is_err());
            assert!(
                Rotation::try_from_quaternion(Quaternion::from_wxyz(f[0], f[1], f[2], f[3]))
                    .is_err()
            );
            assert_eq!(
                DQuaternion::from_wxyz(q[0], q[1], q[2], q[3]).try_inverse().unwrap_err().kind(),
                ErrorKind::InvalidQuaternion
            );
            assert!(DQuaternion::from_wxyz(q[0], q[1], q[2], q[3]).try_normalize().is_err());
        }
    }
    assert!(DQuaternion::ZERO.try_inverse().is_err());
    assert!(DQuaternion::ZERO.try_normalize().is_err());
    // Non-unit is normalized by the lenient constructors and refused by the strict one.
    let r = DRotation::try_from_wxyz(2.0, 0.0, 0.0, 0.0).unwrap();
    assert_eq!(r.to_quat_coeffs(), [1.0, 0.0, 0.0, 0.0]);
    let e = DRotation::try_from_unit_wxyz(2.0, 0.0, 0.0, 0.0).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidQuaternion);
    assert!(e.to_string().contains("norm 2"), "{e}");
    assert!(DRotation::try_from_unit_wxyz(1.0 + 1e-12, 0.0, 0.0, 0.0).is_ok());
    assert!(Rotation::try_from_unit_wxyz(0.0, 0.0, 0.0, 0.0).is_err());
    // Tiny and huge but finite quaternions still normalize.
    let t = DRotation::try_from_wxyz(1e-300, 0.0, 1e-300, 0.0).unwrap();
    assert!((t.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    assert!(DRotation::try_from_wxyz(1e300, 1e300, 0.0, 0.0).is_ok());
}

#[test]
fn bad_matrices() {
    for bad in BAD {
        let mut m = DMat3::IDENTITY.to_cols_array();
        m[4] = bad;
        let e = DRotation::try_from_matrix(DMat3::from_cols_array(&m)).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::NonFinite);
        assert!(e.to_string().contains("component 4"), "{e}");
        assert_eq!(
            DRotation::from_matrix_orthonormalized(DMat3::from_cols_array(&m)).unwrap_err().kind(),
            ErrorKind::NonFinite
        );
        assert_eq!(DRotation::try_from_matrix_coeffs(m).unwrap_err().kind(), ErrorKind::NonFinite);
    }
    // Not orthonormal (a scale), a reflection, a shear.
    let e = DRotation::try_from_matrix(DMat3::IDENTITY * 1.01).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotARotation);
    assert!(e.to_string().contains("not orthonormal"), "{e}");
    let refl = DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0));
    let e = DRotation::try_from_matrix(refl).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotARotation);
    assert!(e.to_string().contains("reflection"), "{e}");
    assert_eq!(
        Rotation::try_from_matrix(Mat3::from_diagonal(Vec3::new(-1.0, 1.0, 1.0)))
            .unwrap_err()
            .kind(),
        ErrorKind::NotARotation
    );
    assert_eq!(
        DRotation::from_matrix_orthonormalized(refl).unwrap_err().kind(),
        ErrorKind::NotARotation
    );
    assert_eq!(
        DRotation::from_matrix_orthonormalized(DMat3::ZERO).unwrap_err().kind(),
        ErrorKind::NotARotation
    );
    let singular = DMat3::from_cols(DVec3::X, DVec3::X, DVec3::Z);
    assert_eq!(
        DRotation::from_matrix_orthonormalized(singular).unwrap_err().kind(),
        ErrorKind::NotARotation
    );
    let shear = DMat3::from_cols(DVec3::X, DVec3::new(0.1, 1.0, 0.0), DVec3::Z);
    assert_eq!(DRotation::try_from_matrix(shear).unwrap_err().kind(), ErrorKind::NotARotation);
    // Within the stated tolerance is accepted.
    let nearly = DMat3::IDENTITY * (1.0 + 0.25 * DRotation::MATRIX_TOLERANCE);
    assert!(DRotation::try_from_matrix(nearly).is_ok());
    assert!(
        Rotation::try_from_matrix(Mat3::IDENTITY * (1.0 + 0.25 * Rotation::MATRIX_TOLERANCE))
            .is_ok()
    );
}

#[test]
fn bad_angles_and_axes() {
    let seq: EulerSeq = "ZYX".parse().unwrap();
    for bad in BAD {
        for k in 0..3 {
            let mut a = [0.1; 3];
            a[k] = bad;
            let e = DRotation::from_euler(seq, a).unwrap_err();
            assert_eq!(e.kind(), ErrorKind::NonFinite);
            assert!(
                e.to_string().contains(&format!("component {k}")) && e.to_string().contains("ZYX"),
                "{e}"
            );
            assert_eq!(
                DRotation::from_euler_degrees(seq, a).unwrap_err().kind(),
                ErrorKind::NonFinite
            );
            assert!(Rotation::from_euler(seq, a.map(|v| v as f32)).is_err());
            let v = DVec3::from_array(a);
            assert_eq!(
                DRotation::try_from_axis_angle(v, 0.3).unwrap_err().kind(),
                ErrorKind::NonFinite
            );
            assert_eq!(
                DRotation::try_from_rotation_vector(v).unwrap_err().kind(),
                ErrorKind::NonFinite
            );
        }
        assert_eq!(
            DRotation::try_from_axis_angle(DVec3::X, bad).unwrap_err().kind(),
            ErrorKind::NonFinite
        );
        assert_eq!(DRotation2::try_from_angle(bad).unwrap_err().kind(), ErrorKind::NonFinite);
        assert!(Rotation2::try_from_angle(bad as f32).is_err());
    }
    let e = DRotation::try_from_axis_angle(DVec3::ZERO, 1.0).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidArgument);
    assert!(e.to_string().contains("zero vector"), "{e}");
    assert!(Rotation::try_from_axis_angle(Vec3::ZERO, 1.0).is_err());
    // A rotation vector whose length overflows.
    assert_eq!(
        DRotation::try_from_rotation_vector(DVec3::splat(f64::MAX)).unwrap_err().kind(),
        ErrorKind::NonFinite
    );
    assert_eq!(DRotation::try_from_rotation_vector(DVec3::ZERO).unwrap(), DRotation::IDENTITY);
}

#[test]
fn bad_sequence_strings() {
    for s in [
        "", "X", "XY", "XYZX", "zyX", "Xyz", "XXY", "xyy", "ZZZ", "abc", "XYW", "x y", "ΧΥΖ",
        "zyx ",
    ] {
        let e = s.parse::<EulerSeq>().unwrap_err();
        assert_eq!(e.kind(), ErrorKind::InvalidSequence, "{s:?}");
        let msg = e.to_string();
        assert!(msg.contains(&format!("{s:?}")), "message must name the input: {msg}");
        assert!(msg.contains("expected"), "message must say what is expected: {msg}");
    }
    // Repeats that are not adjacent are the proper Euler sequences, and valid.
    assert!("XYX".parse::<EulerSeq>().is_ok());
    use rotbatch::Axis;
    assert_eq!(
        EulerSeq::intrinsic([Axis::X, Axis::X, Axis::Y]).unwrap_err().kind(),
        ErrorKind::InvalidSequence
    );
    assert_eq!(
        EulerSeq::extrinsic([Axis::X, Axis::Y, Axis::Y]).unwrap_err().kind(),
        ErrorKind::InvalidSequence
    );
    assert_eq!(EulerSeq::extrinsic([Axis::X, Axis::Y, Axis::Z]).unwrap().to_string(), "xyz");
}

#[test]
fn bad_affine_input() {
    let mut m = DMat4::IDENTITY;
    m.x_axis.w = 0.5; // bottom row (0.5, 0, 0, 1): projective
    let e = DTransform::try_from_mat4(m).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NotARotation);
    assert!(e.to_string().contains("bottom row"), "{e}");
    let mut w = DMat4::IDENTITY;
    w.w_axis = DVec4::new(1.0, 2.0, 3.0, 2.0);
    assert!(DTransform::try_from_mat4(w).is_err());
    let mut n = DMat4::IDENTITY;
    n.y_axis.y = f64::NAN;
    assert_eq!(DTransform::try_from_mat4(n).unwrap_err().kind(), ErrorKind::NonFinite);
    let mut rows = [0.0; 12];
    rows[0] = 1.0;
    rows[7] = f64::INFINITY;
    let e = DTransform::try_from_rows34(rows).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NonFinite);
    assert!(e.to_string().contains("component 7"), "{e}");
    let flat = DTransform::from_scale(DVec3::new(1.0, 0.0, 1.0));
    assert_eq!(flat.inverse().unwrap_err().kind(), ErrorKind::InvalidArgument);
    assert!(Transform::from_scale(Vec3::ZERO).inverse().is_err());
    assert!(DTransform2::from_scale(glam::DVec2::new(0.0, 1.0)).inverse().is_err());
    let mut h = DMat3::IDENTITY;
    h.x_axis.z = 1.0;
    assert_eq!(DTransform2::try_from_mat3(h).unwrap_err().kind(), ErrorKind::InvalidArgument);
    assert_eq!(
        DTransform2::try_from_rows23([0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]).unwrap_err().kind(),
        ErrorKind::NonFinite
    );
}
