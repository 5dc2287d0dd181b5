//! The three validation policies: what is refused, rescaled, skipped and reported.

use super::{engines, w};
use rotbatch::ErrorKind;
use rotbatch::batch::{AngleUnit, BatchReport, EulerSeq, QuatBatch, Validation};
use rotbatch::dispatch::Engine;

const H: f32 = std::f32::consts::FRAC_1_SQRT_2;

/// A batch with one of each kind of bad element, and a clean element after each.
/// 0 ok, 1 zero, 2 ok, 3 NaN quaternion, 4 non-unit (×3), 5 infinite quaternion,
/// 6 non-finite point, 7 tiny non-unit, 8 huge non-unit, 9 ok.
fn mixed() -> (QuatBatch<f32>, [Vec<f32>; 3]) {
    let z90 = [H, 0.0, 0.0, H];
    let q = QuatBatch::from_wxyz(&[
        z90,
        [0.0; 4],
        z90,
        [f32::NAN, 0.0, 0.0, 0.0],
        z90.map(|c| 3.0 * c),
        [f32::INFINITY, 0.0, 0.0, 0.0],
        z90,
        z90.map(|c| 1e-30 * c),
        z90.map(|c| 1e30 * c),
        z90,
    ]);
    let mut x = vec![1.0f32; 10];
    x[6] = f32::NAN;
    (q, [x, vec![0.0; 10], vec![2.0; 10]])
}

fn run(
    e: &Engine,
    policy: Validation,
    in_place: bool,
) -> (rotbatch::Result<BatchReport>, [Vec<f32>; 3]) {
    let (q, p) = mixed();
    if in_place {
        let mut p = p;
        let [a, b, c] = &mut p;
        let r = w::rotate_points_in_place(e, q.as_ref(), [a, b, c], policy);
        (r, p)
    } else {
        let mut o: [Vec<f32>; 3] = std::array::from_fn(|_| vec![-7.0; 10]);
        let [a, b, c] = &mut o;
        let r = w::rotate_points(e, q.as_ref(), [&p[0], &p[1], &p[2]], [a, b, c], policy);
        (r, o)
    }
}

fn rotated(o: &[Vec<f32>; 3], i: usize) -> bool {
    // (1, 0, 2) turned a quarter about z is (0, 1, 2).
    o[0][i].abs() < 1e-6 && (o[1][i] - 1.0).abs() < 1e-6 && o[2][i] == 2.0
}

fn untouched(o: &[Vec<f32>; 3], i: usize) -> bool {
    let x_same = o[0][i] == 1.0 || (i == 6 && o[0][i].is_nan());
    x_same && o[1][i] == 0.0 && o[2][i] == 2.0
}

#[test]
fn strict_refuses_naming_the_first_bad_index_and_in_place_writes_nothing() {
    for (e, in_place) in engines().iter().flat_map(|e| [(e, false), (e, true)]) {
        let (r, o) = run(e, Validation::Strict, in_place);
        let e = r.unwrap_err();
        assert_eq!((e.kind(), e.index()), (ErrorKind::InvalidQuaternion, Some(1)));
        let msg = e.to_string();
        assert!(msg.contains("quaternion 1 is the zero quaternion"), "{msg}");
        assert!(
            msg.contains("1 zero, 2 non-finite, 3 non-unit rotations and 1 non-finite points"),
            "{msg}"
        );
        // Out of place the destination is unspecified on error (checked while rotating).
        if in_place {
            assert!((0..10).all(|i| untouched(&o, i)), "in place: unchanged on error");
        }
    }
    // A non-finite point alone is a NonFinite error at its index.
    let eng = &Engine::best();
    let q = QuatBatch::<f64>::identity(3);
    let (x, y) = ([0.0, 0.0, f64::INFINITY], [0.0; 3]);
    let mut o: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; 3]);
    let [a, b, c] = &mut o;
    let e =
        w::rotate_points(eng, q.as_ref(), [&x, &y, &y], [a, b, c], Validation::Strict).unwrap_err();
    assert_eq!((e.kind(), e.index()), (ErrorKind::NonFinite, Some(2)));
    assert!(e.to_string().starts_with("point 2 has a NaN or infinite coordinate"), "{e}");
}

#[test]
fn normalize_rescales_and_skips_only_the_unfixable() {
    for (e, in_place) in engines().iter().flat_map(|e| [(e, false), (e, true)]) {
        let (r, o) = run(e, Validation::Normalize, in_place);
        let r = r.unwrap();
        assert_eq!(r.len, 10);
        assert_eq!(
            (r.zero_rotations, r.nonfinite_rotations, r.nonunit_rotations, r.nonfinite_points),
            (1, 2, 3, 1)
        );
        assert_eq!(r.skipped, [1, 3, 5, 6]);
        assert_eq!(r.rotated(), 6);
        assert!(!r.is_clean());
        for i in [0, 2, 4, 7, 8, 9] {
            assert!(rotated(&o, i), "{i}: {:?}", [o[0][i], o[1][i], o[2][i]]);
        }
        for i in [1, 3, 5, 6] {
            assert!(untouched(&o, i), "{i}");
        }
        assert!(o.iter().flatten().enumerate().all(|(k, v)| v.is_finite() || k == 6));
    }
}

