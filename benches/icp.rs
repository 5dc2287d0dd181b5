//! ICP registration on a real aerial scan (autzen, 110k points, from .cache/testdata;
//! scripts/fetch-test-data.sh): the k-d tree build, one correspondence pass (a nearest
//! neighbour per source point, one thread and all cores) and whole registrations with a
//! fixed iteration count, point-to-point and point-to-plane. Open3D's figures for the same
//! clouds come from scripts/icp-peers.py (docs/benchmarks.md, "ICP registration").

use criterion::{Criterion, Throughput};
use rotbatch::align::{IcpMethod, IcpOptions, IcpTarget};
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

/// Normals from the covariance of each point's 16 nearest neighbours (the eigenvector of
/// the smallest eigenvalue: the longest cross product of two rows of C − λ₃I), for the
/// point-to-plane runs only, so outside the timed loop.
fn normals(target: &IcpTarget, pts: &PointCloud<f64>) -> PointCloud<f64> {
    use glam::{DMat3, DVec3};
    PointCloud::from_fn(pts.len(), |i| {
        let nn = target.nearest_k(pts.get(i).expect("in range"), 16);
        let q: Vec<DVec3> =
            nn.iter().map(|&(j, _)| DVec3::from_array(pts.get(j).expect("in range"))).collect();
        let mean = q.iter().sum::<DVec3>() / q.len() as f64;
        let mut c = DMat3::ZERO;
        for p in &q {
            let d = *p - mean;
            c += DMat3::from_cols(d * d.x, d * d.y, d * d.z);
        }
        let (a, b, d) = (c.x_axis, c.y_axis, c.z_axis);
        let p1 = a.y * a.y + a.z * a.z + b.z * b.z;
        let m = (a.x + b.y + d.z) / 3.0;
        let p =
            (((a.x - m).powi(2) + (b.y - m).powi(2) + (d.z - m).powi(2) + 2.0 * p1) / 6.0).sqrt();
        if p == 0.0 {
            return [0.0, 0.0, 1.0];
        }
        let r = (((c - DMat3::from_diagonal(DVec3::splat(m))) * (1.0 / p)).determinant() / 2.0)
            .clamp(-1.0, 1.0);
        let smallest = m + 2.0 * p * (r.acos() / 3.0 + 2.0 * std::f64::consts::PI / 3.0).cos();
        let e = c - DMat3::from_diagonal(DVec3::splat(smallest));
        let (r0, r1, r2) = (e.row(0), e.row(1), e.row(2));
        let best = [r0.cross(r1), r0.cross(r2), r1.cross(r2)]
            .into_iter()
            .fold(DVec3::ZERO, |a, v| if v.length_squared() > a.length_squared() { v } else { a });
        best.normalize_or(DVec3::Z).to_array()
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
    // Whole registrations take seconds: the fewest samples criterion allows.
    g.sample_size(10);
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
    let with_normals =
        IcpTarget::try_with_normals(&target, &normals(&tree, &target)).expect("finite normals");
    let plane = IcpOptions { method: IcpMethod::PointToPlane, ..fixed };
    g.bench_function("register10/autzen/point-to-plane", |b| {
        b.iter(|| with_normals.register(black_box(&source), &plane).expect("converges"))
    });
    g.finish();
}

fn main() {
    let mut c = common::config().configure_from_args();
    bench(&mut c);
    c.final_summary();
}
