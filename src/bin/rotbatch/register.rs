//! `rotbatch register`: ICP registration of one file's cloud to another's.

use super::align::{Report, apply_to_file, load_points, print_report};
use super::spec::{self, RotationSpec, TransformSpec};
use super::{Fail, pool};
use clap::Args;
use rotbatch::align::{IcpMethod, IcpOptions, IcpTarget};
use rotbatch::io::{Cloud, ColumnValues, read_cloud};
use rotbatch::{DTransform, SoaRef};
use std::path::{Path, PathBuf};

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
    pool(a.threads)?.install(|| {
        let source = load_points(&a.source)?;
        let target = read_cloud(&a.target)?;
        // The registration's own time (tree and iterations, no file reading), for scripts
        // comparing against other tools' registration calls.
        let started = std::time::Instant::now();
        let target_points = SoaRef::new(&target.x, &target.y, &target.z)?;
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
            IcpTarget::try_with_normals(target_points, SoaRef::new(nx, ny, nz)?)
        } else {
            IcpTarget::try_new(target_points)
        }
        .map_err(|e| named(&a.target, e))?;
        let fit = tree.register(source.soa()?, &options).map_err(|e| {
            Fail(1, format!("{} → {}: {e}", a.source.display(), a.target.display()))
        })?;
        let seconds = started.elapsed().as_secs_f64();
        if !fit.converged {
            eprintln!(
                "rotbatch: note: not converged after {} iteration(s) (--max-iterations)",
                fit.iterations
            );
        }
        if let Some(out) = &a.apply {
            apply_to_file(&a.source, out, &fit.transform, a.force, None)?;
        }
        let mut report = Report {
            transform: fit.transform,
            quat_wxyz: fit.rotation()?.to_quat_coeffs(),
            translation: fit.transform.translation(),
            scale: 1.0,
            points: source.x.len(),
            numbers: vec![("fitness", fit.fitness), ("inlier_rmse", fit.inlier_rmse)],
            counts: vec![
                ("correspondences", fit.correspondences as u64),
                ("iterations", fit.iterations as u64),
            ],
            flags: vec![("converged", fit.converged)],
            words: vec![("method", method_name(options.method).to_owned())],
        };
        if a.json {
            // Timings only where scripts read them: the text output stays reproducible.
            report.numbers.push(("seconds", seconds));
        }
        print_report(&report, a.json)
    })
}

fn method_name(m: IcpMethod) -> &'static str {
    match m {
        IcpMethod::PointToPoint => "point-to-point",
        IcpMethod::PointToPlane => "point-to-plane",
    }
}
