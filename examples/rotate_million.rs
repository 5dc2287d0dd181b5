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
//! affine, aos, per-point, euler-per-point; default all), `--json` (one object per line).

use std::process::ExitCode;
use std::time::Instant;

use glam::DVec3;
use rotbatch::batch::{
    AngleUnit, QuatBatch, Validation, par_euler_roof, par_quat_roof, par_sandwich_per_point,
    rotate_points, rotate_points_euler,
};
use rotbatch::dispatch::{Engine, SimdReal, Tier};
use rotbatch::points::PointCloud;
use rotbatch::{DRotation, DTransform, EulerSeq};

const METHODS: [&str; 8] = [
    "matrix",
    "matrix-inplace",
    "quat",
    "affine",
    "aos",
    "per-point",
    "per-point-raw",
    "euler-per-point",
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

/// Deterministic points in a 100 m cube (splitmix64), so every run rotates the same cloud.
fn make_points(n: usize) -> Vec<[f64; 3]> {
    let mut s = 0x2545_F491_4F6C_DD1D_u64;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 200.0 - 100.0
    };
    (0..n).map(|_| [next(), next(), next()]).collect()
}

fn max_err<T: SimdReal>(got: &PointCloud<T>, want: &[DVec3]) -> f64 {
    let (x, y, z) = (got.x(), got.y(), got.z());
    want.iter()
        .enumerate()
        .map(|(i, w)| {
            let g = DVec3::new(x[i].to_f64(), y[i].to_f64(), z[i].to_f64());
            (g - *w).abs().max_element()
        })
        .fold(0.0, f64::max)
}

fn max_err_aos<T: SimdReal>(got: &[[T; 3]], want: &[DVec3]) -> f64 {
    got.iter()
        .zip(want)
        .map(|(g, w)| {
            let g = DVec3::new(g[0].to_f64(), g[1].to_f64(), g[2].to_f64());
            (g - *w).abs().max_element()
        })
        .fold(0.0, f64::max)
}

fn to_t<T: SimdReal, const N: usize>(a: [f64; N]) -> [T; N] {
    a.map(T::from_f64)
}

