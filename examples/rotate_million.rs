//! The main job: rotate a million points with every method, check each result against an
//! f64 reference, and report speed as a fraction of a memory roof measured in the same run.
//!
//! ```sh
//! cargo run --release --example rotate_million
//! cargo run --release --example rotate_million -- --points 10000000 --threads 2 --json
//! ```
//!
//! Options: `--points N`, `--threads T`, `--repeat R`, `--precision f32|f64`,
//! `--tier scalar|wide|avx2|avx512`, `--method M[,M...]` (matrix, matrix-inplace, quat,
//! affine, aos, per-point, per-point-raw, per-point-inplace, euler-per-point,
//! deskew-per-point; default all), `--validation strict|normalize|skip` (the per-point
//! methods' policy, default strict), `--json` (one object per line).
//!
//! Memory: each method allocates its own inputs and outputs, runs, and frees them; the f64
//! reference is made point by point while checking. A size whose largest method does not
//! fit in `MemAvailable` is refused before anything is allocated.

use std::process::ExitCode;
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;
use rotbatch::batch::{
    AngleUnit, QuatBatch, Validation, deskew_points, par_euler_roof, par_quat_roof,
    par_quat_roof_in_place, par_quat_roof_in_place_strict, par_sandwich_per_point, par_time_roof,
    rotate_points, rotate_points_euler, rotate_points_in_place,
};
use rotbatch::dispatch::{Engine, SimdReal, Tier};
use rotbatch::points::PointCloud;
use rotbatch::{DRotation, DTransform, EulerSeq};

const METHODS: [&str; 10] = [
    "matrix",
    "matrix-inplace",
    "quat",
    "affine",
    "aos",
    "per-point",
    "per-point-raw",
    "per-point-inplace",
    "euler-per-point",
    "deskew-per-point",
];

struct Options {
    points: usize,
    threads: usize,
    repeat: usize,
    precision: String,
    tier: Option<Tier>,
    methods: Vec<String>,
    validation: Validation,
    json: bool,
}

fn usage() -> &'static str {
    "usage: rotate_million [--points N] [--threads T] [--repeat R] [--precision f32|f64] \
     [--tier scalar|wide|avx2|avx512] [--method M[,M...]] \
     [--validation strict|normalize|skip] [--json]"
}

fn parse_args() -> Result<Options, String> {
    let mut o = Options {
        points: 1_000_000,
        threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        repeat: 11,
        precision: "f32".into(),
        tier: None,
        methods: METHODS.iter().map(|s| s.to_string()).collect(),
        validation: Validation::Strict,
        json: false,
    };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        if flag == "--json" {
            o.json = true;
            continue;
        }
        if flag == "-h" || flag == "--help" {
            return Err(usage().into());
        }
        let value = args.next().ok_or_else(|| format!("{flag} needs a value\n{}", usage()))?;
        let count = |v: &str| -> Result<usize, String> {
            v.replace('_', "")
                .parse::<usize>()
                .map_err(|_| format!("{flag}: expected a whole number, got {v:?}"))
        };
        match flag.as_str() {
            "--points" => o.points = count(&value)?,
            "--threads" => {
                o.threads = count(&value)?;
                if o.threads == 0 {
                    return Err("--threads: expected at least 1".into());
                }
            }
            "--repeat" => {
                o.repeat = count(&value)?;
                if o.repeat == 0 {
                    return Err("--repeat: expected at least 1".into());
                }
            }
            "--precision" => match value.as_str() {
                "f32" | "f64" => o.precision = value,
                _ => return Err(format!("--precision: expected f32 or f64, got {value:?}")),
            },
            "--validation" => {
                o.validation = match value.as_str() {
                    "strict" => Validation::Strict,
                    "normalize" => Validation::Normalize,
                    "skip" => Validation::SkipAndFlag,
                    _ => {
                        return Err(format!(
                            "--validation: expected strict, normalize or skip, got {value:?}"
                        ));
                    }
                }
            }
            "--tier" => {
                let t: Tier = value.parse().map_err(|e| format!("--tier: {e}"))?;
                o.tier = Some(t.check().map_err(|e| format!("--tier: {e}"))?);
            }
            "--method" => {
                o.methods = value.split(',').map(|s| s.trim().to_string()).collect();
                if let Some(bad) = o.methods.iter().find(|m| !METHODS.contains(&m.as_str())) {
                    return Err(format!(
                        "--method: unknown method {bad:?}; expected one of {}",
                        METHODS.join(", ")
                    ));
                }
            }
            _ => return Err(format!("unknown option {flag:?}\n{}", usage())),
        }
    }
    Ok(o)
}

