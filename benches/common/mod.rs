//! The workload every benchmark shares: deterministic points, one fixed rotation, the sizes,
//! the criterion settings and the two-thread pool.
//!
//! Each bench binary includes this module and uses a different part of it.
#![allow(dead_code)]

use std::time::Duration;

use criterion::{BenchmarkGroup, Criterion, SamplingMode, measurement::WallTime};

/// Point counts spanning L1 (1k), L2 (64k) and DRAM (1M, 10M).
const FULL_SIZES: [usize; 4] = [1_000, 64_000, 1_000_000, 10_000_000];
/// The quick subset (`ROTBATCH_BENCH_QUICK=1`): enough to prove every bench still runs.
const QUICK_SIZES: [usize; 2] = [1_000, 64_000];

/// True when `ROTBATCH_BENCH_QUICK` is set to anything but `0` or empty.
pub(crate) fn quick() -> bool {
    std::env::var("ROTBATCH_BENCH_QUICK").is_ok_and(|v| !v.is_empty() && v != "0")
}

/// The point counts to run.
pub(crate) fn sizes() -> &'static [usize] {
    if quick() { &QUICK_SIZES } else { &FULL_SIZES }
}

/// The point counts of the f64 groups: in L1, and out of cache at 1M and 10M.
pub(crate) fn sizes_f64() -> &'static [usize] {
    if quick() { &QUICK_SIZES } else { &[1_000, 1_000_000, 10_000_000] }
}

/// Short measurements: the full suite has to fit in about ten minutes on two shared cores.
/// Ratios within one run are what the report quotes, so long runs would buy little.
pub(crate) fn config() -> Criterion {
    let (warm, measure) = if quick() {
        (Duration::from_millis(50), Duration::from_millis(100))
    } else {
        (Duration::from_millis(150), Duration::from_millis(600))
    };
    // Twenty samples: the report quotes the fastest, and on a shared machine more samples
    // mean a better chance that one ran undisturbed.
    Criterion::default()
        .without_plots()
        .warm_up_time(warm)
        .measurement_time(measure)
        .sample_size(20)
        // The report reads the fastest sample and the median: a smaller bootstrap saves a
        // few seconds per hundred benchmarks and changes neither.
        .nresamples(20_000)
}

/// Whether `tier` runs at size `n`. The widest tier runs at every size; the narrower tiers
/// only at the smallest size (in L1) and at 1M (out of cache): that is where tiers differ,
/// and running them at every size would break the suite's ten-minute budget.
pub(crate) fn tier_runs_at(tier: rotbatch::Tier, n: usize) -> bool {
    tier == rotbatch::Tier::best() || n == sizes()[0] || n == 1_000_000
}

/// Whether a two-thread run of `tier` is timed at size `n`: always on the widest tier, and at
/// 1M and above on the narrower ones (below ~100k two threads cost more than they give, see
/// DESIGN.md, so the narrower tiers would only repeat that).
pub(crate) fn two_threads_at(tier: rotbatch::Tier, n: usize) -> bool {
    tier == rotbatch::Tier::best() || (n >= 1_000_000 && tier_runs_at(tier, n))
}

/// Measurement time for the methods of `tier`: the narrower tiers get half the widest's
/// (their relative spread is smaller, being slower, and they are the bulk of the ids).
pub(crate) fn timing_for(group: &mut BenchmarkGroup<'_, WallTime>, tier: rotbatch::Tier) {
    let (warm, measure) = match (quick(), tier == rotbatch::Tier::best()) {
        (true, _) => (Duration::from_millis(50), Duration::from_millis(100)),
        (false, true) => (Duration::from_millis(150), Duration::from_millis(600)),
        (false, false) => (Duration::from_millis(80), Duration::from_millis(300)),
    };
    group.warm_up_time(warm).measurement_time(measure);
}

/// Large inputs take tens of milliseconds per iteration: flat sampling keeps criterion from
/// asking for 55 iterations per sample.
pub(crate) fn sampling_for(group: &mut BenchmarkGroup<'_, WallTime>, n: usize) {
    let large = n >= 1_000_000;
    group.sampling_mode(if large { SamplingMode::Flat } else { SamplingMode::Auto });
    // Out of cache an iteration is long and memory-bound (little run-to-run spread): ten
    // samples keep the suite inside its time budget.
    group.sample_size(if large { 10 } else { 20 });
}

/// The fixed rotation of every benchmark: intrinsic Z-Y-X Euler angles (yaw γ, pitch β,
/// roll α), the paper's eq. (6)–(7) order. Generic angles, far from any axis or lock.
pub(crate) const ALPHA: f64 = 0.4;
/// Pitch β of the benchmark rotation.
pub(crate) const BETA: f64 = -0.9;
/// Yaw γ of the benchmark rotation.
pub(crate) const GAMMA: f64 = 1.3;

/// T = Rz(γ)·Ry(β)·Rx(α), eq. (7), row-major, in f64.
pub(crate) fn matrix_f64() -> [f64; 9] {
    let (sa, ca) = ALPHA.sin_cos();
    let (sb, cb) = BETA.sin_cos();
    let (sg, cg) = GAMMA.sin_cos();
    [
        cb * cg,
        -ca * sg + sa * sb * cg,
        sa * sg + ca * sb * cg,
        cb * sg,
        ca * cg + sa * sb * sg,
        -sa * cg + ca * sb * sg,
        -sb,
        sa * cb,
        ca * cb,
    ]
}