#[test]
fn skip_and_flag_leaves_every_bad_element_unrotated() {
    for (e, in_place) in engines().iter().flat_map(|e| [(e, false), (e, true)]) {
        let (r, o) = run(e, Validation::SkipAndFlag, in_place);
        let r = r.unwrap();
        assert_eq!(
            (r.zero_rotations, r.nonfinite_rotations, r.nonunit_rotations, r.nonfinite_points),
            (1, 2, 3, 1)
        );
        assert_eq!(r.skipped, [1, 3, 4, 5, 6, 7, 8]);
        for i in [0, 2, 9] {
            assert!(rotated(&o, i), "{i}");
        }
        for &i in &r.skipped {
            assert!(untouched(&o, i), "{i}");
        }
    }
}

#[test]
fn reports_merge_across_chunks_and_threads() {
    let e = &Engine::best();
    // Bad elements scattered over a batch long enough to go parallel.
    let n = rotbatch::dispatch::DEFAULT_PAR_THRESHOLD + 1000;
    let mut w = vec![[1.0f32, 0.0, 0.0, 0.0]; n];
    let bad = [0, 511, 512, 70_000, n - 1];
    for &i in &bad {
        w[i] = [0.0; 4];
    }
    let q = QuatBatch::from_wxyz(&w);
    let p: [Vec<f32>; 3] = std::array::from_fn(|k| vec![k as f32; n]);
    let mut o: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0.0; n]);
    let [a, b, c] = &mut o;
    let r =
        w::rotate_points(e, q.as_ref(), [&p[0], &p[1], &p[2]], [a, b, c], Validation::SkipAndFlag)
            .unwrap();
    assert_eq!(r.len, n);
    assert_eq!(r.zero_rotations, bad.len());
    assert_eq!(r.skipped, bad);
    assert!(o == p);
    let [a, b, c] = &mut o;
    let e = w::rotate_points(e, q.as_ref(), [&p[0], &p[1], &p[2]], [a, b, c], Validation::Strict)
        .unwrap_err();
    assert_eq!(e.index(), Some(0));
    assert!(e.to_string().contains(&format!("the batch of {n} has 5 zero")), "{e}");
}

#[test]
fn fused_paths_validate_angles_times_and_poses() {
    let eng = &Engine::best();
    let seq: EulerSeq = "XYZ".parse().unwrap();
    let ang = [vec![0.0f64, f64::NAN, 0.0], vec![0.0; 3], vec![0.0; 3]];
    let p = [vec![1.0f64, 1.0, f64::INFINITY], vec![0.0; 3], vec![0.0; 3]];
    let src = [&p[0][..], &p[1][..], &p[2][..]];
    let angles = [&ang[0][..], &ang[1][..], &ang[2][..]];
    let mut o: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; 3]);
    let [a, b, c] = &mut o;
    let e = w::rotate_points_euler(
        eng,
        seq,
        AngleUnit::Radians,
        angles,
        src,
        [a, b, c],
        Validation::Strict,
    )
    .unwrap_err();
    assert_eq!((e.kind(), e.index()), (ErrorKind::NonFinite, Some(1)));
    assert!(e.to_string().contains("Euler angle triple 1 has a NaN"), "{e}");
    let [a, b, c] = &mut o;
    let r = w::rotate_points_euler(
        eng,
        seq,
        AngleUnit::Radians,
        angles,
        src,
        [a, b, c],
        Validation::Normalize,
    )
    .unwrap();
    assert_eq!((r.nonfinite_rotations, r.nonfinite_points, r.skipped.clone()), (1, 1, vec![1, 2]));

    let t = [0.0f64, f64::INFINITY, 0.5];
    let (q0, q1) = ([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]);
    let [a, b, c] = &mut o;
    let e = w::deskew_points(eng, q0, q1, &t, src, [a, b, c], Validation::Strict).unwrap_err();
    assert!(e.to_string().contains("time 1 has a NaN"), "{e}");
    let [a, b, c] = &mut o;
    let r = w::deskew_points(eng, q0, q1, &t, src, [a, b, c], Validation::SkipAndFlag).unwrap();
    assert_eq!(r.skipped, [1, 2]);
    // Poses: zero or non-finite always refused; non-unit only accepted when normalizing.
    let p2 = [2.0, 0.0, 0.0, 0.0];
    let [a, b, c] = &mut o;
    let e = w::deskew_points(eng, p2, q1, &t, src, [a, b, c], Validation::SkipAndFlag).unwrap_err();
    assert!(e.to_string().contains("pose q0 is not unit"), "{e}");
    let [a, b, c] = &mut o;
    let r = w::deskew_points(
        eng,
        p2,
        q1,
        &t[..1],
        [&p[0][..1], &p[1][..1], &p[2][..1]],
        [&mut a[..1], &mut b[..1], &mut c[..1]],
        Validation::Normalize,
    )
    .unwrap();
    assert!(r.is_clean() && o[0][0] == 1.0);
    let [a, b, c] = &mut o;
    let e =
        w::deskew_points(eng, q0, [0.0; 4], &t, src, [a, b, c], Validation::Normalize).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidQuaternion);
}
