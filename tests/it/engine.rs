//! Integration tests: the engine (point store, kernels on every tier, dispatch, threads).
//!
//! Every tier this CPU runs is forced in turn and checked against the scalar tier and an f64
//! reference, within the bound documented in `rotbatch::dispatch` (4ε per matrix row, 16ε
//! for the quaternion sandwich); tiers the CPU cannot run are skipped with a message.

use rotbatch::dispatch::{
    CHUNK_QUANTUM, DEFAULT_PAR_THRESHOLD, DEFAULT_STREAM_THRESHOLD_BYTES, Engine, SimdReal,
    StorePolicy, Tier,
};
use rotbatch::kernel::{Affine, Affine2};
use rotbatch::points::{ALIGN, PointCloud, PointCloud2, SoaMut, SoaRef};
use rotbatch::{ErrorKind, Real};

/// Lengths around every tier's lane count (1, 4, 8, 16), an AoS block (64) and 1023.
const LENS: &[usize] = &[0, 1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 33, 63, 64, 65, 127, 1023];

fn tiers() -> Vec<Tier> {
    for t in Tier::ALL {
        if !t.is_supported() {
            println!("skipping SIMD tier {t}: not supported by this CPU");
        }
    }
    Tier::available()
}

/// Deterministic points in [-8, 8)³ (xorshift).
fn points<T: Real>(n: usize, seed: u64) -> Vec<[T; 3]> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        T::from_f64((s >> 11) as f64 / (1u64 << 53) as f64 * 16.0 - 8.0)
    };
    (0..n).map(|_| [next(), next(), next()]).collect()
}

/// A unit quaternion [w, x, y, z] and its rotation matrix (row-major), both rounded to T.
fn rotation<T: Real>() -> ([T; 4], [T; 9]) {
    let (w, x, y, z) = (0.7f64, -0.3, 0.5, 0.4);
    let n = (w * w + x * x + y * y + z * z).sqrt();
    let (w, x, y, z) = (w / n, x / n, y / n, z / n);
    let m = [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    ];
    ([w, x, y, z].map(T::from_f64), m.map(T::from_f64))
}

fn affine_coeffs<T: Real>() -> [T; 12] {
    let (_, m) = rotation::<T>();
    let s = T::from_f64(1.75);
    [
        m[0] * s,
        m[1] * s,
        m[2] * s,
        T::from_f64(3.5),
        m[3] * s,
        m[4] * s,
        m[5] * s,
        T::from_f64(-20.25),
        m[6] * s,
        m[7] * s,
        m[8] * s,
        T::from_f64(0.125),
    ]
}

/// Exact-ish f64 reference of the affine map, and the per-coordinate error bound
/// `k ε (Σ_j |m_ij| |p_j| + |t_i|)`.
fn affine_ref<T: Real>(a: &[T; 12], p: [T; 3], k: f64) -> ([f64; 3], [f64; 3]) {
    let a = a.map(T::to_f64);
    let p = p.map(T::to_f64);
    let eps = T::EPSILON.to_f64();
    let mut out = [0.0; 3];
    let mut bound = [0.0; 3];
    for r in 0..3 {
        let row = &a[4 * r..4 * r + 4];
        out[r] = row[0] * p[0] + row[1] * p[1] + row[2] * p[2] + row[3];
        let mag = row[0].abs() * p[0].abs()
            + row[1].abs() * p[1].abs()
            + row[2].abs() * p[2].abs()
            + row[3].abs();
        // The tiny absolute floor covers results that are exactly zero.
        bound[r] = k * eps * mag + f64::MIN_POSITIVE;
    }
    (out, bound)
}

fn matrix_as_affine<T: Real>(m: &[T; 9]) -> [T; 12] {
    Affine::from_matrix_translation(m, [T::ZERO; 3]).0
}

