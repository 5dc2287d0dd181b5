//! `rotbatch align SOURCE TARGET`: the similarity that maps SOURCE onto TARGET, point i to
//! point i, printed as PDAL's row-major 4×4 (what `rotate --matrix` takes back), the
//! quaternion, scale, RMSD and conditioning; `--apply OUT` writes the moved source.
//!
//! The report printing ([`Report`], [`print_report`]), the cloud loading ([`load_points`])
//! and `--apply` ([`apply_to_file`]) are shared with any command that estimates a transform
//! between two clouds and reports it the same way.

use super::spec::pdal_string;
use super::{Fail, Files, pool, run, stdout};
use clap::Args;
use glam::DVec3;
use rotbatch::align::{AlignOptions, Alignment, align_points};
use rotbatch::io::{AffineTransform, read_cloud};
use rotbatch::{DTransform, SoaRef};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};

#[derive(Args, Debug)]
#[command(after_help = "Point i of SOURCE corresponds to point i of TARGET (the counts must \
                  match). The result maps SOURCE onto TARGET: target ≈ s·R·source + t, R a \
                  proper rotation, s = 1 unless --scale. The matrix line is PDAL's row-major \
                  4×4 (filters.transformation), which `rotbatch rotate --matrix` applies \
                  (with --allow-affine when s ≠ 1).\n\
                  Exit status: 0 done, 1 bad input (nothing written), 2 usage error.")]
pub(crate) struct AlignArgs {
    /// The point cloud to move (any format `rotbatch info` reads).
    source: PathBuf,
    /// The point cloud it should land on, with the same number of points.
    target: PathBuf,
    /// Estimate a uniform scale too (Umeyama); otherwise rigid.
    #[arg(long)]
    scale: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Write SOURCE moved by the transform to OUT (every attribute kept).
    #[arg(long, value_name = "OUT")]
    apply: Option<PathBuf>,
    /// Replace OUT if it exists.
    #[arg(long)]
    force: bool,
    /// Decimal places of x y z in text output for --apply (.xyz, .txt, .csv).
    #[arg(long, value_name = "DIGITS", value_parser = clap::value_parser!(u8).range(0..=17))]
    precision: Option<u8>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
}

/// The positions of a cloud file, f64 SoA.
pub(crate) struct Points {
    pub(crate) x: Vec<f64>,
    pub(crate) y: Vec<f64>,
    pub(crate) z: Vec<f64>,
}

impl Points {
    pub(crate) fn soa(&self) -> Result<SoaRef<'_, f64>, Fail> {
        Ok(SoaRef::new(&self.x, &self.y, &self.z)?)
    }
}

/// Reads the positions of `path` through the io layer (every format it reads).
pub(crate) fn load_points(path: &Path) -> Result<Points, Fail> {
    let c = read_cloud(path)?;
    Ok(Points { x: c.x, y: c.y, z: c.z })
}

