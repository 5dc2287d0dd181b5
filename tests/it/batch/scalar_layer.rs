//! The batch conversions and products against the scalar rotation layer (`Rotation`,
//! `DRotation`), which is the specification.

use super::{all_seqs, mat_dist, quat_mat64, sample_quats};
use rotbatch::batch::{AngleUnit, QuatBatch};
use rotbatch::{DRotation, Rotation};
use std::f64::consts::TAU;

/// `a − b` reduced to (−π, π]: angle sets that differ only by a full turn agree.
fn angle_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d)
}

#[test]
fn euler_both_ways_match_the_scalar_layer() {
    let q = sample_quats(300, 99);
    let mut r = rotbatch::batch::Xoshiro256::from_seed(4);
    let ang: Vec<[f64; 3]> =
        (0..300).map(|_| std::array::from_fn(|_| 8.0 * r.next_f64() - 4.0)).collect();
    for seq in all_seqs() {
        // Euler → quaternion: the same rotation as DRotation::from_euler.
        let b = QuatBatch::<f64>::from_euler(seq, &ang).unwrap();
        for (i, a) in ang.iter().enumerate() {
            let s = DRotation::from_euler(seq, *a).unwrap().to_quat_coeffs();
            assert!(mat_dist(&quat_mat64(b.get(i).unwrap()), &quat_mat64(s)) < 1e-14, "{seq}");
        }
        // Quaternion → Euler: the same angles and the same gimbal mask as to_euler, f64 and f32.
        let e = q.to_euler(seq, AngleUnit::Radians);
        let q32 = super::quats_f32(&q);
        let e32 = q32.to_euler(seq, AngleUnit::Radians);
        for i in 0..q.len() {
            let [w, x, y, z] = q.get(i).unwrap();
            let s = DRotation::try_from_wxyz(w, x, y, z).unwrap().to_euler(seq);
            assert_eq!(e.locked()[i], s.gimbal_lock, "{seq} {i}");
            let got = e.get(i).unwrap();
            for k in 0..3 {
                assert!(
                    angle_gap(got[k], s.angles[k]) < 1e-12,
                    "{seq} {i}: {got:?} vs {:?}",
                    s.angles
                );
            }
            let [w, x, y, z] = q32.get(i).unwrap();
            let s = Rotation::try_from_wxyz(w, x, y, z).unwrap().to_euler(seq);
            assert_eq!(e32.locked()[i], s.gimbal_lock, "f32 {seq} {i}");
            let got = e32.get(i).unwrap();
            for k in 0..3 {
                let gap = angle_gap(f64::from(got[k]), f64::from(s.angles[k]));
                assert!(gap < 2e-5, "f32 {seq} {i}: {got:?} vs {:?}", s.angles);
            }
        }
    }
}

#[test]
fn gimbal_masks_agree_at_the_singularities() {
    for seq in all_seqs() {
        let mid = if seq.is_proper() {
            [0.0, std::f64::consts::PI]
        } else {
            [1.0, -1.0].map(|s| s * std::f64::consts::FRAC_PI_2)
        };
        for m in mid {
            let ang = [[0.4, m, -1.3]];
            let b = QuatBatch::<f64>::from_euler(seq, &ang).unwrap();
            let e = b.to_euler(seq, AngleUnit::Radians);
            let s = DRotation::from_euler(seq, ang[0]).unwrap().to_euler(seq);
            assert!(e.locked()[0] && s.gimbal_lock, "{seq}");
            let got = e.get(0).unwrap();
            for k in 0..3 {
                assert!(angle_gap(got[k], s.angles[k]) < 1e-9, "{seq}: {got:?} vs {:?}", s.angles);
            }
        }
    }
}

#[test]
fn products_and_angles_match_the_scalar_layer() {
    let a = sample_quats(200, 5);
    let b = sample_quats(200, 6);
    let ab = a.mul(&b).unwrap();
    let ang = a.angle_between(&b).unwrap();
    for i in 0..200 {
        let ra = DRotation::try_from_quat_coeffs(a.get(i).unwrap()).unwrap();
        let rb = DRotation::try_from_quat_coeffs(b.get(i).unwrap()).unwrap();
        // `ab` applies b first: the scalar layer's `rb.then(ra)`.
        let s = rb.then(ra).to_quat_coeffs();
        assert!(mat_dist(&quat_mat64(ab.get(i).unwrap()), &quat_mat64(s)) < 1e-14);
        assert!((ang[i] - ra.angle_to(rb)).abs() < 1e-9, "{} vs {}", ang[i], ra.angle_to(rb));
    }
}

#[test]
fn rotations_in_and_out() {
    let r: Vec<Rotation> = (0..20).map(|i| Rotation::from_rotation_z(0.1 * i as f32)).collect();
    let b = QuatBatch::from_rotations(&r);
    assert_eq!(b.len(), 20);
    let back: Vec<Rotation> = b.to_rotations().unwrap();
    for (i, (a, c)) in r.iter().zip(&back).enumerate() {
        // Stored as given; read back through the scalar layer's normalization (one rounding).
        assert_eq!(b.get(i), Some(a.to_quat_coeffs()));
        assert!(a.approx_eq(*c, 1e-6));
    }
    let bad = QuatBatch::<f64>::from_wxyz(&[[1.0, 0.0, 0.0, 0.0], [0.0; 4]]);
    let e = bad.to_rotations::<DRotation>().unwrap_err();
    assert_eq!((e.kind(), e.index()), (rotbatch::ErrorKind::InvalidQuaternion, Some(1)));
}