/// The f64 reference of the quaternion sandwich (unit q), with bound 16 ε |p|.
fn quat_ref<T: Real>(q: &[T; 4], p: [T; 3]) -> ([f64; 3], f64) {
    let [w, x, y, z] = q.map(T::to_f64);
    let n2 = w * w + x * x + y * y + z * z;
    // The rotation matrix of q / |q|, exactly the map q p q̄ / |q|² (q is unit up to rounding).
    let m = [
        (w * w + x * x - y * y - z * z) / n2,
        2.0 * (x * y - w * z) / n2,
        2.0 * (x * z + w * y) / n2,
        2.0 * (x * y + w * z) / n2,
        (w * w - x * x + y * y - z * z) / n2,
        2.0 * (y * z - w * x) / n2,
        2.0 * (x * z - w * y) / n2,
        2.0 * (y * z + w * x) / n2,
        (w * w - x * x - y * y + z * z) / n2,
    ];
    let p = p.map(T::to_f64);
    let out = [0, 1, 2].map(|r| m[3 * r] * p[0] + m[3 * r + 1] * p[1] + m[3 * r + 2] * p[2]);
    let norm = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    (out, 16.0 * T::EPSILON.to_f64() * norm + f64::MIN_POSITIVE)
}

fn assert_close<T: Real>(what: &str, got: &[[T; 3]], want: &[([f64; 3], [f64; 3])]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, (w, b))) in got.iter().zip(want).enumerate() {
        for c in 0..3 {
            let err = (g[c].to_f64() - w[c]).abs();
            assert!(
                err <= b[c],
                "{what}: point {i} coord {c}: got {} want {} err {err:e} > {:e}",
                g[c],
                w[c],
                b[c]
            );
        }
    }
}

/// Runs `f` (an in-place or out-of-place 3D operation) and returns the points.
fn run_out<T: SimdReal>(
    e: &Engine,
    src: &[[T; 3]],
    f: impl Fn(&Engine, SoaRef<'_, T>, SoaMut<'_, T>) -> rotbatch::Result<()>,
) -> Vec<[T; 3]> {
    let s = PointCloud::from_aos(src);
    let mut d = PointCloud::zeros(src.len());
    f(e, s.as_soa(), d.as_soa_mut()).unwrap();
    d.to_aos()
}

