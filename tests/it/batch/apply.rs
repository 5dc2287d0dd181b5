//! N rotations applied to N points: every kernel and path against the f64 matrix reference,
//! with tails, and bit-identical whatever the thread count.

use super::{
    LENS, apply64, euler_mat64, quat_mat64, quats_f32, sample_points, sample_quats, to_f32,
};
use super::{engines, w};
use rotbatch::batch::{self, AngleUnit, EulerSeq, QuatBatch, Validation};
use rotbatch::dispatch::Engine;

/// Largest coordinate error of `got` against `q[i]` applied to `p` in f64, relative to the
/// point's size (at least 1).
fn max_err(q: &QuatBatch<f64>, p: &[Vec<f64>; 3], got: [&[f64]; 3]) -> f64 {
    let mut e: f64 = 0.0;
    for i in 0..q.len() {
        let v = [p[0][i], p[1][i], p[2][i]];
        let want = apply64(&quat_mat64(q.get(i).unwrap()), v);
        let scale = v.iter().fold(1.0f64, |m, c| m.max(c.abs()));
        for k in 0..3 {
            e = e.max((got[k][i] - want[k]).abs() / scale);
        }
    }
    e
}

fn widen(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| f64::from(x)).collect()
}

fn zeros<T: Copy + Default>(n: usize) -> [Vec<T>; 3] {
    std::array::from_fn(|_| vec![T::default(); n])
}

#[test]
fn every_kernel_matches_reference_with_tails() {
    for e in &engines() {
        for &n in LENS {
            let q = sample_quats(n, 10 + n as u64);
            let p = sample_points(n, 20 + n as u64);
            let src = [&p[0][..], &p[1][..], &p[2][..]];
            let q32 = quats_f32(&q);
            let p32: [Vec<f32>; 3] = std::array::from_fn(|k| to_f32(&p[k]));
            let src32 = [&p32[0][..], &p32[1][..], &p32[2][..]];
            // The f32 reference is the f32-rounded rotation applied in f64.
            let q32w = QuatBatch::from_wxyz(
                &q32.to_wxyz().iter().map(|c| c.map(f64::from)).collect::<Vec<_>>(),
            );
            let p32w: [Vec<f64>; 3] = std::array::from_fn(|k| widen(&p32[k]));

            let mut o = zeros::<f64>(n);
            let mut o32 = zeros::<f32>(n);
            macro_rules! check {
                ($name:expr, $call64:expr, $call32:expr) => {{
                    let [a, b, c] = &mut o;
                    $call64([&mut a[..], &mut b[..], &mut c[..]]);
                    let e = max_err(&q, &p, [&o[0], &o[1], &o[2]]);
                    assert!(e < 1e-14, "{} f64 n = {n}: {e}", $name);
                    let [a, b, c] = &mut o32;
                    $call32([&mut a[..], &mut b[..], &mut c[..]]);
                    let w: [Vec<f64>; 3] = std::array::from_fn(|k| widen(&o32[k]));
                    let e = max_err(&q32w, &p32w, [&w[0], &w[1], &w[2]]);
                    assert!(e < 1e-6, "{} f32 n = {n}: {e}", $name);
                }};
            }
            check!("sandwich", |d| w::sandwich_per_point(e, q.as_ref(), src, d).unwrap(), |d| {
                w::sandwich_per_point(e, q32.as_ref(), src32, d).unwrap()
            });
            check!(
                "par sandwich",
                |d| w::par_sandwich_per_point(e, q.as_ref(), src, d).unwrap(),
                |d| w::par_sandwich_per_point(e, q32.as_ref(), src32, d).unwrap()
            );
            check!(
                "in register",
                |d| w::matrix_in_register_per_point(e, q.as_ref(), src, d).unwrap(),
                |d| w::matrix_in_register_per_point(e, q32.as_ref(), src32, d).unwrap()
            );
            let (m, m32) = (q.to_matrices(), q32.to_matrices());
            check!("materialized", |d| w::apply_matrices(e, &m, src, d).unwrap(), |d| {
                w::apply_matrices(e, &m32, src32, d).unwrap()
            });
            for policy in [Validation::Strict, Validation::Normalize, Validation::SkipAndFlag] {
                check!(
                    "validated",
                    |d| assert!(
                        w::rotate_points(e, q.as_ref(), src, d, policy).unwrap().is_clean()
                    ),
                    |d| assert!(
                        w::rotate_points(e, q32.as_ref(), src32, d, policy).unwrap().is_clean()
                    )
                );
            }
            // In place: the same values as out of place.
            let mut ip = p.clone();
            {
                let [a, b, c] = &mut ip;
                w::sandwich_per_point_in_place(e, q.as_ref(), [a, b, c]).unwrap();
            }
            let mut op = zeros::<f64>(n);
            {
                let [a, b, c] = &mut op;
                w::sandwich_per_point(e, q.as_ref(), src, [a, b, c]).unwrap();
            }
            assert_eq!(ip, op, "n = {n}");
            let mut ip2 = p.clone();
            {
                let [a, b, c] = &mut ip2;
                let r = w::rotate_points_in_place(e, q.as_ref(), [a, b, c], Validation::Normalize)
                    .unwrap();
                assert_eq!(r.len, n);
            }
            assert!(max_err(&q, &p, [&ip2[0], &ip2[1], &ip2[2]]) < 1e-14);
        }
    }
}

