//! Integration tests: batches of rotations, against an independent f64 reference.
//!
//! The reference works on 3×3 matrices (elementary rotations multiplied out, quaternion →
//! matrix by the textbook formula), so it shares no code path with the batch kernels.

// Index loops over several parallel SoA arrays read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

mod algebra;
mod apply;
mod euler;
mod fused;
mod haar;
mod scalar_layer;
mod validation;

use rotbatch::batch::{EulerSeq, QuatBatch};
use rotbatch::dispatch::{Engine, Tier};

/// Lengths around every lane width (4, 8, 16), the in-L1 chunk (512) and a long tail.
const LENS: &[usize] = &[0, 1, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 33, 511, 512, 513, 1023];

type M3 = [[f64; 3]; 3];

fn all_seqs() -> Vec<EulerSeq> {
    EulerSeq::ALL.to_vec()
}

fn axis_indices(seq: EulerSeq) -> [usize; 3] {
    use rotbatch::rotation::Axis;
    seq.axes().map(|a| match a {
        Axis::X => 0,
        Axis::Y => 1,
        Axis::Z => 2,
    })
}

fn qmul64(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn normalize64(q: [f64; 4]) -> [f64; 4] {
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    q.map(|c| c / n)
}

/// Matrix of `q/|q|`.
fn quat_mat64(q: [f64; 4]) -> M3 {
    let [w, x, y, z] = normalize64(q);
    [
        [w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z],
    ]
}

fn elem64(axis: usize, a: f64) -> M3 {
    let (s, c) = a.sin_cos();
    match axis {
        0 => [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]],
        1 => [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
        _ => [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
    }
}

fn matmul64(a: &M3, b: &M3) -> M3 {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

fn apply64(m: &M3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

/// Intrinsic `ABC`: `R_A(a)·R_B(b)·R_C(c)`; extrinsic `abc`: `R_c(c)·R_b(b)·R_a(a)`.
fn euler_mat64(seq: EulerSeq, ang: [f64; 3]) -> M3 {
    let ax = axis_indices(seq);
    let m: [M3; 3] = std::array::from_fn(|k| elem64(ax[k], ang[k]));
    if seq.is_intrinsic() {
        matmul64(&matmul64(&m[0], &m[1]), &m[2])
    } else {
        matmul64(&matmul64(&m[2], &m[1]), &m[0])
    }
}

fn mat_dist(a: &M3, b: &M3) -> f64 {
    let mut d: f64 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            d = d.max((a[i][j] - b[i][j]).abs());
        }
    }
    d
}

/// Deterministic unit quaternions for length sweeps.
fn sample_quats(n: usize, seed: u64) -> QuatBatch<f64> {
    QuatBatch::random(n, seed)
}

/// Deterministic points in [-100, 100]³ (SoA).
fn sample_points(n: usize, seed: u64) -> [Vec<f64>; 3] {
    let mut r = rotbatch::batch::Xoshiro256::from_seed(seed);
    std::array::from_fn(|_| (0..n).map(|_| 200.0 * r.next_f64() - 100.0).collect())
}

fn to_f32(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

fn quats_f32(q: &QuatBatch<f64>) -> QuatBatch<f32> {
    let v: Vec<[f32; 4]> = q.to_wxyz().iter().map(|c| c.map(|x| x as f32)).collect();
    QuatBatch::from_wxyz(&v)
}

/// An engine for every tier this CPU runs (the rest are skipped, and say so once).
fn engines() -> Vec<Engine> {
    static NOTE: std::sync::Once = std::sync::Once::new();
    NOTE.call_once(|| {
        for t in Tier::ALL.iter().filter(|t| !t.is_supported()) {
            eprintln!("batch tests: tier {t} not supported here, skipped");
        }
    });
    Tier::available().into_iter().map(|t| Engine::with_tier(t).unwrap()).collect()
}

/// The batch point functions with points as slice arrays, for terse tests.
mod w {
    use rotbatch::Result;
    use rotbatch::batch::{
        self, AngleUnit, BatchReport, EulerSeq, MatBatch, QuatBatchRef, Validation,
    };
    use rotbatch::dispatch::{Engine, SimdReal};
    use rotbatch::points::{SoaMut, SoaRef};

    type Src<'a, T> = [&'a [T]; 3];
    type Dst<'a, T> = [&'a mut [T]; 3];

    fn r<'a, T: SimdReal>(s: Src<'a, T>) -> Result<SoaRef<'a, T>> {
        SoaRef::new(s[0], s[1], s[2])
    }
    fn m<'a, T: SimdReal>(d: Dst<'a, T>) -> Result<SoaMut<'a, T>> {
        let [a, b, c] = d;
        SoaMut::new(a, b, c)
    }

    pub(super) fn sandwich_per_point<T: SimdReal>(
        e: &Engine,
        q: QuatBatchRef<'_, T>,
        s: Src<'_, T>,
        d: Dst<'_, T>,
    ) -> Result<()> {
        batch::sandwich_per_point(e, q, r(s)?, m(d)?)
    }
    pub(super) fn par_sandwich_per_point<T: SimdReal>(
        e: &Engine,
        q: QuatBatchRef<'_, T>,
        s: Src<'_, T>,
        d: Dst<'_, T>,
    ) -> Result<()> {
        batch::par_sandwich_per_point(e, q, r(s)?, m(d)?)
    }
    pub(super) fn sandwich_per_point_in_place<T: SimdReal>(
        e: &Engine,
        q: QuatBatchRef<'_, T>,
        p: Dst<'_, T>,
    ) -> Result<()> {
        batch::sandwich_per_point_in_place(e, q, m(p)?)
    }
    pub(super) fn par_sandwich_per_point_in_place<T: SimdReal>(
        e: &Engine,
        q: QuatBatchRef<'_, T>,
        p: Dst<'_, T>,
    ) -> Result<()> {
        batch::par_sandwich_per_point_in_place(e, q, m(p)?)
    }
    pub(super) fn matrix_in_register_per_point<T: SimdReal>(
        e: &Engine,
        q: QuatBatchRef<'_, T>,
        s: Src<'_, T>,
        d: Dst<'_, T>,
    ) -> Result<()> {
        batch::matrix_in_register_per_point(e, q, r(s)?, m(d)?)
    }
    pub(super) fn par_matrix_in_register_per_point<T: SimdReal>(
        e: &Engine,
        q: QuatBatchRef<'_, T>,
        s: Src<'_, T>,
        d: Dst<'_, T>,
    ) -> Result<()> {
        batch::par_matrix_in_register_per_point(e, q, r(s)?, m(d)?)
    }
    pub(super) fn par_apply_matrices<T: SimdReal>(
        e: &Engine,
        mb: &MatBatch<T>,
        s: Src<'_, T>,
        d: Dst<'_, T>,
    ) -> Result<()> {
        batch::par_apply_matrices(e, mb, r(s)?, m(d)?)
    }
    pub(super) fn apply_matrices<T: SimdReal>(
        e: &Engine,
        mb: &MatBatch<T>,
        s: Src<'_, T>,
        d: Dst<'_, T>,
    ) -> Result<()> {
        batch::apply_matrices(e, mb, r(s)?, m(d)?)
    }
    pub(super) fn rotate_points<T: SimdReal>(
        e: &Engine,
        q: QuatBatchRef<'_, T>,
        s: Src<'_, T>,
        d: Dst<'_, T>,
        v: Validation,
    ) -> Result<BatchReport> {
        batch::rotate_points(e, q, r(s)?, m(d)?, v)
    }
    pub(super) fn rotate_points_in_place<T: SimdReal>(
        e: &Engine,
        q: QuatBatchRef<'_, T>,
        p: Dst<'_, T>,
        v: Validation,
    ) -> Result<BatchReport> {
        batch::rotate_points_in_place(e, q, m(p)?, v)
    }
    pub(super) fn rotate_points_euler<T: SimdReal>(
        e: &Engine,
        seq: EulerSeq,
        u: AngleUnit,
        a: Src<'_, T>,
        s: Src<'_, T>,
        d: Dst<'_, T>,
        v: Validation,
    ) -> Result<BatchReport> {
        batch::rotate_points_euler(e, seq, u, a, r(s)?, m(d)?, v)
    }
    pub(super) fn rotate_points_euler_in_place<T: SimdReal>(
        e: &Engine,
        seq: EulerSeq,
        u: AngleUnit,
        a: Src<'_, T>,
        p: Dst<'_, T>,
        v: Validation,
    ) -> Result<BatchReport> {
        batch::rotate_points_euler_in_place(e, seq, u, a, m(p)?, v)
    }
    pub(super) fn deskew_points<T: SimdReal>(
        e: &Engine,
        q0: [T; 4],
        q1: [T; 4],
        t: &[T],
        s: Src<'_, T>,
        d: Dst<'_, T>,
        v: Validation,
    ) -> Result<BatchReport> {
        batch::deskew_points(e, q0, q1, t, r(s)?, m(d)?, v)
    }
    pub(super) fn deskew_points_in_place<T: SimdReal>(
        e: &Engine,
        q0: [T; 4],
        q1: [T; 4],
        t: &[T],
        p: Dst<'_, T>,
        v: Validation,
    ) -> Result<BatchReport> {
        batch::deskew_points_in_place(e, q0, q1, t, m(p)?, v)
    }
}