fn run_in<T: SimdReal>(
    e: &Engine,
    src: &[[T; 3]],
    f: impl Fn(&Engine, SoaMut<'_, T>) -> rotbatch::Result<()>,
) -> Vec<[T; 3]> {
    let mut c = PointCloud::from_aos(src);
    f(e, c.as_soa_mut()).unwrap();
    c.to_aos()
}

fn engines(tier: Tier) -> [Engine; 2] {
    let e = Engine::with_tier(tier).unwrap();
    [e.with_store_policy(StorePolicy::Ordinary), e.with_store_policy(StorePolicy::Streaming)]
}

fn check_linear<T: SimdReal>() {
    let (q, m) = rotation::<T>();
    let a = affine_coeffs::<T>();
    let scalar = Engine::with_tier(Tier::Scalar).unwrap();
    for &n in LENS {
        let p = points::<T>(n, n as u64 + 1);
        let want_m: Vec<_> = p.iter().map(|&p| affine_ref(&matrix_as_affine(&m), p, 4.0)).collect();
        let want_a: Vec<_> = p.iter().map(|&p| affine_ref(&a, p, 4.0)).collect();
        let want_q: Vec<_> = p.iter().map(|&p| quat_ref(&q, p)).map(|(o, b)| (o, [b; 3])).collect();
        // Two results of one tier differ by at most twice the bound (both are within it).
        let twice = |w: &[([f64; 3], [f64; 3])], s: &[[T; 3]]| -> Vec<([f64; 3], [f64; 3])> {
            w.iter().zip(s).map(|((_, b), s)| (s.map(T::to_f64), b.map(|b| 2.0 * b))).collect()
        };
        let sm = run_out(&scalar, &p, |e, s, d| e.matrix(&m, s, d));
        let sa = run_out(&scalar, &p, |e, s, d| e.affine(&a, s, d));
        let sq = run_out(&scalar, &p, |e, s, d| e.quat(&q, s, d));
        for tier in tiers() {
            for e in engines(tier) {
                let tag =
                    |op: &str| format!("{} {tier} {:?} {op} n={n}", T::NAME, e.store_policy());
                let got = run_out(&e, &p, |e, s, d| e.matrix(&m, s, d));
                assert_close(&tag("matrix"), &got, &want_m);
                assert_close(&tag("matrix vs scalar"), &got, &twice(&want_m, &sm));
                let inp = run_in(&e, &p, |e, d| e.matrix_in_place(&m, d));
                assert_eq!(inp, got, "{}: in place == out of place", tag("matrix"));

                let got = run_out(&e, &p, |e, s, d| e.affine(&a, s, d));
                assert_close(&tag("affine"), &got, &want_a);
                assert_close(&tag("affine vs scalar"), &got, &twice(&want_a, &sa));
                let inp = run_in(&e, &p, |e, d| e.affine_in_place(&a, d));
                assert_eq!(inp, got, "{}: in place == out of place", tag("affine"));

                let got = run_out(&e, &p, |e, s, d| e.quat(&q, s, d));
                assert_close(&tag("quat"), &got, &want_q);
                assert_close(&tag("quat vs scalar"), &got, &twice(&want_q, &sq));
                let inp = run_in(&e, &p, |e, d| e.quat_in_place(&q, d));
                assert_eq!(inp, got, "{}: in place == out of place", tag("quat"));

                // AoS runs the same arithmetic: bit-identical to SoA on the same tier.
                let mut aos = p.clone();
                e.aos_matrix_in_place(&m, &mut aos[..]).unwrap();
                let soa = run_in(&e, &p, |e, d| e.matrix_in_place(&m, d));
                assert_eq!(aos, soa, "{}", tag("aos matrix"));
                let mut aos = p.clone();
                e.aos_affine_in_place(&a, &mut aos[..]).unwrap();
                let soa = run_in(&e, &p, |e, d| e.affine_in_place(&a, d));
                assert_eq!(aos, soa, "{}", tag("aos affine"));
                let mut aos = p.clone();
                e.aos_quat_in_place(&q, &mut aos[..]).unwrap();
                let soa = run_in(&e, &p, |e, d| e.quat_in_place(&q, d));
                assert_eq!(aos, soa, "{}", tag("aos quat"));

                let copy = run_out(&e, &p, |e, s, d| e.copy(s, d));
                assert_eq!(copy, p, "{}", tag("copy"));
                let touched = run_in(&e, &p, |e, d| e.touch_in_place(d));
                assert_eq!(touched, p, "{}", tag("touch"));
            }
        }
    }
}

#[test]
fn linear_kernels_every_tier_f32() {
    check_linear::<f32>();
}

#[test]
fn linear_kernels_every_tier_f64() {
    check_linear::<f64>();
}

#[test]
fn unfused_tiers_are_bit_identical() {
    let (q, m) = rotation::<f32>();
    let p = points::<f32>(1023, 9);
    let s = Engine::with_tier(Tier::Scalar).unwrap();
    let w = Engine::with_tier(Tier::Wide).unwrap();
    assert_eq!(
        run_out(&s, &p, |e, a, b| e.matrix(&m, a, b)),
        run_out(&w, &p, |e, a, b| e.matrix(&m, a, b))
    );
    assert_eq!(
        run_out(&s, &p, |e, a, b| e.quat(&q, a, b)),
        run_out(&w, &p, |e, a, b| e.quat(&q, a, b))
    );
}

#[test]
fn glam_aos_in_place() {
    let (_, m) = rotation::<f32>();
    let p = points::<f32>(100, 3);
    for tier in tiers() {
        let e = Engine::with_tier(tier).unwrap();
        let mut v: Vec<glam::Vec3> = p.iter().map(|&a| glam::Vec3::from_array(a)).collect();
        e.aos_matrix_in_place(&m, &mut v[..]).unwrap();
        let mut arr = p.clone();
        e.aos_matrix_in_place(&m, &mut arr[..]).unwrap();
        assert_eq!(v.iter().map(|v| v.to_array()).collect::<Vec<_>>(), arr, "{tier}");

        let (_, md) = rotation::<f64>();
        let pd = points::<f64>(77, 4);
        let mut v: Vec<glam::DVec3> = pd.iter().map(|&a| glam::DVec3::from_array(a)).collect();
        e.aos_matrix_in_place(&md, &mut v[..]).unwrap();
        let want = run_in(&e, &pd, |e, d| e.matrix_in_place(&md, d));
        assert_eq!(v.iter().map(|v| v.to_array()).collect::<Vec<_>>(), want, "{tier} f64");
    }
}

/// Streaming stores into caller slices at every misalignment give the same bits as
/// ordinary stores (the head is peeled, misaligned y/z fall back to ordinary stores).
#[test]
fn streaming_into_misaligned_slices() {
    let (_, m) = rotation::<f32>();
    let n = 301;
    let p = points::<f32>(n, 5);
    let src = PointCloud::from_aos(&p);
    for tier in tiers() {
        let [ord, stream] = engines(tier);
        let want = run_out(&ord, &p, |e, s, d| e.matrix(&m, s, d));
        for (ox, oy, oz) in [(1, 0, 0), (3, 5, 7), (15, 2, 9), (0, 1, 0)] {
            let mut bx = vec![0.0f32; n + 16];
            let mut by = vec![0.0f32; n + 16];
            let mut bz = vec![0.0f32; n + 16];
            let dst =
                SoaMut::new(&mut bx[ox..ox + n], &mut by[oy..oy + n], &mut bz[oz..oz + n]).unwrap();
            stream.matrix(&m, &src, dst).unwrap();
            let got: Vec<_> = (0..n).map(|i| [bx[ox + i], by[oy + i], bz[oz + i]]).collect();
            assert_eq!(got, want, "{tier} offsets {ox},{oy},{oz}");
            assert!(
                bx[..ox].iter().chain(&bx[ox + n..]).all(|&v| v == 0.0),
                "wrote outside the view"
            );
        }
    }
}

#[test]
fn planar_affine_every_tier() {
    let a = Affine2::<f64>::rotation(0.6).0;
    let a = [a[0], a[1], 1.5, a[3], a[4], -2.0];
    for tier in tiers() {
        let e = Engine::with_tier(tier).unwrap();
        for &n in LENS {
            let p: Vec<[f64; 2]> = points::<f64>(n, 7).iter().map(|p| [p[0], p[1]]).collect();
            let src = PointCloud2::from_aos(&p);
            let mut dst = PointCloud2::zeros(n);
            e.affine2(&a, &src, &mut dst).unwrap();
            let mut ip = src.clone();
            e.affine2_in_place(&a, &mut ip).unwrap();
            assert_eq!(ip.to_aos(), dst.to_aos(), "{tier} n={n}");
            for (g, p) in dst.to_aos().iter().zip(&p) {
                let want = [a[0] * p[0] + a[1] * p[1] + a[2], a[3] * p[0] + a[4] * p[1] + a[5]];
                for c in 0..2 {
                    let b = 4.0
                        * f64::EPSILON
                        * (a[3 * c].abs() * p[0].abs()
                            + a[3 * c + 1].abs() * p[1].abs()
                            + a[3 * c + 2].abs());
                    assert!((g[c] - want[c]).abs() <= b, "{tier} n={n}");
                }
            }
        }
    }
    // Parallel planar == serial, bit for bit.
    let p: Vec<[f32; 2]> = points::<f32>(3001, 12).iter().map(|p| [p[0], p[1]]).collect();
    let a32 = Affine2::<f32>::rotation(-1.1).0;
    for tier in tiers() {
        let e = Engine::with_tier(tier).unwrap().with_par_threshold(256);
        let mut serial = PointCloud2::from_aos(&p);
        e.affine2_in_place(&a32, &mut serial).unwrap();
        let mut par = PointCloud2::from_aos(&p);
        pool(2).install(|| e.par_affine2_in_place(&a32, &mut par).unwrap());
        assert_eq!(par.to_aos(), serial.to_aos(), "{tier} planar parallel");
        let src = PointCloud2::from_aos(&p);
        let mut out = PointCloud2::zeros(p.len());
        pool(2).install(|| e.par_affine2(&a32, &src, &mut out).unwrap());
        assert_eq!(out.to_aos(), serial.to_aos(), "{tier} planar parallel out of place");
        let mut short = PointCloud2::zeros(p.len() - 1);
        let err = e.par_affine2(&a32, &src, &mut short).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::LengthMismatch);
    }
    // Eqs. (1)–(2): a quarter turn takes (1, 0) to (0, 1).
    let mut c = PointCloud2::from_aos(&[[1.0f64, 0.0]]);
    Engine::best()
        .affine2_in_place(&Affine2::rotation(std::f64::consts::FRAC_PI_2).0, &mut c)
        .unwrap();
    let r = c.to_aos()[0];
    assert!(r[0].abs() < 1e-15 && (r[1] - 1.0).abs() < 1e-15, "{r:?}");
}