fn run<T: SimdReal>(o: &Options, engine: Engine) -> rotbatch::Result<Vec<Row>> {
    let pts64 = make_points(o.points);
    let src = PointCloud::<T>::from_fn(o.points, |i| to_t(pts64[i]));
    // The cloud as stored in T, widened back: the reference rotates exactly the inputs the
    // kernels see, so the error measures the kernels and not the input rounding.
    let exact: Vec<DVec3> =
        src.iter().map(|p| DVec3::new(p[0].to_f64(), p[1].to_f64(), p[2].to_f64())).collect();
    let mut dst = PointCloud::<T>::zeros(o.points);

    // The paper's yaw-pitch-roll T = Rz(γ)·Ry(β)·Rx(α), with a translation for the affine.
    let seq = EulerSeq::PAPER_ZYX;
    let rot = DRotation::from_euler_degrees(seq, [30.0, 20.0, 10.0])?;
    let shift = DVec3::new(1.5, -2.25, 3.0);
    let affine = DTransform::from_rotation(rot).then_translate(shift);
    let m: [T; 9] = to_t(rot.to_matrix_coeffs());
    let q: [T; 4] = to_t(rot.to_quat_coeffs());
    let a: [T; 12] = to_t(affine.to_affine_coeffs());
    let rotated: Vec<DVec3> = exact.iter().map(|p| rot.transform_point3(*p)).collect();
    let moved: Vec<DVec3> = exact.iter().map(|p| affine.transform_point3(*p)).collect();

    // Per-point rotations: point i turns about z by an angle that grows with i, the shape of
    // a spinning sensor's sweep.
    let n = o.points;
    let yaw = |i: usize| (i as f64 / n.max(1) as f64) * std::f64::consts::TAU;
    let per_point_rot = |i: usize| DRotation::from_rotation_z(yaw(i)).then(rot);
    let quats = QuatBatch::<T>::from_fn(n, |i| to_t(per_point_rot(i).to_quat_coeffs()));
    let euler: Vec<[f64; 3]> = (0..n).map(|i| per_point_rot(i).to_euler(seq).angles).collect();
    let angle = |k: usize| -> Vec<T> { euler.iter().map(|e| T::from_f64(e[k])).collect() };
    let (a0, a1, a2) = (angle(0), angle(1), angle(2));
    let angles = [a0.as_slice(), a1.as_slice(), a2.as_slice()];
    let per_point_ref: Vec<DVec3> =
        exact.iter().enumerate().map(|(i, p)| per_point_rot(i).transform_point3(*p)).collect();

    // Roofs use their own output buffers so each can be timed right beside its method.
    let mut roof_dst = PointCloud::<T>::zeros(n);
    let mut scratch = src.clone();
    let mut copy = || engine.par_copy(&src, &mut roof_dst).expect("copy roof");
    let mut touch = || engine.par_touch_in_place(&mut scratch).expect("in-place roof");
    // Per-point roofs move the same data as the per-point methods: the rotations (four
    // quaternion or three angle arrays) and the points in, the points out.
    let (mut roof_q, mut roof_e) = (PointCloud::<T>::zeros(n), PointCloud::<T>::zeros(n));
    let mut quat_roof =
        || par_quat_roof(&engine, quats.as_ref(), &src, &mut roof_q).expect("per-point roof");
    let mut euler_roof = || par_euler_roof(&engine, angles, &src, &mut roof_e).expect("Euler roof");

    let mut rows = Vec::new();
    for method in &o.methods {
        let mut c = src.clone();
        let mut aos = src.to_aos();
        // (first result's error, median time, roof time scaled to the method's traffic)
        let (max_abs_err, median_s, roof_s) = match method.as_str() {
            "matrix" => {
                engine.par_matrix(&m, &src, &mut dst)?;
                let err = max_err(&dst, &rotated);
                let mut f = || engine.par_matrix(&m, &src, &mut dst).expect("matrix");
                let (t, r) = time_beside(o, &mut f, &mut copy);
                (err, t, r)
            }
            "matrix-inplace" => {
                // The first pass checks the result; the timed passes keep rotating the copy.
                engine.par_matrix_in_place(&m, &mut c)?;
                let err = max_err(&c, &rotated);
                let mut f = || engine.par_matrix_in_place(&m, &mut c).expect("in place");
                let (t, r) = time_beside(o, &mut f, &mut touch);
                (err, t, r)
            }
            "quat" => {
                engine.par_quat(&q, &src, &mut dst)?;
                let err = max_err(&dst, &rotated);
                let mut f = || engine.par_quat(&q, &src, &mut dst).expect("quat");
                let (t, r) = time_beside(o, &mut f, &mut copy);
                (err, t, r)
            }
            "affine" => {
                engine.par_affine(&a, &src, &mut dst)?;
                let err = max_err(&dst, &moved);
                let mut f = || engine.par_affine(&a, &src, &mut dst).expect("affine");
                let (t, r) = time_beside(o, &mut f, &mut copy);
                (err, t, r)
            }
            "aos" => {
                engine.par_aos_matrix_in_place(&m, aos.as_mut_slice())?;
                let err = max_err_aos(&aos, &rotated);
                let mut f = || engine.par_aos_matrix_in_place(&m, aos.as_mut_slice()).expect("aos");
                let (t, r) = time_beside(o, &mut f, &mut touch);
                (err, t, r)
            }
            "per-point" => {
                let policy = o.validation;
                rotate_points(&engine, quats.as_ref(), &src, &mut dst, policy)?;
                let err = max_err(&dst, &per_point_ref);
                let mut f = || {
                    rotate_points(&engine, quats.as_ref(), &src, &mut dst, policy)
                        .expect("per-point");
                };
                let (t, r) = time_beside(o, &mut f, &mut quat_roof);
                (err, t, r)
            }
            "per-point-raw" => {
                par_sandwich_per_point(&engine, quats.as_ref(), &src, &mut dst)?;
                let err = max_err(&dst, &per_point_ref);
                let mut f = || {
                    par_sandwich_per_point(&engine, quats.as_ref(), &src, &mut dst)
                        .expect("per-point-raw");
                };
                let (t, r) = time_beside(o, &mut f, &mut quat_roof);
                (err, t, r)
            }
            "euler-per-point" => {
                let (unit, policy) = (AngleUnit::Radians, o.validation);
                rotate_points_euler(&engine, seq, unit, angles, &src, &mut dst, policy)?;
                let err = max_err(&dst, &per_point_ref);
                let mut f = || {
                    rotate_points_euler(&engine, seq, unit, angles, &src, &mut dst, policy)
                        .expect("euler-per-point");
                };
                let (t, r) = time_beside(o, &mut f, &mut euler_roof);
                (err, t, r)
            }
            other => unreachable!("method {other} was validated"),
        };
        rows.push(Row {
            method: method.clone(),
            tier: engine.tier(),
            median_s,
            roof_s,
            max_abs_err,
        });
    }
    Ok(rows)
}

/// Times `method` and `roof` in alternating samples, so that load changes on a shared
/// machine hit both alike; returns both medians.
fn time_beside(o: &Options, method: &mut dyn FnMut(), roof: &mut dyn FnMut()) -> (f64, f64) {
    let (mut t, mut r) = (Vec::new(), Vec::new());
    for _ in 0..o.repeat {
        t.push(time(1, o.points, &mut *method));
        r.push(time(1, o.points, &mut *roof));
    }
    (median(t), median(r))
}

fn main() -> ExitCode {
    let o = match parse_args() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("rotate_million: {e}");
            return ExitCode::from(2);
        }
    };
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
                 \"roof_fraction\":{:.4},\"max_abs_err\":{:e}}}",
                r.method,
                o.points,
                o.precision,
                o.threads,
                r.tier.name(),
                r.median_s,
                o.points as f64 / r.median_s / 1e6,
                r.roof_s / r.median_s,
                r.max_abs_err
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
}
