//! The fused check-and-apply path: bad elements in the middle of a large parallel task, at
//! chunk and task edges and in the tail, on every tier, in every policy, in place and out
//! of place, with 1–3 threads.

use super::{engines, quats_f32, sample_points, sample_quats, to_f32, w};
use rotbatch::ErrorKind;
use rotbatch::batch::{AngleUnit, BatchReport, EulerSeq, QuatBatch, Validation};
use rotbatch::dispatch::Engine;

/// 17 chunks of 512 and a tail of 309: tasks of 1536 points on two threads, 1024 on three.
const N: usize = 17 * 512 + 309;
/// Chunk edges (511 | 512), task edges (1535 | 1536 on two threads, 1023 | 1024 on three),
/// the middle of a task, the last whole chunk, the first tail element.
const POSITIONS: [usize; 9] = [0, 511, 512, 1023, 1536, 2000, 8191, 8704, N - 2];

#[derive(Clone, Copy, Debug, PartialEq)]
enum Bad {
    NanQuat,
    ZeroQuat,
    NonUnit,
    InfPoint,
}

type Cloud = [Vec<f32>; 3];
type Outcome = (rotbatch::Result<BatchReport>, Cloud);

/// Clean unit quaternions and points, one bad element of `kind` at `pos`, and a zero
/// quaternion at the last index (a second bad element, in the tail, in another task).
fn data(pos: usize, kind: Bad) -> (QuatBatch<f32>, Cloud) {
    let mut q = quats_f32(&sample_quats(N, 11)).to_wxyz();
    let p = sample_points(N, 12);
    let mut p: Cloud = std::array::from_fn(|k| to_f32(&p[k]));
    match kind {
        Bad::NanQuat => q[pos][2] = f32::NAN,
        Bad::ZeroQuat => q[pos] = [0.0; 4],
        Bad::NonUnit => q[pos] = q[pos].map(|c| 3.0 * c),
        Bad::InfPoint => p[1][pos] = f32::NEG_INFINITY,
    }
    q[N - 1] = [0.0; 4];
    (QuatBatch::from_wxyz(&q), p)
}

fn run(
    e: &Engine,
    threads: usize,
    q: &QuatBatch<f32>,
    p: &Cloud,
    v: Validation,
    ip: bool,
) -> Outcome {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        if ip {
            let mut o = p.clone();
            let [a, b, c] = &mut o;
            (w::rotate_points_in_place(e, q.as_ref(), [a, b, c], v), o)
        } else {
            let mut o: Cloud = std::array::from_fn(|_| vec![-7.0; N]);
            let [a, b, c] = &mut o;
            (w::rotate_points(e, q.as_ref(), [&p[0], &p[1], &p[2]], [a, b, c], v), o)
        }
    })
}

fn bits(c: &Cloud) -> Vec<u32> {
    c.iter().flatten().map(|v| v.to_bits()).collect()
}

/// `q/|q|` applied to `p` in f64.
fn reference(q: [f32; 4], p: [f32; 3]) -> [f64; 3] {
    let q = q.map(f64::from);
    let r = 1.0 / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let [w, x, y, z] = q.map(|c| c * r);
    let v = p.map(f64::from);
    let t = [2.0 * (y * v[2] - z * v[1]), 2.0 * (z * v[0] - x * v[2]), 2.0 * (x * v[1] - y * v[0])];
    [
        v[0] + w * t[0] + (y * t[2] - z * t[1]),
        v[1] + w * t[1] + (z * t[0] - x * t[2]),
        v[2] + w * t[2] + (x * t[1] - y * t[0]),
    ]
}

fn check_rotated(q: &QuatBatch<f32>, p: &Cloud, o: &Cloud, i: usize) {
    let want = reference(q.get(i).unwrap(), [p[0][i], p[1][i], p[2][i]]);
    for k in 0..3 {
        let err = (f64::from(o[k][i]) - want[k]).abs();
        assert!(err < 1e-3, "element {i} coordinate {k}: {} vs {}", o[k][i], want[k]);
    }
}

fn check_unchanged(p: &Cloud, o: &Cloud, i: usize) {
    for k in 0..3 {
        assert_eq!(o[k][i].to_bits(), p[k][i].to_bits(), "element {i} left as given");
    }
}