#[test]
fn bit_identical_whatever_the_thread_count() {
    for e in &engines() {
        let n = rotbatch::dispatch::DEFAULT_PAR_THRESHOLD * 2 + 77;
        let q = quats_f32(&sample_quats(n, 1));
        let p = sample_points(n, 2);
        let p: [Vec<f32>; 3] = std::array::from_fn(|k| to_f32(&p[k]));
        let src = [&p[0][..], &p[1][..], &p[2][..]];
        let mut serial = zeros::<f32>(n);
        {
            let [a, b, c] = &mut serial;
            w::sandwich_per_point(e, q.as_ref(), src, [a, b, c]).unwrap();
        }
        let mats = q.to_matrices();
        let (mut reg, mut mat) = (zeros::<f32>(n), zeros::<f32>(n));
        {
            let [a, b, c] = &mut reg;
            w::matrix_in_register_per_point(e, q.as_ref(), src, [a, b, c]).unwrap();
            let [a, b, c] = &mut mat;
            w::apply_matrices(e, &mats, src, [a, b, c]).unwrap();
        }
        let mut val_serial = None;
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut par = zeros::<f32>(n);
            let mut val = zeros::<f32>(n);
            let mut strict = zeros::<f32>(n);
            let mut ip = p.clone();
            pool.install(|| {
                let [a, b, c] = &mut par;
                w::par_sandwich_per_point(e, q.as_ref(), src, [a, b, c]).unwrap();
                let [a, b, c] = &mut val;
                w::rotate_points(e, q.as_ref(), src, [a, b, c], Validation::Normalize).unwrap();
                let [a, b, c] = &mut strict;
                w::rotate_points(e, q.as_ref(), src, [a, b, c], Validation::Strict).unwrap();
                let [a, b, c] = &mut ip;
                w::par_sandwich_per_point_in_place(e, q.as_ref(), [a, b, c]).unwrap();
            });
            // Clean input: every policy takes the same tier op.
            assert!(strict == val, "{threads} threads, strict");
            let (mut reg_p, mut mat_p) = (zeros::<f32>(n), zeros::<f32>(n));
            pool.install(|| {
                let [a, b, c] = &mut reg_p;
                w::par_matrix_in_register_per_point(e, q.as_ref(), src, [a, b, c]).unwrap();
                let [a, b, c] = &mut mat_p;
                w::par_apply_matrices(e, &mats, src, [a, b, c]).unwrap();
            });
            assert!(reg_p == reg && mat_p == mat, "{threads} threads, matrix kernels");
            assert!(par == serial, "{threads} threads");
            assert!(ip == serial, "{threads} threads, in place");
            match &val_serial {
                None => val_serial = Some(val),
                Some(v) => assert!(*v == val, "{threads} threads, validated"),
            }
        }
    }
}