/// What an estimating command prints: the transform and its figures of merit.
pub(crate) struct Report {
    /// The map source → target.
    pub(crate) transform: DTransform,
    /// Its rotation part as a unit quaternion (w, x, y, z), w ≥ 0.
    pub(crate) quat_wxyz: [f64; 4],
    pub(crate) translation: DVec3,
    pub(crate) scale: f64,
    /// How many points (pairs, correspondences) went into the estimate.
    pub(crate) points: usize,
    /// Named figures (`rmsd`, `fitness`, …) in print order, and words (`conditioning`).
    pub(crate) numbers: Vec<(&'static str, f64)>,
    /// Named counts (JSON integers) and yes/no answers (JSON booleans).
    pub(crate) counts: Vec<(&'static str, u64)>,
    pub(crate) flags: Vec<(&'static str, bool)>,
    pub(crate) words: Vec<(&'static str, String)>,
}

impl Report {
    pub(crate) fn from_alignment(a: &Alignment, points: usize) -> Self {
        Report {
            transform: a.to_transform(),
            quat_wxyz: a.rotation.to_quat_coeffs(),
            translation: a.translation,
            scale: a.scale,
            points,
            numbers: vec![("rmsd", a.rmsd), ("spectral_gap", a.spectral_gap)],
            counts: Vec::new(),
            flags: Vec::new(),
            words: vec![("conditioning", a.conditioning.name().to_owned())],
        }
    }

    /// The row-major 4×4 as PDAL's string.
    pub(crate) fn matrix_string(&self) -> String {
        pdal_string(&self.transform.to_affine_coeffs())
    }

    /// Text: one `name: value` line each, the matrix first.
    pub(crate) fn text(&self) -> String {
        let q = self.quat_wxyz.map(num_text).join(" ");
        let t = self.translation.to_array().map(num_text).join(" ");
        let mut s = format!(
            "matrix: {}\nquaternion_wxyz: {q}\ntranslation: {t}\nscale: {}\npoints: {}\n",
            self.matrix_string(),
            num_text(self.scale),
            self.points
        );
        for (k, v) in &self.numbers {
            s += &format!("{k}: {}\n", num_text(*v));
        }
        for (k, v) in &self.counts {
            s += &format!("{k}: {v}\n");
        }
        for (k, v) in &self.flags {
            s += &format!("{k}: {v}\n");
        }
        for (k, v) in &self.words {
            s += &format!("{k}: {v}\n");
        }
        s
    }

    /// One JSON object: `matrix` (16 numbers, row-major), `quaternion_wxyz`, `translation`,
    /// `scale`, then the named figures and words.
    pub(crate) fn json(&self) -> String {
        let num = |v: f64| if v.is_finite() { format!("{v:?}") } else { "null".into() };
        let list = |v: &[f64]| v.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", ");
        let m = self.transform.to_affine_coeffs();
        let mut m16 = m.to_vec();
        m16.extend([0.0, 0.0, 0.0, 1.0]);
        let mut fields = vec![
            format!("\"matrix\": [{}]", list(&m16)),
            format!("\"quaternion_wxyz\": [{}]", list(&self.quat_wxyz)),
            format!("\"translation\": [{}]", list(&self.translation.to_array())),
            format!("\"scale\": {}", num(self.scale)),
            format!("\"points\": {}", self.points),
        ];
        fields.extend(self.numbers.iter().map(|(k, v)| format!("\"{k}\": {}", num(*v))));
        fields.extend(self.counts.iter().map(|(k, v)| format!("\"{k}\": {v}")));
        fields.extend(self.flags.iter().map(|(k, v)| format!("\"{k}\": {v}")));
        fields.extend(self.words.iter().map(|(k, v)| format!("\"{k}\": \"{v}\"")));
        format!("{{{}}}\n", fields.join(", "))
    }
}

/// Shortest round-trip digits, scientific outside the everyday range (as the matrix).
fn num_text(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) { format!("{x}") } else { format!("{x:e}") }
}

/// Prints the report as text or JSON on stdout.
pub(crate) fn print_report(r: &Report, json: bool) -> Result<(), Fail> {
    stdout(&if json { r.json() } else { r.text() })
}

/// Writes `input` moved by `t` to `output` through the io layer's transform path (every
/// attribute, VLR and property kept; normals rotated).
pub(crate) fn apply_to_file(
    input: &Path,
    output: &Path,
    t: &DTransform,
    force: bool,
    precision: Option<u8>,
) -> Result<(), Fail> {
    let stop = Arc::new(AtomicBool::new(false));
    let which = Arc::new(AtomicUsize::new(0));
    super::on_signals(&stop, &which)?;
    let t = AffineTransform::try_from_affine(t.to_affine_coeffs())?;
    run(&Files { input, output, force, precision }, &t, &stop, &which)
}

pub(crate) fn align(a: AlignArgs) -> Result<(), Fail> {
    pool(a.threads)?.install(|| {
        let src = load_points(&a.source)?;
        let dst = load_points(&a.target)?;
        if src.x.len() != dst.x.len() {
            return Err(Fail(
                1,
                format!(
                    "{} has {} points but {} has {}; align pairs point i with point i, so the \
                     counts must match",
                    a.source.display(),
                    src.x.len(),
                    a.target.display(),
                    dst.x.len()
                ),
            ));
        }
        let opts = AlignOptions { scale: a.scale, ..Default::default() };
        let fit = align_points(src.soa()?, dst.soa()?, &opts).map_err(|e| {
            Fail(1, format!("{} → {}: {e}", a.source.display(), a.target.display()))
        })?;
        if fit.conditioning != rotbatch::align::Conditioning::Unique {
            eprintln!(
                "rotbatch: warning: the rotation is not uniquely determined ({}, spectral gap \
                 {:e}); the one printed fits as well as others",
                fit.conditioning, fit.spectral_gap
            );
        }
        if let Some(out) = &a.apply {
            apply_to_file(&a.source, out, &fit.to_transform(), a.force, a.precision)?;
        }
        print_report(&Report::from_alignment(&fit, src.x.len()), a.json)
    })
}