#[test]
fn bad_elements_at_chunk_and_task_edges_and_in_tails() {
    for e in &engines() {
        let e = &e.with_par_threshold(2048);
        for kind in [Bad::NanQuat, Bad::ZeroQuat, Bad::NonUnit, Bad::InfPoint] {
            for pos in POSITIONS {
                let (q, p) = data(pos, kind);
                let what = format!("{} {kind:?} at {pos}", e.tier());
                for v in [Validation::Strict, Validation::Normalize, Validation::SkipAndFlag] {
                    let runs: Vec<(bool, Outcome)> = [false, true]
                        .into_iter()
                        .flat_map(|ip| (1..=3).map(move |t| (ip, t)))
                        .map(|(ip, t)| (ip, run(e, t, &q, &p, v, ip)))
                        .collect();
                    let (_, (r0, o0)) = &runs[0];
                    for (ip, (r, o)) in &runs {
                        // Same bits and report whatever the threads, in place or not
                        // (Strict: the same error; in place the points unchanged, out of
                        // place the destination unspecified).
                        match (r0, r) {
                            (Ok(a), Ok(b)) => assert_eq!(a, b, "{what} {v:?}"),
                            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
                            _ => panic!("{what} {v:?}: outcomes differ"),
                        }
                        if v != Validation::Strict {
                            assert!(bits(o) == bits(o0), "{what} {v:?} in place {ip}");
                        } else if *ip {
                            assert!(bits(o) == bits(&p), "{what}: in place, unchanged on error");
                        }
                    }
                    let (r, o) = (r0.as_ref(), o0);
                    match v {
                        Validation::Strict => {
                            let err = r.unwrap_err();
                            let kind_want = match kind {
                                Bad::NanQuat | Bad::InfPoint => ErrorKind::NonFinite,
                                Bad::ZeroQuat | Bad::NonUnit => ErrorKind::InvalidQuaternion,
                            };
                            assert_eq!((err.kind(), err.index()), (kind_want, Some(pos)), "{what}");
                            let zeros = 1 + usize::from(kind == Bad::ZeroQuat);
                            assert!(err.to_string().contains(&format!("{zeros} zero")), "{err}");
                        }
                        _ => {
                            let rep = r.unwrap();
                            let fixed = kind == Bad::NonUnit && v == Validation::Normalize;
                            let want_skip = if fixed { vec![N - 1] } else { vec![pos, N - 1] };
                            assert_eq!(rep.skipped, want_skip, "{what} {v:?}");
                            assert_eq!(rep.len, N);
                            assert_eq!(rep.zero_rotations, 1 + usize::from(kind == Bad::ZeroQuat));
                            assert_eq!(rep.nonfinite_rotations, usize::from(kind == Bad::NanQuat));
                            assert_eq!(rep.nonunit_rotations, usize::from(kind == Bad::NonUnit));
                            assert_eq!(rep.nonfinite_points, usize::from(kind == Bad::InfPoint));
                            for i in 0..N {
                                if rep.skipped.contains(&i) {
                                    check_unchanged(&p, o, i);
                                } else {
                                    check_rotated(&q, &p, o, i);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn fused_euler_and_deskew_with_bad_and_out_of_range_elements_mid_task() {
    let seq: EulerSeq = "ZYX".parse().unwrap();
    let p = sample_points(N, 5);
    let p: Cloud = std::array::from_fn(|k| to_f32(&p[k]));
    let src = [&p[0][..], &p[1][..], &p[2][..]];
    let mut ang: Cloud = std::array::from_fn(|k| (0..N).map(|i| 1e-3 * (i + k) as f32).collect());
    // Finite but past the vector sine's range: valid, taken element by element.
    ang[1][2600] = 3.0e6;
    let mut t: Vec<f32> = (0..N).map(|i| i as f32 / N as f32).collect();
    t[777] = 1.0e9;
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let (q0, q1) = ([1.0, 0.0, 0.0, 0.0], [h, 0.0, h, 0.0]);
    for e in &engines() {
        let e = &e.with_par_threshold(2048);
        let euler = |a: &Cloud, v: Validation, threads: usize, ip: bool| -> Outcome {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let a = [&a[0][..], &a[1][..], &a[2][..]];
            let u = AngleUnit::Radians;
            pool.install(|| {
                if ip {
                    let mut o = p.clone();
                    let [x, y, z] = &mut o;
                    (w::rotate_points_euler_in_place(e, seq, u, a, [x, y, z], v), o)
                } else {
                    let mut o: Cloud = std::array::from_fn(|_| vec![-7.0; N]);
                    let [x, y, z] = &mut o;
                    (w::rotate_points_euler(e, seq, u, a, src, [x, y, z], v), o)
                }
            })
        };
        let deskew = |t: &[f32], v: Validation, threads: usize, ip: bool| -> Outcome {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                if ip {
                    let mut o = p.clone();
                    let [x, y, z] = &mut o;
                    (w::deskew_points_in_place(e, q0, q1, t, [x, y, z], v), o)
                } else {
                    let mut o: Cloud = std::array::from_fn(|_| vec![-7.0; N]);
                    let [x, y, z] = &mut o;
                    (w::deskew_points(e, q0, q1, t, src, [x, y, z], v), o)
                }
            })
        };
        // Clean (with the out-of-range element): every policy, thread count and form agree.
        let (r, base) = euler(&ang, Validation::Strict, 1, false);
        assert!(r.unwrap().is_clean());
        let (r, dbase) = deskew(&t, Validation::Strict, 1, false);
        assert!(r.unwrap().is_clean());
        for v in [Validation::Strict, Validation::Normalize, Validation::SkipAndFlag] {
            for (threads, ip) in [(2, false), (3, false), (2, true)] {
                let (r, o) = euler(&ang, v, threads, ip);
                assert!(r.unwrap().is_clean() && bits(&o) == bits(&base), "{} {v:?}", e.tier());
                let (r, o) = deskew(&t, v, threads, ip);
                assert!(r.unwrap().is_clean() && bits(&o) == bits(&dbase), "{} {v:?}", e.tier());
            }
        }
        // One NaN in the middle of a task.
        let mut bad = ang.clone();
        bad[2][2000] = f32::NAN;
        let mut tbad = t.clone();
        tbad[2000] = f32::NAN;
        for (threads, ip) in [(1, false), (2, false), (2, true)] {
            let (r, o) = euler(&bad, Validation::Strict, threads, ip);
            let err = r.unwrap_err();
            assert_eq!((err.kind(), err.index()), (ErrorKind::NonFinite, Some(2000)));
            let (r, od) = deskew(&tbad, Validation::Strict, threads, ip);
            let err = r.unwrap_err();
            assert_eq!((err.kind(), err.index()), (ErrorKind::NonFinite, Some(2000)));
            if ip {
                let want = bits(&p);
                assert!(bits(&o) == want && bits(&od) == want, "{}: Strict wrote", e.tier());
            }
            let (r, o) = euler(&bad, Validation::SkipAndFlag, threads, ip);
            let rep = r.unwrap();
            assert_eq!((rep.skipped.clone(), rep.nonfinite_rotations), (vec![2000], 1));
            let (r, od) = deskew(&tbad, Validation::SkipAndFlag, threads, ip);
            let drep = r.unwrap();
            assert_eq!((drep.skipped.clone(), drep.nonfinite_rotations), (vec![2000], 1));
            for i in 0..N {
                if i == 2000 {
                    check_unchanged(&p, &o, i);
                    check_unchanged(&p, &od, i);
                } else if i / 512 == 2000 / 512 {
                    // The bad element's chunk goes element by element (the scalar
                    // arithmetic, unfused): close to the tier op, not always the same bits.
                    for k in 0..3 {
                        assert!((o[k][i] - base[k][i]).abs() < 1e-3, "euler {i}");
                        assert!((od[k][i] - dbase[k][i]).abs() < 1e-3, "deskew {i}");
                    }
                } else {
                    for k in 0..3 {
                        assert_eq!(o[k][i].to_bits(), base[k][i].to_bits(), "euler {i}");
                        assert_eq!(od[k][i].to_bits(), dbase[k][i].to_bits(), "deskew {i}");
                    }
                }
            }
        }
    }
}

/// A bad element only in the last partial vector (the masked tail): the tail's chunk test
/// must see it — and only the live lanes — on every tier, in place and out of place.
#[test]
fn bad_element_in_the_masked_tail_is_seen() {
    const M: usize = 512 + 16 + 3;
    for e in engines() {
        for (bad, ip) in [(M - 1, false), (M - 1, true), (M - 3, true)] {
            let mut q = quats_f32(&sample_quats(M, 5)).to_wxyz();
            let p = sample_points(M, 6);
            let p: Cloud = std::array::from_fn(|k| to_f32(&p[k]));
            q[bad] = [0.0; 4];
            let q = QuatBatch::from_wxyz(&q);
            let mut o: Cloud = if ip { p.clone() } else { std::array::from_fn(|_| vec![0.0; M]) };
            let [a, b, c] = &mut o;
            let r = if ip {
                w::rotate_points_in_place(&e, q.as_ref(), [a, b, c], Validation::Strict)
            } else {
                w::rotate_points(
                    &e,
                    q.as_ref(),
                    [&p[0], &p[1], &p[2]],
                    [a, b, c],
                    Validation::Strict,
                )
            };
            let err = r.unwrap_err();
            assert_eq!((err.kind(), err.index()), (ErrorKind::InvalidQuaternion, Some(bad)));
            if ip {
                assert!(bits(&o) == bits(&p), "{}: in place, unchanged on error", e.tier());
            }
            let [a, b, c] = &mut o;
            let v = Validation::SkipAndFlag;
            let rep = w::rotate_points(&e, q.as_ref(), [&p[0], &p[1], &p[2]], [a, b, c], v);
            assert_eq!(rep.unwrap().skipped, vec![bad], "{}", e.tier());
        }
    }
}
