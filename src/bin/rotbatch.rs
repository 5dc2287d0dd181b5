//! The `rotbatch` command: rotate point-cloud files, motion-compensate them by a trajectory
//! (deskew), estimate the transform between two (align), register one to another (ICP),
//! or describe them.
//!
//! Exit status: 0 on success, 1 for bad input (unreadable or malformed files, points that
//! cannot be stored), 2 for usage errors (missing, conflicting or malformed options).

#[path = "rotbatch/align.rs"]
mod align;
#[path = "rotbatch/register.rs"]
mod register;
#[path = "rotbatch/spec.rs"]
mod spec;

use clap::{ArgGroup, Args, Parser, Subcommand};
use rotbatch::Validation;
use rotbatch::io::{
    AffineTransform, ChunkTransform, DeskewTransform, TransformOptions, read_info, transform_file,
};
use rotbatch::trajectory::{Deskew, Trajectory};
use spec::{Center, RotationSpec, TransformSpec};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

#[derive(Parser, Debug)]
#[command(
    name = "rotbatch",
    version,
    about = "Rotate and transform point-cloud files (PLY, XYZ/CSV text, LAS/LAZ, Parquet)",
    after_help = "Conventions: right-handed, active rotations, angles in degrees unless --radians."
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Transform every point of INPUT and write OUTPUT (format by extension).
    Rotate(Box<RotateArgs>),
    /// Motion-compensate INPUT: move every point by the trajectory's pose at its own time.
    Deskew(Box<DeskewArgs>),
    /// Estimate the rotation, translation (and scale) mapping SOURCE onto TARGET, point i to
    /// point i (Horn / Umeyama), and print it as a 4×4 matrix.
    Align(Box<align::AlignArgs>),
    /// Register SOURCE to TARGET by ICP: print the transform, fitness and inlier RMSE.
    Register(Box<register::RegisterArgs>),
    /// Print the format, point count, properties, bounds and centroid of INPUT.
    Info {
        /// The point-cloud file.
        input: PathBuf,
    },
}

#[derive(Args, Debug)]
#[command(
    after_help = "The transform is p' = s·R·(p − c) + c + t: rotate about the center c, scale \
                  about it, then translate (--inverse undoes all of it). Normals (PLY nx ny nz, \
                  CSV nx,ny,nz columns) are rotated, not translated.\n\
                  Exit status: 0 done, 1 bad input (nothing written), 2 usage error.",
    group(
        ArgGroup::new("rotation")
            .required(true)
            .multiple(false)
            .args(["euler", "quat", "quat_xyzw", "axis_angle", "matrix"])
    )
)]
struct RotateArgs {
    /// The point cloud to read.
    input: PathBuf,
    /// Where to write the result (written to a temporary file, renamed on success).
    output: PathBuf,
    /// Euler angles: three axis letters (upper case intrinsic, lower case extrinsic, as
    /// scipy), then the angles, first angle to first letter; e.g. ZYX:10,20,30.
    #[arg(long, value_name = "SEQ:A,B,C", allow_hyphen_values = true, value_parser = spec::parse_euler)]
    euler: Option<RotationSpec>,
    /// Quaternion, scalar first (as in the paper); normalized if not unit.
    #[arg(long, value_name = "W,X,Y,Z", allow_hyphen_values = true, value_parser = spec::parse_quat)]
    quat: Option<RotationSpec>,
    /// Quaternion, scalar last (as glam, scipy and ROS); normalized if not unit.
    #[arg(long = "quat-xyzw", value_name = "X,Y,Z,W", allow_hyphen_values = true, value_parser = spec::parse_quat_xyzw)]
    quat_xyzw: Option<RotationSpec>,
    /// Rotation by ANGLE about the axis (X, Y, Z).
    #[arg(long = "axis-angle", value_name = "X,Y,Z,ANGLE", allow_hyphen_values = true, value_parser = spec::parse_axis_angle)]
    axis_angle: Option<RotationSpec>,
    /// 16 numbers (row-major 4×4, translation in the last column, as PDAL's
    /// filters.transformation) or 9 (a 3×3 rotation), separated by spaces or commas.
    #[arg(long, value_name = "M", allow_hyphen_values = true, value_parser = spec::parse_matrix)]
    matrix: Option<RotationSpec>,
    /// Translation added after rotating and scaling.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = spec::parse_triple)]
    translate: Option<[f64; 3]>,
    /// Uniform scale about the center, after rotating.
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = spec::parse_scale)]
    scale: Option<f64>,
    /// Center of rotation and scale: origin, centroid (computed in a first pass) or X,Y,Z.
    #[arg(long, value_name = "origin|centroid|X,Y,Z", default_value = "origin", allow_hyphen_values = true, value_parser = spec::parse_center)]
    center: Center,
    /// Apply the inverse of the whole transform.
    #[arg(long)]
    inverse: bool,
    /// Angles are in radians, not degrees.
    #[arg(long)]
    radians: bool,
    /// Accept any affine --matrix (and negative --scale); normals then use the inverse
    /// transpose and are re-normalized.
    #[arg(long)]
    allow_affine: bool,
    /// Decimal places of x y z in text output (.xyz, .txt, .csv); the default writes the
    /// shortest digits that read back to the same number.
    #[arg(long, value_name = "DIGITS", value_parser = clap::value_parser!(u8).range(0..=17))]
    precision: Option<u8>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
    /// Print the effective transform as PDAL's row-major 4×4 string on stdout.
    #[arg(long)]
    print_matrix: bool,
    /// Replace OUTPUT if it exists.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
