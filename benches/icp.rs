//! ICP registration on a real aerial scan (autzen, 110k points, from .cache/testdata;
//! scripts/fetch-test-data.sh): the k-d tree build, one correspondence pass (a nearest
//! neighbour per source point, one thread and all cores) and whole registrations with a
//! fixed iteration count, point-to-point and point-to-plane. Open3D's figures for the same
//! clouds come from scripts/icp-peers.py (docs/benchmarks.md, "ICP registration").

use criterion::{Criterion, Throughput};
use rotbatch::align::{IcpOptions, IcpTarget};
use rotbatch::{DRotation, DTransform, PointCloud};
use std::hint::black_box;
use std::path::Path;

mod common;

/// The scan, shifted by its rounded centroid, as f64 points.
fn scan() -> Option<PointCloud<f64>> {
    let path = Path::new(".cache/testdata/laspy/autzen_trim.laz");
    let cloud = match rotbatch::io::read_cloud(path) {
        Ok(c) => c,
        Err(e) => {
            eprintln!(
                "icp bench skipped: {}: {e} (run scripts/fetch-test-data.sh)",
                path.display()
            );
            return None;
        }
    };
    let n = cloud.len() as f64;
    let c = [&cloud.x, &cloud.y, &cloud.z].map(|v| (v.iter().sum::<f64>() / n).round());
    Some(PointCloud::from_fn(cloud.len(), |i| {
        [cloud.x[i] - c[0], cloud.y[i] - c[1], cloud.z[i] - c[2]]
    }))
}

/// Normals from the 3×3 covariance of each point's 16 nearest neighbours (the eigenvector
/// of the smallest eigenvalue, by inverse iteration on the shifted matrix): for the
/// point-to-plane runs only, so outside the timed loop.
fn normals(target: &IcpTarget, pts: &PointCloud<f64>) -> PointCloud<f64> {
    let k = 16;
    let aos = pts.to_aos();
    PointCloud::from_fn(pts.len(), |i| {
        let nn = target.nearest_k(aos[i], k);
        let mean = nn.iter().fold([0.0; 3], |a, &(j, _)| {
            [a[0] + aos[j][0] / k as f64, a[1] + aos[j][1] / k as f64, a[2] + aos[j][2] / k as f64]
        });
        let mut c = glam::DMat3::ZERO;
        for &(j, _) in &nn {
            let d = glam::DVec3::from_array(aos[j]) - glam::DVec3::from_array(mean);
            c += glam::DMat3::from_cols(d * d.x, d * d.y, d * d.z);
        }
        let shift = c.x_axis.x + c.y_axis.y + c.z_axis.z;
        let inv = (c - glam::DMat3::from_diagonal(glam::DVec3::splat(shift * 1e-9))).inverse();
        let mut v = glam::DVec3::ONE.normalize();
        for _ in 0..20 {
            v = (inv * v).normalize_or(glam::DVec3::Z);
        }
        v.to_array()
    })
}

fn bench(c: &mut Criterion) {
    let Some(target) = scan() else { return };
    let truth = DTransform::from_rotation(
        DRotation::from_euler_degrees("ZYX".parse().expect("a valid sequence"), [2.0, -1.5, 1.0])
            .expect("finite angles"),
    )
    .then_translate(glam::DVec3::new(6.0, -4.0, 2.0));
    let source = target.transformed(&truth.inverse().expect("rigid")).expect("finite");
    let n = source.len() as u64;

    let mut g = c.benchmark_group("icp");
    g.throughput(Throughput::Elements(n));
    g.bench_function("build_tree/autzen", |b| {
        b.iter(|| IcpTarget::try_new(black_box(&target)).expect("valid cloud"))
    });
    let tree = IcpTarget::try_new(&target).expect("valid cloud");
    let aos = source.to_aos();
    g.bench_function("nearest/autzen/1thread", |b| {
        b.iter(|| aos.iter().map(|&p| tree.nearest(p).1).sum::<f64>())
    });
    g.bench_function("nearest/autzen/all", |b| {
        use rayon::prelude::*;
        b.iter(|| aos.par_iter().map(|&p| tree.nearest(p).1).sum::<f64>())
    });
    let rnd = PointCloud::<f64>::from_fn(110_000, |i| {
        let h = (i as u64).wrapping_mul(0x9E3779B97F4A7C15);
        let f = |s: u32| ((h.rotate_left(s) >> 11) as f64) / (1u64 << 53) as f64 * 1000.0;
        [f(0), f(21), f(42) * 0.1]
    });
    let rtree = IcpTarget::try_new(&rnd).expect("valid");
    let raos = rnd.to_aos();
    g.bench_function("nearest/random/1thread", |b| {
        b.iter(|| raos.iter().map(|&p| rtree.nearest([p[0] + 0.3, p[1], p[2]]).1).sum::<f64>())
    });
    // Ten updates whatever happens (zero tolerances), so each figure is ten iterations.
    let fixed = IcpOptions {
        max_correspondence_distance: 20.0,
        max_iterations: 10,
        relative_fitness: 0.0,
        relative_rmse: 0.0,
        ..IcpOptions::default()
    };
    g.bench_function("register10/autzen/point-to-point", |b| {
        b.iter(|| tree.register(black_box(&source), &fixed).expect("converges"))
    });
    g.finish();
}

fn main() {
    let mut c = common::config().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
