//! One per-point method called `--calls` times on `--points` f32 points, one thread, for
//! load-independent instruction counts: run it under callgrind with two call counts and
//! divide the difference by the extra calls × points.
//!
//! ```sh
//! cargo build --release --example per_point_ir
//! for c in 1 3; do valgrind --tool=callgrind --callgrind-out-file=/tmp/ir.$c \
//!   target/release/examples/per_point_ir euler 100000 $c; done
//! ```
//!
//! Methods: raw, strict, roof, inplace-strict, inplace-normalize, inplace-roof, euler, euler-roof,
//! deskew, deskew-roof.

use rotbatch::batch::{
    AngleUnit, QuatBatch, Validation, deskew_points, par_euler_roof, par_quat_roof,
    par_quat_roof_in_place, par_sandwich_per_point, par_time_roof, rotate_points,
    rotate_points_euler, rotate_points_in_place,
};
use rotbatch::dispatch::Engine;
use rotbatch::points::PointCloud;
use rotbatch::{DRotation, EulerSeq};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (method, n, calls) = match args.as_slice() {
        [m, n, c] => (m.as_str(), n.parse().expect("points"), c.parse().expect("calls")),
        _ => {
            eprintln!("usage: per_point_ir METHOD POINTS CALLS");
            std::process::exit(2);
        }
    };
    let engine = Engine::new().expect("engine");
    let seq = EulerSeq::PAPER_ZYX;
    let base = DRotation::from_euler_degrees(seq, [30.0, 20.0, 10.0]).expect("rotation");
    let rot = |i: usize| DRotation::from_rotation_z(i as f64 * 1e-4).then(base);
    let src = PointCloud::<f32>::from_fn(n, |i| [i as f32 * 0.01, 1.0, -2.0]);
    let mut dst = PointCloud::<f32>::zeros(n);
    let quats = QuatBatch::<f32>::from_fn(n, |i| rot(i).to_quat_coeffs().map(|c| c as f32));
    let mut e: [Vec<f32>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
    let t: Vec<f32> = (0..n).map(|i| i as f32 / n as f32).collect();
    if method.starts_with("euler") {
        for i in 0..n {
            let a = rot(i).to_euler(seq).angles;
            for k in 0..3 {
                e[k].push(a[k] as f32);
            }
        }
    }
    let angles = [e[0].as_slice(), e[1].as_slice(), e[2].as_slice()];
    let (q0, q1) = ([1.0f32, 0.0, 0.0, 0.0], [0.0f32, 0.0, 0.0, 1.0]);
    let mut pts = src.clone();
    let strict = Validation::Strict;
    for _ in 0..calls {
        match method {
            "raw" => par_sandwich_per_point(&engine, quats.as_ref(), &src, &mut dst).map(drop),
            "strict" => rotate_points(&engine, quats.as_ref(), &src, &mut dst, strict).map(drop),
            "roof" => par_quat_roof(&engine, quats.as_ref(), &src, &mut dst),
            "inplace-strict" => {
                rotate_points_in_place(&engine, quats.as_ref(), &mut pts, strict).map(drop)
            }
            "inplace-normalize" => {
                let v = Validation::Normalize;
                rotate_points_in_place(&engine, quats.as_ref(), &mut pts, v).map(drop)
            }
            "inplace-roof" => par_quat_roof_in_place(&engine, quats.as_ref(), &mut pts),
            "euler" => {
                let u = AngleUnit::Radians;
                rotate_points_euler(&engine, seq, u, angles, &src, &mut dst, strict).map(drop)
            }
            "euler-roof" => par_euler_roof(&engine, angles, &src, &mut dst),
            "deskew" => deskew_points(&engine, q0, q1, &t, &src, &mut dst, strict).map(drop),
            "deskew-roof" => par_time_roof(&engine, &t, &src, &mut dst),
            other => {
                eprintln!("per_point_ir: unknown method {other:?}");
                std::process::exit(2);
            }
        }
        .expect("per-point call");
    }
    std::hint::black_box((&dst, &pts));
}