#[command(after_help = "Each point p, measured in the sensor frame at its time t, becomes \
                  R(t)·p + T(t) in the world frame: R(t) the slerp and T(t) the linear \
                  interpolation between the two poses around t (--inverse maps world points \
                  back: R(t)ᵀ·(p − T(t))). Normals are rotated only.\n\
                  TRAJ is a CSV with a header naming a time column (t, time, timestamp or \
                  gps_time), x, y, z and qw, qx, qy, qz in any order; times strictly \
                  increasing.\n\
                  Exit status: 0 done, 1 bad input (nothing written), 2 usage error.")]
struct DeskewArgs {
    /// The point cloud to read (LAS/LAZ with gps_time, PLY or CSV with a time field).
    input: PathBuf,
    /// Where to write the result (written to a temporary file, renamed on success).
    output: PathBuf,
    /// The trajectory CSV (timed poses, sensor to world).
    #[arg(long, value_name = "TRAJ")]
    trajectory: PathBuf,
    /// The point field holding each point's time (matched case-insensitively).
    #[arg(long, value_name = "NAME", default_value = rotbatch::io::DEFAULT_TIME_FIELD)]
    time_field: String,
    /// Map world points back into the sensor frame.
    #[arg(long)]
    inverse: bool,
    /// Points outside the trajectory's time range take the first or last pose (otherwise
    /// they are an error).
    #[arg(long)]
    clamp: bool,
    /// What to do with non-unit or zero quaternions in TRAJ: strict refuses them, normalize
    /// rescales non-unit ones, skip leaves their poses out (both leave zero and non-finite
    /// ones out); what was done is reported on stderr.
    #[arg(long, value_name = "strict|normalize|skip", default_value = "strict", value_parser = parse_validation)]
    validation: Validation,
    /// Decimal places of x y z in text output (.csv); the default writes the shortest digits
    /// that read back to the same number.
    #[arg(long, value_name = "DIGITS", value_parser = clap::value_parser!(u8).range(0..=17))]
    precision: Option<u8>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
    /// Replace OUTPUT if it exists.
    #[arg(long)]
    force: bool,
}

fn parse_validation(s: &str) -> Result<Validation, String> {
    match s.to_ascii_lowercase().as_str() {
        "strict" => Ok(Validation::Strict),
        "normalize" => Ok(Validation::Normalize),
        "skip" => Ok(Validation::SkipAndFlag),
        _ => Err(format!("{s:?}: expected strict, normalize or skip")),
    }
}

/// A failure with its exit status.
struct Fail(u8, String);

impl From<rotbatch::Error> for Fail {
    fn from(e: rotbatch::Error) -> Self {
        Fail(1, e.to_string())
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Rotate(a) => rotate(*a),
        Cmd::Deskew(a) => deskew(*a),
        Cmd::Align(a) => align::align(*a),
        Cmd::Register(a) => register::register(*a),
        Cmd::Info { input } => {
            read_info(&input).map_err(Fail::from).and_then(|i| stdout(&i.to_string()))
        }
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(Fail(code, msg)) => {
            eprintln!("rotbatch: error: {msg}");
            ExitCode::from(code)
        }
    }
}

/// Prints to stdout; a closed pipe (`rotbatch info f | head`) is not an error, and no
/// write failure is a panic.
fn stdout(text: &str) -> Result<(), Fail> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(Fail(1, format!("writing to stdout: {e}")))
        }
        _ => Ok(()),
    }
}

/// SIGINT and SIGTERM set `stop` (checked by the io layer once per chunk, which then
/// removes the temporary) and record which signal came in `which`; a second signal ends
/// the process at once, as an impatient user expects.
fn on_signals(stop: &Arc<AtomicBool>, which: &Arc<AtomicUsize>) -> Result<(), Fail> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use signal_hook::flag;
    let fail = |e: std::io::Error| Fail(1, format!("installing signal handlers: {e}"));
    for (sig, code) in [(SIGINT, 130), (SIGTERM, 143)] {
        // Registered first, so it sees the flag as it was before this signal set it.
        flag::register_conditional_shutdown(sig, code, Arc::clone(stop)).map_err(fail)?;
        flag::register_usize(sig, Arc::clone(which), sig as usize).map_err(fail)?;
        flag::register(sig, Arc::clone(stop)).map_err(fail)?;
    }
    Ok(())
}