#[test]
fn pivot_rotation_fixes_the_pivot() {
    let (_, m) = rotation::<f64>();
    let c = [1.0, -2.0, 3.0];
    let p = points::<f64>(50, 11);
    let mut pts: Vec<[f64; 3]> = p.clone();
    pts.push(c);
    for tier in tiers() {
        let e = Engine::with_tier(tier).unwrap();
        let mut cloud = PointCloud::from_aos(&pts);
        e.matrix_about_in_place(&m, c, &mut cloud).unwrap();
        let got = cloud.to_aos();
        let last = got[pts.len() - 1];
        for k in 0..3 {
            assert!((last[k] - c[k]).abs() < 1e-14, "{tier}: pivot moved to {last:?}");
        }
        for (g, p) in got.iter().zip(&p) {
            let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
            for r in 0..3 {
                let want = m[3 * r] * d[0] + m[3 * r + 1] * d[1] + m[3 * r + 2] * d[2] + c[r];
                assert!((g[r] - want).abs() < 1e-13, "{tier}");
            }
        }
    }
}

fn pool(t: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap()
}

/// The parallel path equals the serial path bit for bit, in pools of 1 and 2 threads, for
/// lengths around the (lowered) threshold and chunk edges.
#[test]
fn parallel_is_bit_identical_to_serial() {
    let (q, m) = rotation::<f32>();
    let a = affine_coeffs::<f32>();
    let thr = 4 * CHUNK_QUANTUM;
    let lens = [thr - 1, thr, thr + 1, 2 * thr + 17, 5 * thr + CHUNK_QUANTUM - 1, 4099];
    for tier in tiers() {
        for base in engines(tier) {
            let e = base.with_par_threshold(thr);
            for &n in &lens {
                let p = points::<f32>(n, n as u64);
                let serial_m = run_out(&base, &p, |e, s, d| e.matrix(&m, s, d));
                let serial_a = run_in(&base, &p, |e, d| e.affine_in_place(&a, d));
                let serial_q = run_out(&base, &p, |e, s, d| e.quat(&q, s, d));
                let mut serial_aos = p.clone();
                base.aos_matrix_in_place(&m, &mut serial_aos[..]).unwrap();
                for t in [1, 2] {
                    pool(t).install(|| {
                        let tag = format!("{tier} {:?} n={n} threads={t}", e.store_policy());
                        assert_eq!(
                            run_out(&e, &p, |e, s, d| e.par_matrix(&m, s, d)),
                            serial_m,
                            "{tag}"
                        );
                        assert_eq!(
                            run_in(&e, &p, |e, d| e.par_affine_in_place(&a, d)),
                            serial_a,
                            "{tag}"
                        );
                        assert_eq!(
                            run_out(&e, &p, |e, s, d| e.par_quat(&q, s, d)),
                            serial_q,
                            "{tag}"
                        );
                        let mut aos = p.clone();
                        e.par_aos_matrix_in_place(&m, &mut aos[..]).unwrap();
                        assert_eq!(aos, serial_aos, "{tag} aos");
                        let mut aos = p.clone();
                        e.par_aos_affine_in_place(&a, &mut aos[..]).unwrap();
                        let mut want = p.clone();
                        base.aos_affine_in_place(&a, &mut want[..]).unwrap();
                        assert_eq!(aos, want, "{tag} aos affine");
                    });
                }
            }
        }
    }
}

