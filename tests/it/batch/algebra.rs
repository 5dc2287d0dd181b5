//! Batch algebra against the f64 reference, f32 and f64, with tails.

use super::{LENS, mat_dist, normalize64, qmul64, quat_mat64, quats_f32, sample_quats};
use proptest::prelude::*;
use rotbatch::ErrorKind;
use rotbatch::batch::{self, QuatBatch};

fn unit_quat() -> impl Strategy<Value = [f64; 4]> {
    prop::array::uniform4(-1.0f64..1.0)
        .prop_filter("not near zero", |q| q.iter().map(|c| c * c).sum::<f64>() > 1e-4)
        .prop_map(normalize64)
}

fn batch_of(max: usize) -> impl Strategy<Value = Vec<[f64; 4]>> {
    prop::collection::vec(unit_quat(), 0..max)
}

fn close4(a: [f64; 4], b: [f64; 4], tol: f64) -> bool {
    a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= tol)
}

fn f32_rows(q: &QuatBatch<f32>) -> Vec<[f64; 4]> {
    q.to_wxyz().iter().map(|c| c.map(f64::from)).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn products_match_reference(a in batch_of(40), b0 in unit_quat()) {
        let n = a.len();
        let b: Vec<[f64; 4]> = (0..n).map(|i| a[(i * 7 + 3) % n.max(1)]).map(|q| qmul64(q, b0)).collect();
        let qa = QuatBatch::from_wxyz(&a);
        let qb = QuatBatch::from_wxyz(&b);
        let pair = qa.mul(&qb).unwrap().to_wxyz();
        let left = qb.mul_left(b0).to_wxyz();
        let right = qa.mul_right(b0).to_wxyz();
        let pair32 = f32_rows(&quats_f32(&qa).mul(&quats_f32(&qb)).unwrap());
        for i in 0..n {
            prop_assert!(close4(pair[i], qmul64(a[i], b[i]), 1e-15));
            prop_assert!(close4(left[i], qmul64(b0, b[i]), 1e-15));
            prop_assert!(close4(right[i], qmul64(a[i], b0), 1e-15));
            prop_assert!(close4(pair32[i], qmul64(a[i], b[i]), 1e-6));
            // The product composes rotations right to left: M(a·b) = M(a)·M(b).
            let m = super::matmul64(&quat_mat64(a[i]), &quat_mat64(b[i]));
            prop_assert!(mat_dist(&quat_mat64(pair[i]), &m) < 1e-14);
        }
    }

    #[test]
    fn unary_ops_match_reference(a in batch_of(40), scale in 0.1f64..10.0) {
        let n = a.len();
        let scaled: Vec<[f64; 4]> = a.iter().map(|q| q.map(|c| c * scale)).collect();
        let q = QuatBatch::from_wxyz(&scaled);
        let conj = q.conjugate().to_wxyz();
        let inv = q.inverse().unwrap().to_wxyz();
        let nrm = q.normalize().unwrap().to_wxyz();
        let can = q.canonicalize().to_wxyz();
        let q32 = quats_f32(&q);
        let nrm32 = f32_rows(&q32.normalize().unwrap());
        let inv32 = f32_rows(&q32.inverse().unwrap());
        for i in 0..n {
            let s = scaled[i];
            prop_assert_eq!(conj[i], [s[0], -s[1], -s[2], -s[3]]);
            // q·q⁻¹ = 1 for non-unit q.
            prop_assert!(close4(qmul64(s, inv[i]), [1.0, 0.0, 0.0, 0.0], 1e-14));
            prop_assert!(close4(nrm[i], a[i], 1e-15));
            prop_assert!(close4(nrm32[i], a[i], 2e-7));
            prop_assert!(close4(qmul64(s, inv32[i]), [1.0, 0.0, 0.0, 0.0], 1e-6));
            prop_assert!(can[i][0] >= 0.0);
            prop_assert!(close4(can[i], s, 0.0) || close4(can[i], s.map(|c| -c), 0.0));
        }
    }

    #[test]
    fn angles_and_slerp_match_reference(a in batch_of(40), t0 in -0.5f64..1.5) {
        let n = a.len();
        let b: Vec<[f64; 4]> = a.iter().rev().copied().collect();
        let t: Vec<f64> = (0..n).map(|i| t0 + i as f64 * 0.01).collect();
        let (qa, qb) = (QuatBatch::from_wxyz(&a), QuatBatch::from_wxyz(&b));
        let ang = qa.angle_between(&qb).unwrap();
        let s = qa.slerp(&qb, &t).unwrap();
        let (qa32, qb32) = (quats_f32(&qa), quats_f32(&qb));
        let t32: Vec<f32> = t.iter().map(|&x| x as f32).collect();
        let s32 = f32_rows(&qa32.slerp(&qb32, &t32).unwrap());
        let ang32 = qa32.angle_between(&qb32).unwrap();
        for i in 0..n {
            let d: f64 = (0..4).map(|k| a[i][k] * b[i][k]).sum();
            let reference = 2.0 * d.abs().min(1.0).acos();
            prop_assert!((ang[i] - reference).abs() < 1e-7, "{} vs {}", ang[i], reference);
            prop_assert!((f64::from(ang32[i]) - reference).abs() < 2e-3);
            // Reference slerp: a·(a⁻¹b')^t on the short path, from the axis-angle of a⁻¹b'.
            let bb = if d < 0.0 { b[i].map(|c| -c) } else { b[i] };
            let r = qmul64([a[i][0], -a[i][1], -a[i][2], -a[i][3]], bb);
            let vn = (r[1] * r[1] + r[2] * r[2] + r[3] * r[3]).sqrt();
            let half = vn.atan2(r[0]) * t[i];
            let p = if vn > 0.0 {
                let f = half.sin() / vn;
                [half.cos(), r[1] * f, r[2] * f, r[3] * f]
            } else {
                [1.0, 0.0, 0.0, 0.0]
            };
            let want = qmul64(a[i], p);
            let got = s.get(i).unwrap();
            prop_assert!(mat_dist(&quat_mat64(got), &quat_mat64(want)) < 1e-12);
            prop_assert!(mat_dist(&quat_mat64(s32[i]), &quat_mat64(want)) < 2e-5);
            // Slerp stays on the unit sphere.
            prop_assert!((got.iter().map(|c| c * c).sum::<f64>() - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn slerp_fixed_agrees_with_pairwise(q0 in unit_quat(), q1 in unit_quat(), n in 0usize..50) {
        let t: Vec<f64> = (0..n).map(|i| i as f64 / 7.0 - 1.0).collect();
        let fixed = QuatBatch::from_slerp(q0, q1, &t);
        let pair = QuatBatch::from_wxyz(&vec![q0; n]).slerp(&QuatBatch::from_wxyz(&vec![q1; n]), &t).unwrap();
        for i in 0..n {
            let (f, p) = (fixed.get(i).unwrap(), pair.get(i).unwrap());
            prop_assert!(mat_dist(&quat_mat64(f), &quat_mat64(p)) < 1e-12);
        }
    }
}

#[test]
fn slerp_endpoints_and_near_identical_inputs() {
    let q = sample_quats(64, 3).to_wxyz();
    for &a in &q {
        // Exactly equal, and one ulp-level apart: no 0/0.
        let b = normalize64([a[0] + 1e-12, a[1], a[2], a[3]]);
        for other in [a, b, a.map(|c| -c)] {
            let s = QuatBatch::from_slerp(a, other, &[0.0, 0.5, 1.0]);
            for i in 0..3 {
                let g = s.get(i).unwrap();
                assert!(g.iter().all(|c| c.is_finite()));
                assert!(mat_dist(&quat_mat64(g), &quat_mat64(a)) < 1e-10);
            }
        }
        let s = QuatBatch::from_wxyz(&[a; 2])
            .slerp(&QuatBatch::from_wxyz(&[a, b]), &[0.3, 0.7])
            .unwrap();
        assert!(s.to_wxyz().iter().flatten().all(|c| c.is_finite()));
    }
}

#[test]
fn tails_and_in_place_forms() {
    for &n in LENS {
        let a = sample_quats(n, n as u64);
        let b = sample_quats(n, 1000 + n as u64);
        let mut out = QuatBatch::identity(n);
        batch::mul_into(a.as_ref(), b.as_ref(), out.as_mut()).unwrap();
        for i in 0..n {
            assert!(close4(
                out.get(i).unwrap(),
                qmul64(a.get(i).unwrap(), b.get(i).unwrap()),
                1e-15
            ));
        }
        let mut c = a.clone();
        c.as_mut().conjugate_in_place();
        c.as_mut().canonicalize_in_place();
        c.as_mut().normalize_in_place().unwrap();
        for i in 0..n {
            let q = a.get(i).unwrap();
            let want = [q[0], -q[1], -q[2], -q[3]];
            let want = if want[0] < 0.0 { want.map(|v| -v) } else { want };
            assert!(close4(c.get(i).unwrap(), want, 1e-15), "n = {n}, i = {i}");
        }
    }
}

#[test]
fn undefined_results_are_errors_naming_the_index() {
    let q = QuatBatch::from_wxyz(&[[1.0f32, 0.0, 0.0, 0.0], [0.0; 4], [f32::NAN, 0.0, 0.0, 0.0]]);
    let e = q.inverse().unwrap_err();
    assert_eq!((e.kind(), e.index()), (ErrorKind::InvalidQuaternion, Some(1)));
    let e = q.normalize().unwrap_err();
    assert_eq!(e.index(), Some(1));
    assert!(e.to_string().contains("zero"), "{e}");
    let mut out = QuatBatch::identity(2);
    let e = batch::mul_into(q.as_ref(), q.as_ref(), out.as_mut()).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::LengthMismatch);
    let inf = QuatBatch::from_wxyz(&[[f32::INFINITY, 0.0, 0.0, 0.0]]);
    assert!(inf.normalize().unwrap_err().to_string().contains("NaN or infinite"));
}

#[test]
fn canonical_sign_breaks_ties_at_zero_w() {
    let q = QuatBatch::from_wxyz(&[
        [0.0f64, -1.0, 0.0, 0.0],
        [0.0, 0.0, -0.6, 0.8],
        [-0.0, 0.0, 0.0, -1.0],
        [-0.5, 0.5, 0.5, 0.5],
    ]);
    let c = q.canonicalize().to_wxyz();
    assert_eq!(c[0], [0.0, 1.0, 0.0, 0.0]);
    assert_eq!(c[1], [0.0, 0.0, 0.6, -0.8]);
    assert_eq!(c[2][3], 1.0);
    assert_eq!(c[3], [0.5, -0.5, -0.5, -0.5]);
}