fn rotate(a: RotateArgs) -> Result<(), Fail> {
    let usage = |m: String| Fail(2, m);
    let stop = Arc::new(AtomicBool::new(false));
    let which = Arc::new(AtomicUsize::new(0));
    on_signals(&stop, &which)?;
    let rotation = [a.euler, a.quat, a.quat_xyzw, a.axis_angle, a.matrix]
        .into_iter()
        .flatten()
        .next()
        .ok_or_else(|| usage("exactly one rotation option is required".into()))?;
    pool(a.threads)?.install(|| {
        let center = match a.center {
            Center::Origin => [0.0; 3],
            Center::At(c) => c,
            Center::Centroid => read_info(&a.input)?.centroid.ok_or_else(|| {
                Fail(1, format!("{}: no points, so no centroid", a.input.display()))
            })?,
        };
        let spec = TransformSpec {
            rotation,
            translate: a.translate.unwrap_or([0.0; 3]),
            scale: a.scale.unwrap_or(1.0),
            center,
            inverse: a.inverse,
            radians: a.radians,
            allow_affine: a.allow_affine,
        };
        let mut notes = Vec::new();
        let m = spec.to_affine(&mut notes).map_err(usage)?;
        for n in &notes {
            eprintln!("rotbatch: note: {n}");
        }
        if a.print_matrix {
            stdout(&format!("{}\n", spec::pdal_string(&m)))?;
        }
        let t = AffineTransform::try_from_affine(m)?;
        let files =
            Files { input: &a.input, output: &a.output, force: a.force, precision: a.precision };
        run(&files, &t, &stop, &which)
    })
}

/// Input, output and output options of one run.
struct Files<'a> {
    input: &'a std::path::Path,
    output: &'a std::path::Path,
    force: bool,
    precision: Option<u8>,
}

fn pool(threads: Option<u16>) -> Result<rayon::ThreadPool, Fail> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n.into());
    }
    b.build().map_err(|e| Fail(1, format!("starting worker threads: {e}")))
}

fn deskew(a: DeskewArgs) -> Result<(), Fail> {
    let stop = Arc::new(AtomicBool::new(false));
    let which = Arc::new(AtomicUsize::new(0));
    on_signals(&stop, &which)?;
    let traj = Trajectory::from_csv_path(&a.trajectory, a.validation)?;
    let r = traj.report();
    if r.normalized > 0 {
        eprintln!(
            "rotbatch: note: {}: {} non-unit quaternion(s) normalized",
            a.trajectory.display(),
            r.normalized
        );
    }
    if !r.skipped_lines.is_empty() {
        let lines: Vec<String> = r.skipped_lines.iter().map(u64::to_string).collect();
        eprintln!(
            "rotbatch: note: {}: {} pose(s) left out (zero, non-finite or non-unit quaternion) \
             on line(s) {}",
            a.trajectory.display(),
            lines.len(),
            lines.join(", ")
        );
    }
    let opts = Deskew { inverse: a.inverse, clamp: a.clamp };
    let t = DeskewTransform::new(traj, opts)?.with_time_field(a.time_field.clone());
    let files =
        Files { input: &a.input, output: &a.output, force: a.force, precision: a.precision };
    pool(a.threads)?.install(|| run(&files, &t, &stop, &which))
}

/// Runs one file transform with a progress spinner on a terminal, the interrupt flag and
/// the warnings printed.
fn run(
    f: &Files<'_>,
    t: &dyn ChunkTransform,
    stop: &AtomicBool,
    which: &AtomicUsize,
) -> Result<(), Fail> {
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {human_pos} points, {elapsed}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
        );
        b
    });
    let progress = |done: u64| {
        if let Some(b) = &bar {
            b.set_position(done);
        }
    };
    let opts = TransformOptions {
        force: f.force,
        progress: Some(&progress),
        interrupt: Some(stop),
        precision: f.precision,
        ..Default::default()
    };
    let report = transform_file(f.input, f.output, t, &opts);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    if stop.load(Ordering::Relaxed) {
        // The temporary is gone (dropped with the failed run); OUTPUT was never touched.
        let (code, name) = match which.load(Ordering::Relaxed) {
            s if s == signal_hook::consts::SIGTERM as usize => (143, "SIGTERM"),
            _ => (130, "SIGINT"),
        };
        return Err(Fail(
            code,
            format!("interrupted by {name}; {} left as it was", f.output.display()),
        ));
    }
    let report = report?;
    for w in &report.warnings {
        eprintln!("rotbatch: warning: {w}");
    }
    Ok(())
}