#[test]
fn non_finite_coefficients_are_errors() {
    let e = Engine::best();
    let mut c = PointCloud::<f32>::from_aos(&[[1.0, 2.0, 3.0]]);
    let mut m = rotation::<f32>().1;
    m[4] = f32::NAN;
    let err = e.matrix_in_place(&m, &mut c).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::NonFinite);
    assert_eq!(err.index(), Some(4));
    assert!(err.to_string().contains("NaN"), "{err}");
    assert_eq!(c.to_aos(), vec![[1.0, 2.0, 3.0]], "points untouched on error");

    let mut a = affine_coeffs::<f32>();
    a[11] = f32::INFINITY;
    assert_eq!(e.par_affine_in_place(&a, &mut c).unwrap_err().index(), Some(11));
    let q = [f32::NEG_INFINITY, 0.0, 0.0, 0.0];
    let src = c.clone();
    assert_eq!(e.quat(&q, &src, &mut c).unwrap_err().kind(), ErrorKind::NonFinite);
    let mut aos = [[0.0f64; 3]; 2];
    assert_eq!(
        e.aos_matrix_in_place(&[f64::NAN; 9], &mut aos[..]).unwrap_err().kind(),
        ErrorKind::NonFinite
    );
    let err =
        e.matrix_about_in_place(&rotation::<f32>().1, [0.0, f32::NAN, 0.0], &mut c).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::NonFinite);
    let mut p2 = PointCloud2::<f32>::zeros(3);
    assert_eq!(
        e.affine2_in_place(&[1.0, 0.0, f32::NAN, 0.0, 1.0, 0.0], &mut p2).unwrap_err().index(),
        Some(2)
    );
}