/// One measured row of the report.
struct Row {
    method: String,
    tier: Tier,
    median_s: f64,
    roof_s: f64,
    /// In-place `Strict` only: the roof of one in-place pass, without the read before it.
    pass_roof_s: Option<f64>,
    max_abs_err: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median wall time of one call of `f` over `repeat` samples, after one warm-up call. Small
/// clouds take microseconds, below what one clock reading resolves, so each sample times a
/// batch of calls sized to about 200k points' work.
fn time(repeat: usize, points: usize, mut f: impl FnMut()) -> f64 {
    f();
    let calls = (200_000 / points.max(1)).clamp(1, 10_000);
    median(
        (0..repeat)
            .map(|_| {
                let t = Instant::now();
                for _ in 0..calls {
                    f();
                }
                t.elapsed().as_secs_f64() / calls as f64
            })
            .collect(),
    )
}

/// Point `i` of a deterministic cloud in a 100 m cube (splitmix64, whose state after `k`
/// steps is `seed + k·γ`), so any point is made on demand: neither the cloud nor its f64
/// reference is ever held whole.
fn point(i: usize) -> [f64; 3] {
    let at = |k: u64| {
        let mut z = 0x2545_F491_4F6C_DD1D_u64.wrapping_add(k.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 200.0 - 100.0
    };
    let k = 3 * i as u64;
    [at(k + 1), at(k + 2), at(k + 3)]
}

fn to_t<T: SimdReal, const N: usize>(a: [f64; N]) -> [T; N] {
    a.map(T::from_f64)
}

/// Point `i` as the kernels see it (stored in `T`), widened back: the reference rotates
/// exactly these inputs, so the error measures the kernels and not the input rounding.
fn exact<T: SimdReal>(i: usize) -> DVec3 {
    let p: [T; 3] = to_t(point(i));
    DVec3::new(p[0].to_f64(), p[1].to_f64(), p[2].to_f64())
}

/// Largest |coordinate − reference| over `n` points, the reference made point by point
/// (in parallel chunks), so checking needs no memory beyond the result being checked.
fn max_err<T: SimdReal>(
    n: usize,
    got: impl Fn(usize) -> [T; 3] + Sync,
    want: impl Fn(usize) -> DVec3 + Sync,
) -> f64 {
    (0..n)
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| {
            let g = got(i);
            let g = DVec3::new(g[0].to_f64(), g[1].to_f64(), g[2].to_f64());
            (g - want(i)).abs().max_element()
        })
        .reduce(|| 0.0, f64::max)
}

fn cloud_err<T: SimdReal>(c: &PointCloud<T>, want: impl Fn(usize) -> DVec3 + Sync) -> f64 {
    let (x, y, z) = (c.x(), c.y(), c.z());
    max_err(c.len(), |i| [x[i], y[i], z[i]], want)
}

/// Bytes per point a method holds while it runs: its inputs and outputs (the roof timed
/// beside it writes into the method's own output).
fn bytes_per_point(method: &str, size: usize) -> usize {
    size * match method {
        "matrix" | "quat" | "affine" => 6,
        "matrix-inplace" | "aos" => 3,
        "per-point" | "per-point-raw" => 4 + 6,
        "per-point-inplace" => 4 + 3,
        "euler-per-point" => 3 + 6,
        "deskew-per-point" => 1 + 6,
        other => unreachable!("method {other} was validated"),
    }
}

/// `MemAvailable` from `/proc/meminfo`, in bytes (`None` where there is no such file).
fn mem_available() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Refuses up front, with the figures, a size whose largest method cannot fit in the
/// memory available now (rather than being ended by the kernel's OOM killer part-way).
fn check_memory(o: &Options) -> Result<(), String> {
    let size = if o.precision == "f64" { 8 } else { 4 };
    let Some((method, bpp)) =
        o.methods.iter().map(|m| (m.as_str(), bytes_per_point(m, size))).max_by_key(|&(_, b)| b)
    else {
        return Ok(());
    };
    let need = (bpp as u64).saturating_mul(o.points as u64);
    // Headroom for the process itself, the thread stacks and the allocator.
    let need_total = need + (64 << 20);
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    match mem_available() {
        Some(avail) if need_total > avail => Err(format!(
            "{} points need {:.2} GiB for method {method} ({bpp} bytes a point, {}), but only \
             {:.2} GiB is available (MemAvailable); choose fewer points or other methods",
            o.points,
            gib(need),
            o.precision,
            gib(avail)
        )),
        _ => Ok(()),
    }
}

fn run<T: SimdReal>(o: &Options, engine: Engine) -> rotbatch::Result<Vec<Row>> {
    let n = o.points;
    // The paper's yaw-pitch-roll T = Rz(γ)·Ry(β)·Rx(α), with a translation for the affine.
    let seq = EulerSeq::PAPER_ZYX;
    let rot = DRotation::from_euler_degrees(seq, [30.0, 20.0, 10.0])?;
    let shift = DVec3::new(1.5, -2.25, 3.0);
    let affine = DTransform::from_rotation(rot).then_translate(shift);
    let m: [T; 9] = to_t(rot.to_matrix_coeffs());
    let q: [T; 4] = to_t(rot.to_quat_coeffs());
    let a: [T; 12] = to_t(affine.to_affine_coeffs());
    let rotated = |i: usize| rot.transform_point3(exact::<T>(i));
    let moved = |i: usize| affine.transform_point3(exact::<T>(i));

    // Per-point rotations: point i turns about z by an angle that grows with i, the shape of
    // a spinning sensor's sweep.
    let yaw = |i: usize| (i as f64 / n.max(1) as f64) * std::f64::consts::TAU;
    let per_point_rot = |i: usize| DRotation::from_rotation_z(yaw(i)).then(rot);
    let per_point_ref = |i: usize| per_point_rot(i).transform_point3(exact::<T>(i));
    // Deskew: point i at time t = i/n between two poses a quarter turn apart, the reference
    // an f64 slerp written out here (independent of the library's geodesic form).
    let (q0, q1) = (rot, DRotation::from_rotation_z(std::f64::consts::FRAC_PI_2).then(rot));
    let time = |i: usize| i as f64 / n.max(1) as f64;
    let slerp_ref = |i: usize| {
        let (a, mut b) = (q0.to_quat_coeffs(), q1.to_quat_coeffs());
        let mut d: f64 = (0..4).map(|k| a[k] * b[k]).sum();
        if d < 0.0 {
            b = b.map(|v| -v);
            d = -d;
        }
        let th = d.min(1.0).acos();
        let t = time(i);
        let (wa, wb) = (((1.0 - t) * th).sin() / th.sin(), (t * th).sin() / th.sin());
        let qt = std::array::from_fn(|k| wa * a[k] + wb * b[k]);
        DRotation::try_from_quat_coeffs(qt).expect("unit").transform_point3(exact::<T>(i))
    };
    let src_cloud = || PointCloud::<T>::from_fn(n, |i| to_t(point(i)));

    let mut rows = Vec::new();
    for method in &o.methods {
        // Each method allocates what it needs here and frees it at the end of the arm.
        // Roofs write into the method's own output, so they cost no memory of their own.
        // (first result's error, median time, roof time)
        // The roof of one in-place pass, for in-place `Strict` beside its own.
        let mut pass_roof_s = None;
        let (max_abs_err, median_s, roof_s) = match method.as_str() {
            "matrix" | "quat" | "affine" => {
                let src = src_cloud();
                let mut dst = PointCloud::<T>::zeros(n);
                let op = |dst: &mut PointCloud<T>| match method.as_str() {
                    "matrix" => engine.par_matrix(&m, &src, dst),
                    "quat" => engine.par_quat(&q, &src, dst),
                    _ => engine.par_affine(&a, &src, dst),
                };
                op(&mut dst)?;
                let err = if method == "affine" {
                    cloud_err(&dst, moved)
                } else {
                    cloud_err(&dst, rotated)
                };
                let dst = std::cell::RefCell::new(dst);
                let mut f = || op(&mut dst.borrow_mut()).expect("out of place");
                let mut roof = || engine.par_copy(&src, &mut *dst.borrow_mut()).expect("copy");
                let (t, r) = time_beside(o, &mut f, &mut roof);
                (err, t, r)
            }
            "matrix-inplace" => {
                // The first pass checks the result; the timed passes keep rotating the copy.
                let mut c = src_cloud();
                engine.par_matrix_in_place(&m, &mut c)?;
                let err = cloud_err(&c, rotated);
                let c = std::cell::RefCell::new(c);
                let mut f =
                    || engine.par_matrix_in_place(&m, &mut *c.borrow_mut()).expect("in place");
                let mut roof = || engine.par_touch_in_place(&mut *c.borrow_mut()).expect("roof");
                let (t, r) = time_beside(o, &mut f, &mut roof);
                (err, t, r)
            }
            "aos" => {
                let mut aos: Vec<[T; 3]> = (0..n).map(|i| to_t(point(i))).collect();
                engine.par_aos_matrix_in_place(&m, aos.as_mut_slice())?;
                let err = max_err(n, |i| aos[i], rotated);
                let aos = std::cell::RefCell::new(aos);
                let mut f = || {
                    engine
                        .par_aos_matrix_in_place(&m, aos.borrow_mut().as_mut_slice())
                        .expect("aos")
                };
                // The SoA in-place roof on the same bytes: the interleaved buffer read as
                // three arrays of n (the pass rewrites every value unchanged).
                let mut roof = || {
                    let mut b = aos.borrow_mut();
                    let flat = b.as_flattened_mut();
                    let (x, rest) = flat.split_at_mut(n);
                    let (y, z) = rest.split_at_mut(n);
                    let pts = rotbatch::SoaMut::new(x, y, z).expect("equal thirds");
                    engine.par_touch_in_place(pts).expect("in-place roof");
                };
                let (t, r) = time_beside(o, &mut f, &mut roof);
                (err, t, r)
            }
            "per-point" | "per-point-raw" => {
                let quats = QuatBatch::<T>::from_fn(n, |i| to_t(per_point_rot(i).to_quat_coeffs()));
                let src = src_cloud();
                let mut dst = PointCloud::<T>::zeros(n);
                let (raw, policy) = (method == "per-point-raw", o.validation);
                let op = |dst: &mut PointCloud<T>| {
                    if raw {
                        par_sandwich_per_point(&engine, quats.as_ref(), &src, dst)
                    } else {
                        rotate_points(&engine, quats.as_ref(), &src, dst, policy).map(drop)
                    }
                };
                op(&mut dst)?;
                let err = cloud_err(&dst, per_point_ref);
                let dst = std::cell::RefCell::new(dst);
                let mut f = || op(&mut dst.borrow_mut()).expect("per-point");
                let mut roof = || {
                    par_quat_roof(&engine, quats.as_ref(), &src, &mut *dst.borrow_mut())
                        .expect("per-point roof")
                };
                let (t, r) = time_beside(o, &mut f, &mut roof);
                (err, t, r)
            }
            "per-point-inplace" => {
                let quats = QuatBatch::<T>::from_fn(n, |i| to_t(per_point_rot(i).to_quat_coeffs()));
                let mut c = src_cloud();
                let policy = o.validation;
                rotate_points_in_place(&engine, quats.as_ref(), &mut c, policy)?;
                let err = cloud_err(&c, per_point_ref);
                let c = std::cell::RefCell::new(c);
                let mut f = || {
                    rotate_points_in_place(&engine, quats.as_ref(), &mut *c.borrow_mut(), policy)
                        .expect("per-point in place");
                };
                let mut roof = || {
                    par_quat_roof_in_place(&engine, quats.as_ref(), &mut *c.borrow_mut())
                        .expect("in-place per-point roof")
                };
                if policy == Validation::Strict {
                    // `Strict` reads every rotation and point before its first write: its
                    // own roof is that read and then the in-place pass.
                    let mut strict_roof = || {
                        par_quat_roof_in_place_strict(&engine, quats.as_ref(), &mut *c.borrow_mut())
                            .expect("in-place Strict roof")
                    };
                    let t = time_among(o, &mut [&mut f, &mut strict_roof, &mut roof]);
                    pass_roof_s = Some(t[2]);
                    (err, t[0], t[1])
                } else {
                    let (t, r) = time_beside(o, &mut f, &mut roof);
                    (err, t, r)
                }
            }
            "euler-per-point" => {
                let mut e: [Vec<T>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
                for i in 0..n {
                    let ang = per_point_rot(i).to_euler(seq).angles;
                    for k in 0..3 {
                        e[k].push(T::from_f64(ang[k]));
                    }
                }
                let angles = [e[0].as_slice(), e[1].as_slice(), e[2].as_slice()];
                let src = src_cloud();
                let mut dst = PointCloud::<T>::zeros(n);
                let (unit, policy) = (AngleUnit::Radians, o.validation);
                let op = |dst: &mut PointCloud<T>| {
                    rotate_points_euler(&engine, seq, unit, angles, &src, dst, policy).map(drop)
                };
                op(&mut dst)?;
                let err = cloud_err(&dst, per_point_ref);
                let dst = std::cell::RefCell::new(dst);
                let mut f = || op(&mut dst.borrow_mut()).expect("euler-per-point");
                let mut roof = || {
                    par_euler_roof(&engine, angles, &src, &mut *dst.borrow_mut())
                        .expect("Euler roof")
                };
                let (t, r) = time_beside(o, &mut f, &mut roof);
                (err, t, r)
            }
            "deskew-per-point" => {
                let t: Vec<T> = (0..n).map(|i| T::from_f64(time(i))).collect();
                let (p0, p1) = (to_t(q0.to_quat_coeffs()), to_t(q1.to_quat_coeffs()));
                let src = src_cloud();
                let mut dst = PointCloud::<T>::zeros(n);
                let policy = o.validation;
                let op = |dst: &mut PointCloud<T>| {
                    deskew_points(&engine, p0, p1, &t, &src, dst, policy).map(drop)
                };
                op(&mut dst)?;
                // The reference takes the time as stored in T, like the points.
                let err = cloud_err(&dst, slerp_ref);
                let dst = std::cell::RefCell::new(dst);
                let mut f = || op(&mut dst.borrow_mut()).expect("deskew");
                let mut roof =
                    || par_time_roof(&engine, &t, &src, &mut *dst.borrow_mut()).expect("time roof");
                let (tm, r) = time_beside(o, &mut f, &mut roof);
                (err, tm, r)
            }
            other => unreachable!("method {other} was validated"),
        };
        rows.push(Row {
            method: method.clone(),
            tier: engine.tier(),
            median_s,
            roof_s,
            pass_roof_s,
            max_abs_err,
        });
    }
    Ok(rows)
}

/// Times `method` and `roof` in alternating samples, so that load changes on a shared
/// machine hit both alike; returns both medians.
fn time_beside(o: &Options, method: &mut dyn FnMut(), roof: &mut dyn FnMut()) -> (f64, f64) {
    let t = time_among(o, &mut [method, roof]);
    (t[0], t[1])
}

/// The median times of `fs`, timed in turn sample by sample.
fn time_among(o: &Options, fs: &mut [&mut dyn FnMut()]) -> Vec<f64> {
    let mut t = vec![Vec::new(); fs.len()];
    for _ in 0..o.repeat {
        for (f, t) in fs.iter_mut().zip(&mut t) {
            t.push(time(1, o.points, &mut **f));
        }
    }
    t.into_iter().map(median).collect()
}

fn main() -> ExitCode {
    let o = match parse_args() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("rotate_million: {e}");
            return ExitCode::from(2);
        }
    };
    if let Err(e) = check_memory(&o) {
        eprintln!("rotate_million: {e}");
        return ExitCode::from(2);
    }
    let engine = match o.tier.map_or_else(Engine::new, Engine::with_tier) {
        Ok(e) => e,
        Err(e) => {
            eprintln!("rotate_million: {e}");
            return ExitCode::from(2);
        }
    };
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(o.threads).build() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("rotate_million: cannot start {} threads: {e}", o.threads);
            return ExitCode::FAILURE;
        }
    };
    let rows = pool.install(|| match o.precision.as_str() {
        "f64" => run::<f64>(&o, engine),
        _ => run::<f32>(&o, engine),
    });
    let rows = match rows {
        Ok(r) => r,
        Err(e) => {
            eprintln!("rotate_million: {e}");
            return ExitCode::FAILURE;
        }
    };
    report(&o, &rows);
    ExitCode::SUCCESS
}