#[test]
fn fused_euler_matches_convert_then_apply() {
    for e in &engines() {
        for seq in super::all_seqs() {
            for &n in &[0usize, 1, 17, 513] {
                let p = sample_points(n, n as u64);
                let src = [&p[0][..], &p[1][..], &p[2][..]];
                let mut r = batch::Xoshiro256::from_seed(3);
                let ang: [Vec<f64>; 3] =
                    std::array::from_fn(|_| (0..n).map(|_| 360.0 * r.next_f64() - 180.0).collect());
                let mut fused = zeros::<f64>(n);
                {
                    let [a, b, c] = &mut fused;
                    let rep = w::rotate_points_euler(
                        e,
                        seq,
                        AngleUnit::Degrees,
                        [&ang[0], &ang[1], &ang[2]],
                        src,
                        [a, b, c],
                        Validation::Strict,
                    )
                    .unwrap();
                    assert!(rep.is_clean());
                }
                let mut ip = p.clone();
                {
                    let [a, b, c] = &mut ip;
                    w::rotate_points_euler_in_place(
                        e,
                        seq,
                        AngleUnit::Degrees,
                        [&ang[0], &ang[1], &ang[2]],
                        [a, b, c],
                        Validation::SkipAndFlag,
                    )
                    .unwrap();
                }
                assert_eq!(ip, fused);
                for i in 0..n {
                    let a = [ang[0][i], ang[1][i], ang[2][i]].map(f64::to_radians);
                    let want = apply64(&euler_mat64(seq, a), [p[0][i], p[1][i], p[2][i]]);
                    for k in 0..3 {
                        assert!((fused[k][i] - want[k]).abs() < 1e-12, "{seq} n = {n} i = {i}");
                    }
                }
            }
        }
    }
}

#[test]
fn deskew_matches_slerp_then_apply() {
    for e in &engines() {
        let poses = sample_quats(8, 44);
        for j in 0..4 {
            let (q0, q1) = (poses.get(2 * j).unwrap(), poses.get(2 * j + 1).unwrap());
            for &n in LENS {
                let t: Vec<f64> = (0..n).map(|i| i as f64 / n.max(2) as f64 * 1.2 - 0.1).collect();
                let p = sample_points(n, 5);
                let src = [&p[0][..], &p[1][..], &p[2][..]];
                let mut out = zeros::<f64>(n);
                {
                    let [a, b, c] = &mut out;
                    let rep = w::deskew_points(e, q0, q1, &t, src, [a, b, c], Validation::Strict)
                        .unwrap();
                    assert!(rep.is_clean());
                }
                let qs = QuatBatch::from_slerp(q0, q1, &t);
                assert!(max_err(&qs, &p, [&out[0], &out[1], &out[2]]) < 1e-13);
                let mut ip = p.clone();
                {
                    let [a, b, c] = &mut ip;
                    w::deskew_points_in_place(e, q0, q1, &t, [a, b, c], Validation::Normalize)
                        .unwrap();
                }
                assert_eq!(ip, out);
            }
            // The endpoints are the poses themselves (q1 possibly as −q1: same rotation).
            let p = sample_points(2, 6);
            let mut out = zeros::<f64>(2);
            {
                let [a, b, c] = &mut out;
                let src = [&p[0][..], &p[1][..], &p[2][..]];
                w::deskew_points(e, q0, q1, &[0.0, 1.0], src, [a, b, c], Validation::Strict)
                    .unwrap();
            }
            let ends = QuatBatch::from_wxyz(&[q0, q1]);
            assert!(max_err(&ends, &p, [&out[0], &out[1], &out[2]]) < 1e-14);
        }
    }
}

#[test]
fn length_mismatches_are_errors() {
    let eng = &Engine::best();
    use rotbatch::ErrorKind;
    let q = QuatBatch::<f32>::identity(3);
    let (a, b) = (vec![0.0f32; 3], vec![0.0f32; 2]);
    let (mut x, mut y, mut z) = (vec![0.0f32; 3], vec![0.0f32; 3], vec![0.0f32; 3]);
    let e =
        w::sandwich_per_point(eng, q.as_ref(), [&a, &b, &a], [&mut x, &mut y, &mut z]).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::LengthMismatch);
    let e = w::rotate_points(
        eng,
        q.as_ref(),
        [&a, &a, &a],
        [&mut x, &mut y, &mut b.clone()],
        Validation::Strict,
    )
    .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::LengthMismatch);
    let seq: EulerSeq = "xyz".parse().unwrap();
    let e = w::rotate_points_euler(
        eng,
        seq,
        AngleUnit::Radians,
        [&a, &b, &a],
        [&a, &a, &a],
        [&mut x, &mut y, &mut z],
        Validation::Strict,
    )
    .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::LengthMismatch);
    let e = w::deskew_points(
        eng,
        [1.0, 0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0, 0.0],
        &b,
        [&a, &a, &a],
        [&mut x, &mut y, &mut z],
        Validation::Strict,
    )
    .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::LengthMismatch);
}

