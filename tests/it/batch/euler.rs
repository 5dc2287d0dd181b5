//! Euler angles ↔ quaternion batches for all 24 conventions, and the gimbal-lock mask.

use super::{LENS, all_seqs, euler_mat64, mat_dist, quat_mat64, sample_quats};
use proptest::prelude::*;
use rotbatch::ErrorKind;
use rotbatch::batch::{self, AngleUnit, EulerSeq, QuatBatch, QuatBatchRef};
use std::f64::consts::{FRAC_PI_2, PI};

fn angle_triple() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-4.0f64..4.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Euler → quaternion matches the product of elementary rotation matrices, every convention.
    #[test]
    fn from_euler_matches_matrix_reference(ang in prop::collection::vec(angle_triple(), 1..20)) {
        for seq in all_seqs() {
            let q = QuatBatch::<f64>::from_euler(seq, &ang).unwrap();
            let a32: Vec<[f32; 3]> = ang.iter().map(|a| a.map(|x| x as f32)).collect();
            let q32 = QuatBatch::<f32>::from_euler(seq, &a32).unwrap();
            let deg: Vec<[f64; 3]> = ang.iter().map(|a| a.map(f64::to_degrees)).collect();
            let qd = QuatBatch::<f64>::from_euler_degrees(seq, &deg).unwrap();
            let m = q.to_matrices();
            for (i, a) in ang.iter().enumerate() {
                let want = euler_mat64(seq, *a);
                let got = q.get(i).unwrap();
                prop_assert!((got.iter().map(|c| c * c).sum::<f64>() - 1.0).abs() < 1e-14);
                prop_assert!(mat_dist(&quat_mat64(got), &want) < 1e-14, "{seq} {a:?}");
                let g32 = q32.get(i).unwrap().map(f64::from);
                prop_assert!(mat_dist(&quat_mat64(g32), &want) < 3e-6, "{seq} {a:?}");
                prop_assert!(mat_dist(&quat_mat64(qd.get(i).unwrap()), &want) < 1e-13);
                let mi = m.get(i).unwrap();
                let mi = [[mi[0], mi[1], mi[2]], [mi[3], mi[4], mi[5]], [mi[6], mi[7], mi[8]]];
                prop_assert!(mat_dist(&mi, &want) < 1e-14);
            }
        }
    }

    /// Quaternion → Euler → quaternion is the same rotation, angles are in range, and away
    /// from the singularities the mask is clear.
    #[test]
    fn to_euler_round_trips(seed in 0u64..1000, n in 0usize..40) {
        let q = sample_quats(n, seed);
        for seq in all_seqs() {
            let e = q.to_euler(seq, AngleUnit::Radians);
            prop_assert_eq!(e.len(), n);
            let back = QuatBatch::from_euler(seq, &(0..n).map(|i| e.get(i).unwrap()).collect::<Vec<_>>()).unwrap();
            let mid = e.angles()[1];
            for i in 0..n {
                let a = e.get(i).unwrap();
                let (m0, m1) = (quat_mat64(q.get(i).unwrap()), quat_mat64(back.get(i).unwrap()));
                // Conditioning near a lock scales the error by 1/distance; random samples are
                // far from it with overwhelming probability.
                prop_assert!(mat_dist(&m0, &m1) < 1e-9, "{seq} {a:?}");
                prop_assert!(a[0].abs() <= PI && a[2].abs() <= PI);
                if seq.is_proper() {
                    prop_assert!((0.0..=PI).contains(&mid[i]));
                } else {
                    prop_assert!(mid[i].abs() <= FRAC_PI_2 + 1e-15);
                }
                let dist = if seq.is_proper() { mid[i].min(PI - mid[i]) } else { FRAC_PI_2 - mid[i].abs() };
                prop_assert_eq!(e.locked()[i], dist <= batch::gimbal_threshold::<f64>());
            }
            // f32 agrees with f64 through the rotation it describes.
            let q32 = super::quats_f32(&q);
            let e32 = q32.to_euler(seq, AngleUnit::Radians);
            for i in 0..n {
                let a = e32.get(i).unwrap().map(f64::from);
                let m = euler_mat64(seq, a);
                prop_assert!(mat_dist(&m, &quat_mat64(q.get(i).unwrap())) < 1e-4, "{seq} {a:?}");
            }
        }
    }
}

