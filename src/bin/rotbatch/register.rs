//! `rotbatch register`: ICP registration of one file's cloud to another's.

use super::spec::{self, RotationSpec, TransformSpec};
use super::{Fail, Files, on_signals, pool, run, stdout};
use clap::Args;
use rotbatch::align::{IcpMethod, IcpOptions, IcpTarget, Registration};
use rotbatch::io::{AffineTransform, Cloud, ColumnValues, read_cloud};
use rotbatch::{DTransform, SoaRef};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};

#[derive(Args, Debug)]
#[command(after_help = "Finds the rigid transform T with TARGET ≈ T(SOURCE) by iterative closest \
                  point, as Open3D's registration_icp: fitness is the fraction of source points \
                  whose nearest target point is closer than --max-distance, inlier RMSE the \
                  root mean square of those distances; the loop stops after --max-iterations \
                  or when both changed by less than --relative-fitness and --relative-rmse. \
                  The matrix is printed as PDAL's row-major 4×4 (rotbatch rotate --matrix \
                  takes it back).\n\
                  Exit status: 0 done, 1 bad input or no registration, 2 usage error.")]
pub(crate) struct RegisterArgs {
    /// The cloud to move.
    source: PathBuf,
    /// The cloud to move it onto (nx, ny, nz columns are its normals for --point-to-plane).
    target: PathBuf,
    /// Pairs farther apart than this are left out (default: no limit).
    #[arg(long, value_name = "D", value_parser = parse_positive)]
    max_distance: Option<f64>,
    /// Minimize distances along the target's normals instead of point to point.
    #[arg(long)]
    point_to_plane: bool,
    /// The most ICP updates.
    #[arg(long, value_name = "N", default_value_t = 30)]
    max_iterations: usize,
    /// Stop when the fitness changes by less than this (and the RMSE by less than
    /// --relative-rmse).
    #[arg(long, value_name = "F", default_value_t = 1e-6, value_parser = parse_non_negative)]
    relative_fitness: f64,
    /// Stop when the inlier RMSE changes by less than this (and the fitness by less than
    /// --relative-fitness).
    #[arg(long, value_name = "R", default_value_t = 1e-6, value_parser = parse_non_negative)]
    relative_rmse: f64,
    /// Initial transform of SOURCE: 16 numbers (row-major 4×4, as PDAL) or 9 (a 3×3
    /// rotation), separated by spaces or commas.
    #[arg(long, value_name = "MATRIX", allow_hyphen_values = true, value_parser = spec::parse_matrix)]
    init: Option<RotationSpec>,
    /// Print the result as one JSON object.
    #[arg(long)]
    json: bool,
    /// Write SOURCE moved by the result here (every attribute kept; format by extension).
    #[arg(long, value_name = "OUT")]
    apply: Option<PathBuf>,
    /// Replace OUT if it exists.
    #[arg(long)]
    force: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
}

fn parse_positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("{s:?}: expected a positive number")),
    }
}

fn parse_non_negative(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v >= 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("{s:?}: expected a number ≥ 0")),
    }
}

/// The cloud's column `name` as numbers, if it has one.
fn column<'a>(cloud: &'a Cloud, name: &str) -> Option<&'a [f64]> {
    cloud.columns.iter().find(|c| c.name.eq_ignore_ascii_case(name)).and_then(|c| match &c.values {
        ColumnValues::Numbers { values, .. } => Some(values.as_slice()),
        ColumnValues::Text(_) => None,
    })
}

fn named(path: &Path, e: rotbatch::Error) -> Fail {
    Fail(1, format!("{}: {e}", path.display()))
}

fn points<'a>(cloud: &'a Cloud, path: &Path) -> Result<SoaRef<'a, f64>, Fail> {
    SoaRef::new(&cloud.x, &cloud.y, &cloud.z).map_err(|e| named(path, e))
}