/// The compound quaternion q_z·q_y·q_x of eq. (24)–(25) as [w, x, y, z], in f64.
pub(crate) fn quat_f64() -> [f64; 4] {
    let (sa, ca) = (ALPHA / 2.0).sin_cos();
    let (sb, cb) = (BETA / 2.0).sin_cos();
    let (sg, cg) = (GAMMA / 2.0).sin_cos();
    [
        ca * cb * cg + sa * sb * sg,
        sa * cb * cg - ca * sb * sg,
        ca * sb * cg + sa * cb * sg,
        ca * cb * sg - sa * sb * cg,
    ]
}

/// The benchmark matrix rounded to f32.
pub(crate) fn matrix() -> [f32; 9] {
    matrix_f64().map(|v| v as f32)
}

/// The benchmark quaternion rounded to f32.
pub(crate) fn quat() -> [f32; 4] {
    quat_f64().map(|v| v as f32)
}

/// Three separate coordinate arrays: the structure-of-arrays layout.
#[derive(Clone)]
pub(crate) struct Soa {
    /// x coordinates.
    pub(crate) x: Vec<f32>,
    /// y coordinates.
    pub(crate) y: Vec<f32>,
    /// z coordinates.
    pub(crate) z: Vec<f32>,
}

impl Soa {
    /// `n` deterministic points in a cube of half-width 100 (a fixed-seed generator, so every
    /// run and every method sees the same data).
    pub(crate) fn points(n: usize) -> Self {
        let mut rng = SplitMix(0x5eed_0000_0000_0001);
        let mut s = Self::zeros(n);
        for i in 0..n {
            s.x[i] = rng.unit() * 200.0 - 100.0;
            s.y[i] = rng.unit() * 200.0 - 100.0;
            s.z[i] = rng.unit() * 200.0 - 100.0;
        }
        s
    }

    /// `n` points at the origin (output buffers, touched once so no page fault is timed).
    pub(crate) fn zeros(n: usize) -> Self {
        Self { x: vec![0.0; n], y: vec![0.0; n], z: vec![0.0; n] }
    }

    /// Number of points.
    pub(crate) fn len(&self) -> usize {
        self.x.len()
    }

    /// Point `i` as an array.
    pub(crate) fn get(&self, i: usize) -> [f32; 3] {
        [self.x[i], self.y[i], self.z[i]]
    }
}

/// SplitMix64: tiny, fixed-seed, good enough to scatter benchmark points.
pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    /// Next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// `rotated` must equal the f64 rotation of `input` to well within f32 rounding: a benchmark
/// of wrong work is worthless, so every method is checked once, outside the timed loop.
pub(crate) fn check(name: &str, input: &Soa, rotated: &Soa) {
    let m = matrix_f64();
    let step = (input.len() / 97).max(1);
    for i in (0..input.len()).step_by(step) {
        let p = input.get(i).map(f64::from);
        let want = [
            m[0] * p[0] + m[1] * p[1] + m[2] * p[2],
            m[3] * p[0] + m[4] * p[1] + m[5] * p[2],
            m[6] * p[0] + m[7] * p[1] + m[8] * p[2],
        ];
        let got = rotated.get(i).map(f64::from);
        let err = (0..3).map(|k| (got[k] - want[k]).abs()).fold(0.0, f64::max);
        assert!(err < 1e-3, "{name}: point {i} is {got:?}, expected {want:?}");
    }
}

/// The memory roof inside a group, timed right before the methods it is compared with:
/// rotbatch's own copy (same loop and store policy as its out-of-place kernels) on one
/// thread and, when `two` is given, on two. Function ids `<name>/1t`, `<name>/2t`; the report
/// takes the best of every `roof_*` in a group, so timing it before and after the methods
/// (`roof_copy`, `roof_copy_after`) brackets them.
pub(crate) fn roof_copy(
    g: &mut BenchmarkGroup<'_, WallTime>,
    n: usize,
    src: &rotbatch::PointCloud<f32>,
    dst: &mut rotbatch::PointCloud<f32>,
    two: Option<&rayon::ThreadPool>,
    name: &str,
) {
    let e = rotbatch::Engine::new().expect("ROTBATCH_TIER names a tier this CPU runs");
    g.bench_function(criterion::BenchmarkId::new(format!("{name}/1t"), n), |b| {
        b.iter(|| e.copy(std::hint::black_box(src), &mut *dst).unwrap())
    });
    if let Some(pool) = two {
        // The timing loop runs inside the pool, as a rayon program would: no hop from an
        // outside thread per iteration.
        g.bench_function(criterion::BenchmarkId::new(format!("{name}/2t"), n), |b| {
            pool.install(|| b.iter(|| e.par_copy(std::hint::black_box(src), &mut *dst).unwrap()))
        });
    }
}

/// A rayon pool of exactly `threads` threads (built once per bench binary and size).
pub(crate) fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a rayon pool")
}