/// At the singular middle angles the mask is set, the third angle is zero, and the angles
/// still reproduce the rotation; just outside the threshold the mask is clear.
#[test]
fn gimbal_mask_at_singularities() {
    for seq in all_seqs() {
        let singular: &[f64] = if seq.is_proper() { &[0.0, PI] } else { &[FRAC_PI_2, -FRAC_PI_2] };
        for &s in singular {
            let mut ang = Vec::new();
            for (a, c) in [(0.3, -1.1), (2.9, 0.4), (-2.0, -2.5), (0.0, 0.0)] {
                ang.push([a, s, c]);
            }
            let q = QuatBatch::<f64>::from_euler(seq, &ang).unwrap();
            let e = q.to_euler(seq, AngleUnit::Radians);
            for (i, a) in ang.iter().enumerate() {
                assert!(e.locked()[i], "{seq} {a:?}");
                let got = e.get(i).unwrap();
                assert_eq!(got[2], 0.0, "{seq}: third angle is zeroed at a lock");
                let d = mat_dist(&euler_mat64(seq, got), &euler_mat64(seq, *a));
                assert!(d < 1e-12, "{seq} {a:?} -> {got:?}: {d}");
            }
            // f32, where the singular angle itself is rounded.
            let a32: Vec<[f32; 3]> = ang.iter().map(|a| a.map(|x| x as f32)).collect();
            let e32 =
                QuatBatch::<f32>::from_euler(seq, &a32).unwrap().to_euler(seq, AngleUnit::Radians);
            assert!(e32.locked().iter().all(|&l| l), "{seq} f32 at {s}");
            for (i, a) in ang.iter().enumerate() {
                let got = e32.get(i).unwrap().map(f64::from);
                assert!(mat_dist(&euler_mat64(seq, got), &euler_mat64(seq, *a)) < 2e-3);
            }
            // Twice the threshold away: not locked.
            let off = 2.0 * batch::gimbal_threshold::<f64>();
            let toward = if s > 0.0 { -off } else { off };
            let near = [[0.3, s + toward, -1.1]];
            let e =
                QuatBatch::<f64>::from_euler(seq, &near).unwrap().to_euler(seq, AngleUnit::Radians);
            assert!(!e.locked()[0], "{seq} at {s} + {toward}");
            let d = mat_dist(&euler_mat64(seq, e.get(0).unwrap()), &euler_mat64(seq, near[0]));
            assert!(d < 1e-7, "{seq}: {d}");
        }
    }
}

#[test]
fn known_values_and_degrees() {
    // Intrinsic ZYX (yaw, pitch, roll) 90° yaw: a quarter turn about z.
    let zyx: EulerSeq = "ZYX".parse().unwrap();
    let q = QuatBatch::<f64>::from_euler_degrees(zyx, &[[90.0, 0.0, 0.0]]).unwrap();
    let h = 0.5f64.sqrt();
    let g = q.get(0).unwrap();
    assert!((g[0] - h).abs() < 1e-15 && (g[3] - h).abs() < 1e-15 && g[1] == 0.0 && g[2] == 0.0);
    let e = q.to_euler(zyx, AngleUnit::Degrees).get(0).unwrap();
    assert!((e[0] - 90.0).abs() < 1e-12 && e[1].abs() < 1e-12 && e[2].abs() < 1e-12);
    // Extrinsic xyz with (a, b, c) is intrinsic ZYX with (c, b, a).
    let xyz: EulerSeq = "xyz".parse().unwrap();
    let a = [[0.1, 0.2, 0.3]];
    let p = QuatBatch::<f64>::from_euler(xyz, &a).unwrap().get(0).unwrap();
    let r = QuatBatch::<f64>::from_euler(zyx, &[[0.3, 0.2, 0.1]]).unwrap().get(0).unwrap();
    assert!(p.iter().zip(&r).all(|(x, y)| (x - y).abs() < 1e-16));
}