#[test]
fn mismatched_lengths_are_errors() {
    let (x, y, z) = (vec![0.0f32; 3], vec![0.0f32; 4], vec![0.0f32; 3]);
    let err = PointCloud::try_from_slices(&x, &y, &z).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::LengthMismatch);
    assert!(err.to_string().contains("y has 4"), "{err}");
    let err = PointCloud::try_from_vecs(x.clone(), y.clone(), z.clone()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::LengthMismatch);
    assert_eq!(SoaRef::new(&x, &y, &z).unwrap_err().kind(), ErrorKind::LengthMismatch);
    let (mut a, mut b, mut c) = (x.clone(), y.clone(), z.clone());
    assert_eq!(SoaMut::new(&mut a, &mut b, &mut c).unwrap_err().kind(), ErrorKind::LengthMismatch);
    assert_eq!(PointCloud2::try_from_slices(&x, &y).unwrap_err().kind(), ErrorKind::LengthMismatch);

    let e = Engine::best();
    let src = PointCloud::<f32>::zeros(10);
    let mut dst = PointCloud::<f32>::zeros(11);
    let m = rotation::<f32>().1;
    let err = e.matrix(&m, &src, &mut dst).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::LengthMismatch);
    assert!(err.to_string().contains("10") && err.to_string().contains("11"), "{err}");
    assert_eq!(e.par_copy(&src, &mut dst).unwrap_err().kind(), ErrorKind::LengthMismatch);
}