fn validation_name(v: Validation) -> &'static str {
    match v {
        Validation::Strict => "strict",
        Validation::Normalize => "normalize",
        Validation::SkipAndFlag => "skip",
    }
}

fn human_time(s: f64) -> String {
    if s >= 1.0 {
        format!("{s:.3} s")
    } else if s >= 1e-3 {
        format!("{:.3} ms", s * 1e3)
    } else {
        format!("{:.2} µs", s * 1e6)
    }
}

fn report(o: &Options, rows: &[Row]) {
    if o.json {
        for r in rows {
            println!(
                "{{\"method\":\"{}\",\"points\":{},\"precision\":\"{}\",\"threads\":{},\
                 \"tier\":\"{}\",\"median_s\":{:e},\"mpoints_per_s\":{:.3},\
                 \"roof_fraction\":{:.4},{}\"max_abs_err\":{:e},\"validation\":\"{}\"}}",
                r.method,
                o.points,
                o.precision,
                o.threads,
                r.tier.name(),
                r.median_s,
                o.points as f64 / r.median_s / 1e6,
                r.roof_s / r.median_s,
                r.pass_roof_s.map_or(String::new(), |p| format!(
                    "\"pass_roof_fraction\":{:.4},",
                    p / r.median_s
                )),
                r.max_abs_err,
                validation_name(o.validation)
            );
        }
        return;
    }
    println!(
        "rotate_million: {} points, {}, {} thread(s), median of {} runs, per-point validation {:?}",
        o.points, o.precision, o.threads, o.repeat, o.validation
    );
    println!(
        "{:<16} {:<7} {:>7} {:>11} {:>10} {:>6} {:>11}",
        "method", "tier", "threads", "median", "Mpoints/s", "roof", "max err"
    );
    for r in rows {
        println!(
            "{:<16} {:<7} {:>7} {:>11} {:>10.1} {:>6.2} {:>11.3e}",
            r.method,
            r.tier.name(),
            o.threads,
            human_time(r.median_s),
            o.points as f64 / r.median_s / 1e6,
            r.roof_s / r.median_s,
            r.max_abs_err
        );
    }
    println!(
        "roof = time of a pass that moves the same data (a copy of the same arrays out of place, \
         an in-place pass in place, rotations and points in for per-point methods) divided \
         by the method's time\n\
         max err = largest |coordinate − f64 reference|, the reference rotating the same stored inputs"
    );
    for r in rows {
        if let Some(p) = r.pass_roof_s {
            println!(
                "{}: Strict reads every rotation and point before its first write, so its roof \
                 is that read and then the in-place pass; of the in-place pass alone it runs at \
                 {:.2} (at most 40 / (28 + 40) = 0.59 in f32 at equal cost a byte)",
                r.method,
                p / r.median_s
            );
        }
    }
}