pub(crate) fn register(a: RegisterArgs) -> Result<(), Fail> {
    let init = match a.init {
        None => DTransform::IDENTITY,
        Some(rotation) => {
            let spec = TransformSpec {
                rotation,
                translate: [0.0; 3],
                scale: 1.0,
                center: [0.0; 3],
                inverse: false,
                radians: false,
                allow_affine: false,
            };
            let m = spec.to_affine(&mut Vec::new()).map_err(|m| Fail(2, format!("--init: {m}")))?;
            DTransform::try_from_rows34(m).map_err(|e| Fail(2, format!("--init: {e}")))?
        }
    };
    let options = IcpOptions {
        method: if a.point_to_plane { IcpMethod::PointToPlane } else { IcpMethod::PointToPoint },
        max_correspondence_distance: a.max_distance.unwrap_or(f64::INFINITY),
        max_iterations: a.max_iterations,
        relative_fitness: a.relative_fitness,
        relative_rmse: a.relative_rmse,
        init,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let which = Arc::new(AtomicUsize::new(0));
    on_signals(&stop, &which)?;
    pool(a.threads)?.install(|| {
        let source = read_cloud(&a.source)?;
        let target = read_cloud(&a.target)?;
        // The registration's own time (tree and iterations, no file reading), for scripts
        // comparing against other tools' registration calls.
        let started = std::time::Instant::now();
        let tree = if a.point_to_plane {
            let normals = ["nx", "ny", "nz"].map(|n| column(&target, n));
            let [Some(nx), Some(ny), Some(nz)] = normals else {
                return Err(Fail(
                    1,
                    format!(
                        "{}: --point-to-plane needs normals (nx, ny, nz) in the target",
                        a.target.display()
                    ),
                ));
            };
            let n = SoaRef::new(nx, ny, nz).map_err(|e| named(&a.target, e))?;
            IcpTarget::try_with_normals(points(&target, &a.target)?, n)
        } else {
            IcpTarget::try_new(points(&target, &a.target)?)
        }
        .map_err(|e| named(&a.target, e))?;
        let fit = tree
            .register(points(&source, &a.source)?, &options)
            .map_err(|e| named(&a.source, e))?;
        let seconds = started.elapsed().as_secs_f64();
        let report = if a.json { json(&fit, &options, seconds)? } else { text(&fit)? };
        stdout(&report)?;
        if let Some(out) = &a.apply {
            let t = AffineTransform::try_from_affine(fit.transform.to_affine_coeffs())?;
            let files = Files { input: &a.source, output: out, force: a.force, precision: None };
            run(&files, &t, &stop, &which)?;
        }
        Ok(())
    })
}

/// Shortest round-trip digits, scientific outside the everyday range (as the matrix).
fn show(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) { format!("{x}") } else { format!("{x:e}") }
}

fn text(fit: &Registration) -> Result<String, Fail> {
    let q = fit.rotation()?.to_quat();
    let t = fit.transform.translation();
    Ok(format!(
        "matrix: {}\nquaternion (w, x, y, z): {} {} {} {}\ntranslation: {} {} {}\nfitness: {}\n\
         inlier RMSE: {}\ncorrespondences: {}\niterations: {}\nconverged: {}\n",
        spec::pdal_string(&fit.transform.to_affine_coeffs()),
        show(q.w),
        show(q.x),
        show(q.y),
        show(q.z),
        show(t.x),
        show(t.y),
        show(t.z),
        show(fit.fitness),
        show(fit.inlier_rmse),
        fit.correspondences,
        fit.iterations,
        fit.converged
    ))
}

/// A finite number as JSON (Rust's shortest round-trip digits are valid JSON), anything
/// else as null.
fn num(v: f64) -> String {
    if v.is_finite() { format!("{v:?}") } else { "null".into() }
}

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|&x| num(x)).collect();
    format!("[{}]", items.join(", "))
}

fn json(fit: &Registration, o: &IcpOptions, seconds: f64) -> Result<String, Fail> {
    let q = fit.rotation()?.to_quat();
    let m = fit.transform.to_affine_coeffs();
    let mut m16 = m.to_vec();
    m16.extend([0.0, 0.0, 0.0, 1.0]);
    let method = match o.method {
        IcpMethod::PointToPoint => "point-to-point",
        IcpMethod::PointToPlane => "point-to-plane",
    };
    Ok(format!(
        "{{\"matrix\": {}, \"pdal\": \"{}\", \"quaternion_wxyz\": {}, \"translation\": {}, \
         \"fitness\": {}, \"inlier_rmse\": {}, \"correspondences\": {}, \"iterations\": {}, \
         \"converged\": {}, \"method\": \"{method}\", \"max_distance\": {}, \"seconds\": {}}}\n",
        list(&m16),
        spec::pdal_string(&m),
        list(&[q.w, q.x, q.y, q.z]),
        list(&fit.transform.translation().to_array()),
        num(fit.fitness),
        num(fit.inlier_rmse),
        fit.correspondences,
        fit.iterations,
        fit.converged,
        num(o.max_correspondence_distance),
        num(seconds)
    ))
}