#[test]
fn fused_euler_beyond_the_vector_sine_range() {
    // Angles past the vectorized sine's reduction range take the library path, element by
    // element, in every policy (including Strict, which then cannot use the whole-span op).
    let seq: EulerSeq = "zyx".parse().unwrap();
    let n = 40;
    let ang: [Vec<f64>; 3] = std::array::from_fn(|k| {
        (0..n)
            .map(|i| if i % 7 == 3 { 3.0e6 + i as f64 + k as f64 } else { 0.1 * i as f64 })
            .collect()
    });
    let p = sample_points(n, 8);
    let src = [&p[0][..], &p[1][..], &p[2][..]];
    let flat: Vec<[f64; 3]> = (0..n).map(|i| [ang[0][i], ang[1][i], ang[2][i]]).collect();
    let q = QuatBatch::from_euler(seq, &flat).unwrap();
    for e in &engines() {
        for policy in [Validation::Strict, Validation::SkipAndFlag] {
            let mut out = zeros::<f64>(n);
            let [a, b, c] = &mut out;
            let rep = w::rotate_points_euler(
                e,
                seq,
                AngleUnit::Radians,
                [&ang[0], &ang[1], &ang[2]],
                src,
                [a, b, c],
                policy,
            )
            .unwrap();
            assert!(rep.is_clean());
            assert!(max_err(&q, &p, [&out[0], &out[1], &out[2]]) < 1e-9, "{policy:?}");
        }
    }
    for i in 0..n {
        let want = euler_mat64(seq, flat[i]);
        assert!(super::mat_dist(&quat_mat64(q.get(i).unwrap()), &want) < 1e-9, "{i}");
    }
}

#[test]
fn streaming_stores_give_the_same_bits() {
    use rotbatch::dispatch::StorePolicy;
    for e in &engines() {
        let st = (*e).with_store_policy(StorePolicy::Streaming);
        let or = (*e).with_store_policy(StorePolicy::Ordinary);
        for &n in LENS {
            let q = quats_f32(&sample_quats(n, 3));
            let p: [Vec<f32>; 3] = std::array::from_fn(|k| to_f32(&sample_points(n, 4)[k]));
            let src = [&p[0][..], &p[1][..], &p[2][..]];
            let (mut a, mut b) = (zeros::<f32>(n), zeros::<f32>(n));
            {
                let [x, y, z] = &mut a;
                w::sandwich_per_point(&st, q.as_ref(), src, [x, y, z]).unwrap();
                let [x, y, z] = &mut b;
                w::sandwich_per_point(&or, q.as_ref(), src, [x, y, z]).unwrap();
            }
            assert!(a == b, "{} n = {n}", e.tier());
            {
                let [x, y, z] = &mut a;
                w::rotate_points(&st, q.as_ref(), src, [x, y, z], Validation::SkipAndFlag).unwrap();
                let [x, y, z] = &mut b;
                w::rotate_points(&or, q.as_ref(), src, [x, y, z], Validation::SkipAndFlag).unwrap();
            }
            assert!(a == b, "{} n = {n}, validated", e.tier());
            // The fused slerp: its streaming path rotates blocks into a stage first.
            let t: Vec<f32> = (0..n).map(|i| i as f32 / 997.0).collect();
            let h = 0.5f32.sqrt();
            let (q0, q1) = ([1.0f32, 0.0, 0.0, 0.0], [h, 0.0, h, 0.0]);
            {
                let [x, y, z] = &mut a;
                w::deskew_points(&st, q0, q1, &t, src, [x, y, z], Validation::Strict).unwrap();
                let [x, y, z] = &mut b;
                w::deskew_points(&or, q0, q1, &t, src, [x, y, z], Validation::Strict).unwrap();
            }
            assert!(a == b, "{} n = {n}, deskew", e.tier());
        }
    }
}