#[test]
fn slice_forms_tails_and_errors() {
    let seq: EulerSeq = "zxz".parse().unwrap();
    for &n in LENS {
        let q = sample_quats(n, 77 + n as u64);
        let mut out: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; n]);
        let mut locked = vec![true; n];
        let [o0, o1, o2] = &mut out;
        batch::quat_to_euler_into(q.as_ref(), seq, AngleUnit::Radians, [o0, o1, o2], &mut locked)
            .unwrap();
        // Every tier: the tier conversion agrees with the plain loop and with the input.
        let flat: Vec<[f64; 3]> = (0..n).map(|i| [out[0][i], out[1][i], out[2][i]]).collect();
        let plain = QuatBatch::from_euler(seq, &flat).unwrap();
        for e in &super::engines() {
            let mut back = QuatBatch::identity(n);
            batch::euler_to_quat_into(
                e,
                seq,
                AngleUnit::Radians,
                [&out[0], &out[1], &out[2]],
                back.as_mut(),
            )
            .unwrap();
            for i in 0..n {
                let (b, q) = (back.get(i).unwrap(), q.get(i).unwrap());
                let d = mat_dist(&quat_mat64(q), &quat_mat64(b));
                assert!(d < 1e-9, "{} n = {n}, i = {i}", e.tier());
                let p = plain.get(i).unwrap();
                assert!(b.iter().zip(&p).all(|(x, y)| (x - y).abs() < 1e-15), "{}", e.tier());
            }
        }
    }
    // Angles past the vectorized sine's range fall back to the library, still exact.
    let big = [vec![1e6f32, 0.5], vec![-2e5, 0.25], vec![9000.0, 0.0]];
    let mut out = QuatBatch::<f32>::identity(2);
    let eng = rotbatch::Engine::best();
    batch::euler_to_quat_into(
        &eng,
        seq,
        AngleUnit::Radians,
        [&big[0], &big[1], &big[2]],
        out.as_mut(),
    )
    .unwrap();
    for i in 0..2 {
        let a = [0, 1, 2].map(|k| f64::from(big[k][i]));
        let d =
            mat_dist(&quat_mat64(out.get(i).unwrap().map(f64::from)), &super::euler_mat64(seq, a));
        assert!(d < 1e-5, "{i}: {d}");
    }
    let mut out = QuatBatch::<f32>::identity(2);
    let e = batch::euler_to_quat_into(
        &eng,
        seq,
        AngleUnit::Degrees,
        [&[0.0, 1.0], &[0.0, f32::NAN], &[0.0, 0.0]],
        out.as_mut(),
    )
    .unwrap_err();
    assert_eq!((e.kind(), e.index()), (ErrorKind::NonFinite, Some(1)));
    assert_eq!(out.get(0), Some([1.0, 0.0, 0.0, 0.0]), "nothing written on error");
    let e = QuatBatch::<f32>::from_euler(seq, &[[0.0, f32::INFINITY, 0.0]]).unwrap_err();
    assert_eq!(e.index(), Some(0));
    let (w, x) = ([1.0f32; 3], [0.0f32; 3]);
    let v = QuatBatchRef::new(&w, &x, &x, &x).unwrap();
    let mut short = vec![0.0f32; 2];
    let (mut b, mut c) = (vec![0.0f32; 3], vec![0.0f32; 3]);
    let mut l = vec![false; 3];
    let e =
        batch::quat_to_euler_into(v, seq, AngleUnit::Radians, [&mut short, &mut b, &mut c], &mut l)
            .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::LengthMismatch);
}

#[test]
fn axis_angle_and_rotation_vectors() {
    let axes = [[0.0, 0.0, 2.0], [1.0, 1.0, 0.0], [1e-30, 0.0, 0.0], [3e200, 4e200, 0.0]];
    let angles = [FRAC_PI_2, 1.0, -0.5, 2.0];
    let q = QuatBatch::<f64>::from_axis_angle(&axes, &angles).unwrap();
    for i in 0..axes.len() {
        let big = axes[i].iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let u = axes[i].map(|c| c / big);
        let len = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        let (s, c) = (angles[i] / 2.0).sin_cos();
        let want = [c, u[0] / len * s, u[1] / len * s, u[2] / len * s];
        let got = q.get(i).unwrap();
        assert!(got.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-15), "{i}");
    }
    let rv: Vec<[f64; 3]> = (0..4)
        .map(|i| {
            let big = axes[i].iter().fold(0.0f64, |m, c| m.max(c.abs()));
            let u = axes[i].map(|c| c / big);
            let len = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            u.map(|c| c / len * angles[i])
        })
        .collect();
    let r = QuatBatch::<f64>::from_rotation_vectors(&rv).unwrap();
    for i in 0..4 {
        let (a, b) = (r.get(i).unwrap(), q.get(i).unwrap());
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-15), "{i}");
    }
    // Tiny rotation vectors use the series: still exact, never 0/0.
    let t =
        QuatBatch::<f32>::from_rotation_vectors(&[[0.0; 3], [1e-6, 0.0, 0.0], [1e-3, 0.0, 0.0]])
            .unwrap();
    assert_eq!(t.get(0), Some([1.0, 0.0, 0.0, 0.0]));
    assert!((t.get(1).unwrap()[1] - 5e-7).abs() < 1e-13);
    assert!((t.get(2).unwrap()[1] - (5e-4f64).sin() as f32).abs() < 1e-10);
    let e =
        QuatBatch::<f32>::from_axis_angle(&[[1.0, 0.0, 0.0], [0.0; 3]], &[1.0, 1.0]).unwrap_err();
    assert_eq!((e.kind(), e.index()), (ErrorKind::InvalidArgument, Some(1)));
    let e = QuatBatch::<f32>::from_axis_angle(&[[1.0, 0.0, 0.0]], &[f32::NAN]).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NonFinite);
    let e = QuatBatch::<f32>::from_axis_angle(&[[1.0, 0.0, 0.0]], &[]).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::LengthMismatch);
    let e = QuatBatch::<f32>::from_rotation_vectors(&[[0.0; 3], [0.0, f32::NAN, 0.0]]).unwrap_err();
    assert_eq!(e.index(), Some(1));
    let e = QuatBatch::<f32>::from_rotation_vectors(&[[3e38, 3e38, 0.0]]).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::OutOfRange);
}