#[test]
fn tier_parsing_and_selection() {
    assert_eq!("scalar".parse::<Tier>().unwrap(), Tier::Scalar);
    assert_eq!(" Wide ".parse::<Tier>().unwrap(), Tier::Wide);
    assert_eq!("AVX2".parse::<Tier>().unwrap(), Tier::Avx2);
    assert_eq!("avx512".parse::<Tier>().unwrap(), Tier::Avx512);
    let err = "sse4".parse::<Tier>().unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Tier);
    assert!(err.to_string().contains("sse4") && err.to_string().contains("avx512"), "{err}");
    for t in Tier::ALL {
        assert_eq!(t.to_string().parse::<Tier>().unwrap(), t);
    }

    assert_eq!(Tier::from_env_value(None).unwrap(), Tier::best());
    assert_eq!(Tier::from_env_value(Some("")).unwrap(), Tier::best());
    assert_eq!(Tier::from_env_value(Some("scalar")).unwrap(), Tier::Scalar);
    let err = Tier::from_env_value(Some("avx1024")).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Tier);
    assert!(err.to_string().contains("ROTBATCH_TIER=avx1024"), "{err}");

    let avail = Tier::available();
    assert!(avail.contains(&Tier::Scalar) && avail.contains(&Tier::Wide));
    assert_eq!(avail.last(), Some(&Tier::best()));
    for t in Tier::ALL {
        match Engine::with_tier(t) {
            Ok(e) => assert_eq!(e.tier(), t),
            Err(err) => {
                assert!(!t.is_supported());
                assert_eq!(err.kind(), ErrorKind::Tier);
                assert!(Tier::from_env_value(Some(t.name())).is_err());
                assert!(rotbatch::dispatch::run(t, Nop).is_err());
            }
        }
    }
    assert_eq!(Tier::Avx512.lanes::<f32>(), 16);
    assert_eq!(Tier::Avx2.lanes::<f64>(), 4);
    assert_eq!(Tier::Scalar.lanes::<f32>(), 1);
}

struct Nop;
impl rotbatch::kernel::Kernel<f32> for Nop {
    type Output = ();
    #[inline(always)]
    fn run<S: rotbatch::kernel::Simd<f32>>(self, _: S) {}
}

#[test]
fn point_cloud_store() {
    let p = points::<f32>(1000, 1);
    let c = PointCloud::from_aos(&p);
    for s in [c.x(), c.y(), c.z()] {
        assert_eq!(s.as_ptr() as usize % ALIGN, 0);
        assert_eq!(s.len(), 1000);
    }
    let c2 = c.clone();
    assert_eq!(c2.x().as_ptr() as usize % ALIGN, 0);
    assert_eq!(c2, c);
    assert_eq!(c.to_aos(), p);
    assert_eq!(PointCloud::from_vec3s(&c.to_vec3s()), c);
    let d = PointCloud::from_aos(&points::<f64>(5, 2));
    assert_eq!(PointCloud::from_dvec3s(&d.to_dvec3s()), d);
    assert_eq!(PointCloud::from_soa(c.as_soa()), c);

    let lens: Vec<usize> = c.chunks(300).map(|v| v.len()).collect();
    assert_eq!(lens, vec![300, 300, 300, 100]);
    let mut m = c.clone();
    for (k, mut chunk) in m.chunks_mut(256).enumerate() {
        for s in chunk.slices_mut() {
            s.fill(k as f32);
        }
    }
    assert_eq!(m.get(513), Some([2.0; 3]));
    assert_eq!(m.get(1000), None);
    assert!(m.set(0, [7.0, 8.0, 9.0]));
    assert!(!m.set(1000, [0.0; 3]));
    assert_eq!(m.get(0), Some([7.0, 8.0, 9.0]));
    let (a, b) = c.as_soa().split_at(2000);
    assert_eq!((a.len(), b.len()), (1000, 0));
    assert!(PointCloud::<f64>::default().is_empty());
    assert_eq!(c.chunks(0).count(), 1000);
}

#[test]
fn store_policy_auto_switches_on_output_bytes() {
    let e = Engine::best();
    assert_eq!(e.store_policy(), StorePolicy::Auto);
    let t = e.stream_threshold_bytes();
    assert!(!e.streams::<f32>(t / 12 - 1) && e.streams::<f32>(t / 12));
    assert!(e.streams::<f64>(t / 24) && !e.streams::<f64>(t / 24 - 1));
    assert!(e.with_store_policy(StorePolicy::Streaming).streams::<f32>(0));
    assert!(!e.with_store_policy(StorePolicy::Ordinary).streams::<f32>(usize::MAX));
    // A lowered threshold makes Auto stream: same bits as ordinary stores, serial and parallel.
    let (_, m) = rotation::<f32>();
    let p = points::<f32>(2000, 8);
    let auto = e.with_stream_threshold_bytes(1).with_par_threshold(512);
    let ord = e.with_store_policy(StorePolicy::Ordinary);
    let want = run_out(&ord, &p, |e, s, d| e.matrix(&m, s, d));
    assert_eq!(run_out(&auto, &p, |e, s, d| e.matrix(&m, s, d)), want);
    pool(2).install(|| assert_eq!(run_out(&auto, &p, |e, s, d| e.par_matrix(&m, s, d)), want));
}