#[test]
fn store_orders_views_and_alignment() {
    use rotbatch::ErrorKind;
    use rotbatch::batch::{QuatBatchMut, QuatBatchRef};
    let wxyz = [[1.0f32, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]];
    let a = QuatBatch::from_wxyz(&wxyz);
    assert_eq!(a.to_wxyz(), wxyz);
    assert_eq!(a.w(), [1.0, 5.0]);
    assert_eq!(a.z(), [4.0, 8.0]);
    let b = QuatBatch::from_xyzw(&[[2.0f32, 3.0, 4.0, 1.0], [6.0, 7.0, 8.0, 5.0]]);
    assert_eq!(b.to_wxyz(), wxyz);
    assert_eq!(b.to_xyzw()[0], [2.0, 3.0, 4.0, 1.0]);
    for n in [0, 1, 17, 1023] {
        let q = QuatBatch::<f64>::identity(n);
        for c in [q.w(), q.x(), q.y(), q.z()] {
            assert_eq!(c.as_ptr() as usize % 64, 0, "n = {n}");
        }
        assert_eq!(q.clone().w().as_ptr() as usize % 64, 0);
    }
    let (w, x, y, z) = ([1.0f64; 3], [0.0; 3], [0.0; 3], [0.0; 2]);
    let e = QuatBatchRef::new(&w, &x, &y, &z).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::LengthMismatch);
    let v = QuatBatchRef::new(&w, &x, &y, &w).unwrap();
    assert_eq!(v.get(2), Some([1.0, 0.0, 0.0, 1.0]));
    assert_eq!(v.get(3), None);
    assert_eq!(v.to_owned().to_wxyz(), vec![[1.0, 0.0, 0.0, 1.0]; 3]);
    let (mut w2, mut x2, mut y2, mut z2) = ([0.0f64; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
    let mut m = QuatBatchMut::new(&mut w2, &mut x2, &mut y2, &mut z2).unwrap();
    m.set(1, [1.0, 2.0, 3.0, 4.0]);
    assert_eq!(m.as_ref().get(1), Some([1.0, 2.0, 3.0, 4.0]));
}

#[test]
fn per_point_roofs_copy_the_points_on_every_tier_and_check_lengths() {
    use rotbatch::PointCloud;
    use rotbatch::batch::{
        par_euler_roof, par_quat_roof, par_quat_roof_in_place, par_quat_roof_in_place_strict,
    };
    for n in [0usize, 1, 17, 1023, 300_000] {
        let q = QuatBatch::<f32>::random(n, 3);
        let src = PointCloud::<f32>::from_fn(n, |i| [i as f32, -(i as f32), 0.5]);
        let angles = vec![0.25_f32; n];
        for e in engines() {
            let mut dst = PointCloud::<f32>::zeros(n);
            par_quat_roof(&e, q.as_ref(), &src, &mut dst).unwrap();
            assert_eq!(dst.to_aos(), src.to_aos(), "{:?} n={n}", e.tier());
            let mut dst = PointCloud::<f32>::zeros(n);
            par_euler_roof(&e, [&angles, &angles, &angles], &src, &mut dst).unwrap();
            assert_eq!(dst.to_aos(), src.to_aos(), "{:?} n={n}", e.tier());
            // In place the roofs write the points back unchanged.
            let mut c = src.clone();
            par_quat_roof_in_place(&e, q.as_ref(), &mut c).unwrap();
            par_quat_roof_in_place_strict(&e, q.as_ref(), &mut c).unwrap();
            assert_eq!(c.to_aos(), src.to_aos(), "{:?} n={n}", e.tier());
        }
    }
    let e = Engine::best();
    let q = QuatBatch::<f32>::random(4, 3);
    let (src, mut dst) = (PointCloud::<f32>::zeros(5), PointCloud::<f32>::zeros(5));
    assert!(par_quat_roof(&e, q.as_ref(), &src, &mut dst).is_err());
    let short = [0.0_f32; 4];
    assert!(par_euler_roof(&e, [&short, &short, &short], &src, &mut dst).is_err());
    assert!(par_quat_roof_in_place_strict(&e, q.as_ref(), &mut dst).is_err());
}