mod props {
    use super::super::{apply64, engines, normalize64, quat_mat64, w};
    use proptest::prelude::*;
    use rotbatch::batch::{QuatBatch, Validation};

    fn quat() -> impl Strategy<Value = [f64; 4]> {
        prop::array::uniform4(-1.0f64..1.0)
            .prop_filter("not near zero", |q| q.iter().map(|c| c * c).sum::<f64>() > 1e-3)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]

        /// Any scale of quaternion, any length, every tier: Normalize rotates by q/|q|,
        /// SkipAndFlag rotates exactly the unit ones and copies the rest.
        #[test]
        fn validated_apply_matches_reference(
            qs in prop::collection::vec((quat(), prop_oneof![Just(1.0f64), 0.01f64..100.0]), 0..80),
            pts in prop::collection::vec(prop::array::uniform3(-1e3f64..1e3), 80),
        ) {
            let n = qs.len();
            let q: Vec<[f64; 4]> = qs.iter().map(|(q, s)| normalize64(*q).map(|c| c * s)).collect();
            let qb = QuatBatch::from_wxyz(&q);
            let p: [Vec<f64>; 3] = std::array::from_fn(|k| pts[..n].iter().map(|v| v[k]).collect());
            let src = [&p[0][..], &p[1][..], &p[2][..]];
            for e in &engines() {
                let mut o: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; n]);
                let [a, b, c] = &mut o;
                let r = w::rotate_points(e, qb.as_ref(), src, [a, b, c], Validation::Normalize).unwrap();
                prop_assert_eq!(r.skipped.len(), 0);
                let [a, b, c] = &mut o.clone();
                let s = w::rotate_points(e, qb.as_ref(), src, [a, b, c], Validation::SkipAndFlag).unwrap();
                for i in 0..n {
                    let v = [p[0][i], p[1][i], p[2][i]];
                    let want = apply64(&quat_mat64(q[i]), v);
                    for k in 0..3 {
                        prop_assert!((o[k][i] - want[k]).abs() <= 1e-12 * 1e3, "{} {i}", e.tier());
                    }
                    let unit = (qs[i].1 - 1.0).abs() < 1e-15;
                    prop_assert_eq!(s.skipped.contains(&i), !unit);
                    if !unit {
                        prop_assert_eq!([a[i], b[i], c[i]], v);
                    }
                }
                let nonunit = qs.iter().filter(|(_, s)| (s - 1.0).abs() >= 1e-15).count();
                prop_assert_eq!(r.nonunit_rotations, nonunit);
            }
        }
    }
}

/// Angles where the vector sine's turn count `k = ⌊(angle/2)/π⌉` changes (angle = (2m + 1)π
/// and its neighbours) and ±0, through the fused Euler kernel on every tier and for every
/// convention, in f32 and f64, against the f64 matrix reference of the same stored angles;
/// then the range limit on both sides (16384 rad: 8192 rad of half angle; such chunks fail
/// the vector test and take the element path), and the no-reduction fast path's limit on
/// both sides (`kernel::trig::no_reduction_limit`); and deskew times where `t·φ/2` crosses
/// (m + ½)π.
#[test]
fn fused_euler_and_deskew_across_the_turn_boundaries() {
    use std::f64::consts::PI;
    let mut edges: Vec<f64> = vec![0.0, -0.0];
    for m in -4i32..4 {
        let edge = f64::from(2 * m + 1) * PI;
        for d in [-1e-6, -1e-12, 0.0, 1e-12, 1e-6] {
            edges.push(edge + d);
        }
    }
    let limits = vec![16384.0, -16384.0, 16383.0, 16385.0, -16385.0, 1.0, -0.0];
    // The no-reduction fast path: half angles up to π/2 rounded to f32 (angle
    // 3.1415927410125732, f32 π) and up to the double below π/2 rounded (angle
    // 3.1415926535897927), and the values just past them, mixed with small angles and ±0
    // so that vectors take either path.
    let pi32 = f64::from(std::f32::consts::PI);
    let fast = vec![
        pi32,
        -pi32,
        f64::from(std::f32::consts::PI.next_up()),
        -f64::from(std::f32::consts::PI.next_up()),
        PI.next_down(),
        -PI.next_down(),
        PI,
        -PI,
        0.25,
        -0.0,
        0.0,
        -2.5,
    ];
    for vals in [edges, limits, fast] {
        euler_at(&vals);
    }
    deskew_at_turns();
}