/// Normalizes (x, y) pairs with the correctly rounded operations only, so every tier must
/// agree with the scalar tier bit for bit: a check of `div`, `sqrt`, `neg` and the tails.
struct Normalize2<'a, T> {
    x: &'a mut [T],
    y: &'a mut [T],
}

impl<T: SimdReal> rotbatch::kernel::Kernel<T> for Normalize2<'_, T> {
    type Output = ();
    #[inline(always)]
    fn run<S: rotbatch::kernel::Simd<T>>(self, s: S) {
        let l = S::LANES;
        let n = self.x.len().min(self.y.len());
        let mut i = 0;
        while i < n {
            let (xs, ys) = (&mut self.x[i..n], &mut self.y[i..n]);
            let (x, y) = (s.load_partial(xs), s.load_partial(ys));
            let r = s.sqrt(s.add(s.mul(x, x), s.mul(y, y)));
            s.store_partial(xs, s.div(x, r));
            s.store_partial(ys, s.neg(s.div(y, r)));
            i += l;
        }
    }
}

#[test]
fn correctly_rounded_ops_agree_on_every_tier() {
    fn run<T: SimdReal>(tier: Tier, p: &[[T; 3]]) -> (Vec<T>, Vec<T>) {
        let mut x: Vec<T> = p.iter().map(|p| p[0]).collect();
        let mut y: Vec<T> = p.iter().map(|p| p[1]).collect();
        rotbatch::dispatch::run(tier, Normalize2 { x: &mut x, y: &mut y }).unwrap();
        (x, y)
    }
    let p32 = points::<f32>(1023, 21);
    let p64 = points::<f64>(77, 22);
    let (s32, s64) = (run(Tier::Scalar, &p32), run(Tier::Scalar, &p64));
    assert!((s32.0[5] * s32.0[5] + s32.1[5] * s32.1[5] - 1.0).abs() < 1e-6);
    assert!(s64.1[3] == -(p64[3][1] / (p64[3][0].powi(2) + p64[3][1].powi(2)).sqrt()));
    for tier in tiers() {
        assert_eq!(run(tier, &p32), s32, "{tier} f32");
        assert_eq!(run(tier, &p64), s64, "{tier} f64");
    }
}

/// Once at a size above the default thresholds: Auto streams, `par_*` splits in a pool of
/// two, and the result still equals the one-thread, ordinary-store result bit for bit.
#[test]
fn default_thresholds_at_moderate_size() {
    let n =
        (DEFAULT_STREAM_THRESHOLD_BYTES / 12).max(DEFAULT_PAR_THRESHOLD) + 3 * CHUNK_QUANTUM + 5;
    let e = Engine::best();
    assert!(e.streams::<f32>(n) && n >= e.par_threshold());
    let (_, m) = rotation::<f32>();
    let p = points::<f32>(n, 31);
    let src = PointCloud::from_aos(&p);
    let mut want = PointCloud::zeros(n);
    e.with_store_policy(StorePolicy::Ordinary).matrix(&m, &src, &mut want).unwrap();
    let mut got = PointCloud::zeros(n);
    pool(2).install(|| e.par_matrix(&m, &src, &mut got).unwrap());
    assert!(got == want, "parallel streaming result differs");
    let mut ip = src.clone();
    pool(2).install(|| e.par_matrix_in_place(&m, &mut ip).unwrap());
    assert!(ip == want, "parallel in-place result differs");
}