fn euler_at(vals: &[f64]) {
    let n = vals.len() * 3;
    // Each value in every position of the triple, beside two others from the list.
    let ang: [Vec<f64>; 3] =
        std::array::from_fn(|k| (0..n).map(|i| vals[(i + k * 7) % vals.len()]).collect());
    let p = sample_points(n, 77);
    let src = [&p[0][..], &p[1][..], &p[2][..]];
    let ang32: [Vec<f32>; 3] = std::array::from_fn(|k| to_f32(&ang[k]));
    let p32: [Vec<f32>; 3] = std::array::from_fn(|k| to_f32(&p[k]));
    let src32 = [&p32[0][..], &p32[1][..], &p32[2][..]];
    for e in &engines() {
        for seq in super::all_seqs() {
            let mut out = zeros::<f64>(n);
            let mut out32 = zeros::<f32>(n);
            {
                let [a, b, c] = &mut out;
                let a3 = [&ang[0][..], &ang[1][..], &ang[2][..]];
                w::rotate_points_euler(
                    e,
                    seq,
                    AngleUnit::Radians,
                    a3,
                    src,
                    [a, b, c],
                    Validation::Strict,
                )
                .unwrap();
                let [a, b, c] = &mut out32;
                let a3 = [&ang32[0][..], &ang32[1][..], &ang32[2][..]];
                w::rotate_points_euler(
                    e,
                    seq,
                    AngleUnit::Radians,
                    a3,
                    src32,
                    [a, b, c],
                    Validation::Strict,
                )
                .unwrap();
            }
            for i in 0..n {
                let a = [ang[0][i], ang[1][i], ang[2][i]];
                let want = apply64(&euler_mat64(seq, a), [p[0][i], p[1][i], p[2][i]]);
                let a32 = [ang32[0][i], ang32[1][i], ang32[2][i]].map(f64::from);
                let p32w = [p32[0][i], p32[1][i], p32[2][i]].map(f64::from);
                let want32 = apply64(&euler_mat64(seq, a32), p32w);
                let scale = p32w.iter().fold(1.0f64, |m, c| m.max(c.abs()));
                for k in 0..3 {
                    let (e64, e32) =
                        ((out[k][i] - want[k]).abs(), (f64::from(out32[k][i]) - want32[k]).abs());
                    assert!(e64 < 1e-9, "{} {seq} f64 i = {i} {a:?}: {e64:e}", e.tier());
                    assert!(e32 < 4e-6 * scale, "{} {seq} f32 i = {i} {a32:?}: {e32:e}", e.tier());
                }
            }
        }
    }
}

fn deskew_at_turns() {
    for e in &engines() {
        // q0 = identity, q1 a half turn about z (φ = π), so t·φ/2 = (m + ½)π at t = 2m + 1.
        let (q0, q1) = ([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]);
        let t: Vec<f64> = (-3i32..4)
            .flat_map(|m| [-1e-6, 0.0, 1e-6].map(|d| f64::from(2 * m + 1) + d))
            .chain([0.0, -0.0])
            .collect();
        let pd = sample_points(t.len(), 78);
        let mut out = zeros::<f64>(t.len());
        {
            let [a, b, c] = &mut out;
            let src = [&pd[0][..], &pd[1][..], &pd[2][..]];
            w::deskew_points(e, q0, q1, &t, src, [a, b, c], Validation::Strict).unwrap();
        }
        for (i, &ti) in t.iter().enumerate() {
            let (sn, cs) = (ti * std::f64::consts::PI).sin_cos();
            let v = [pd[0][i], pd[1][i], pd[2][i]];
            let want = [cs * v[0] - sn * v[1], sn * v[0] + cs * v[1], v[2]];
            for k in 0..3 {
                assert!((out[k][i] - want[k]).abs() < 1e-12, "{} deskew t = {ti}", e.tier());
            }
        }
    }
}
