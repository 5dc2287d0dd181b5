//! Point-cloud files: streaming readers and writers for PLY, XYZ/CSV text and LAS/LAZ.
//!
//! Files are processed in bounded chunks ([`DEFAULT_CHUNK_POINTS`] points at a time), so
//! memory stays flat however large the file is. The format is chosen by extension:
//!
//! | extension        | format                                                        |
//! |------------------|---------------------------------------------------------------|
//! | `.ply`           | PLY, ascii / binary little- and big-endian                    |
//! | `.xyz`, `.txt`   | whitespace-separated text, first three columns x y z          |
//! | `.csv`           | comma-separated text with a header naming the x, y, z columns |
//! | `.las`, `.laz`   | ASPRS LAS, LAZ-compressed (feature `las`)                     |
//! | `.parquet`       | Apache Parquet with x, y, z float columns (feature `parquet`) |
//!
//! [`transform_file`] rewrites a file with every coordinate transformed and everything
//! else carried through: PLY keeps every element, property, comment and `obj_info` (only
//! `x y z` and the normals `nx ny nz` change); text keeps extra columns and comment lines
//! verbatim; LAS keeps every point field, VLR, point format and version, with offsets and
//! bounds recomputed; Parquet keeps every column, the Arrow schema, the key-value metadata,
//! the row groups and each column's codec (rewritten row group by row group, columns in
//! parallel). Writing to another format keeps what the target can hold and lists
//! what it dropped in [`Report::warnings`]. XYZ columns have no names, so normals in an
//! `.xyz` file cannot be recognized and are carried unrotated (with a warning); a `.csv`
//! header naming `nx, ny, nz`, or PLY, gets them rotated.
//!
//! Coordinates go through a [`ChunkTransform`]; [`AffineTransform`] runs the crate's SIMD
//! engine (`float` PLY properties in f32, everything else in f64). [`DeskewTransform`]
//! moves each point by a [`Trajectory`](crate::trajectory::Trajectory)'s pose at the point's
//! own time: LAS/LAZ records give their `gps_time` (point formats 1 and 3–10) and PLY
//! vertices a named property, read from the records, whose other bytes are carried as for
//! any rewrite; CSV gives a named column (through the neutral model, as conversions do);
//! XYZ has no column names and is refused.
//!
//! The output is written to a temporary file beside the target and renamed over it only on
//! success: an error never leaves a partial file.
//!
//! ```
//! use rotbatch::io::{transform_file, AffineTransform, TransformOptions};
//! # fn main() -> rotbatch::Result<()> {
//! let dir = std::env::temp_dir().join(format!("rotbatch-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let (input, output) = (dir.join("in.xyz"), dir.join("out.xyz"));
//! std::fs::write(&input, "# a comment\n1 2 3 red\n").unwrap();
//! // Translate by (10, 0, 0).
//! let t = AffineTransform::try_from_affine([1., 0., 0., 10., 0., 1., 0., 0., 0., 0., 1., 0.])?;
//! let report = transform_file(&input, &output, &t, &TransformOptions::default())?;
//! assert_eq!(report.points, 1);
//! assert_eq!(std::fs::read_to_string(&output).unwrap(), "# a comment\n11 2 3 red\n");
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok(())
//! # }
//! ```

mod cloud;
mod convert;
mod deskew;
mod info;
mod job;
#[cfg(feature = "las")]
mod las;
mod model;
mod output;
#[cfg(feature = "parquet")]
mod parquet;
mod ply;
mod text;
mod transform;

pub use cloud::{Cloud, CloudColumn, ColumnValues, ValueType, read_cloud, write_cloud};
pub use deskew::{DEFAULT_TIME_FIELD, DeskewTransform};
pub use info::{CloudInfo, PropertyInfo, read_info};
pub use transform::{AffineTransform, ChunkTransform, ORTHONORMAL_TOLERANCE};

use crate::{Error, ErrorKind, Result};
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// Points per chunk unless [`TransformOptions::chunk_points`] says otherwise: large enough
/// that per-chunk costs vanish, small enough (tens of MB) to stay far from any memory limit.
pub const DEFAULT_CHUNK_POINTS: usize = 1 << 16;

/// A point-cloud file format, as chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Format {
    /// Stanford PLY (ascii, binary little- or big-endian).
    Ply,
    /// Whitespace-separated text, first three columns x y z (`.xyz`, `.txt`).
    Xyz,
    /// Comma-separated text with a header row (`.csv`).
    Csv,
    /// ASPRS LAS.
    Las,
    /// LAZ (compressed LAS).
    Laz,
    /// Apache Parquet (`.parquet`; feature `parquet`).
    Parquet,
}

impl Format {
    /// The format a path's extension names (case-insensitive).
    ///
    /// ```
    /// use rotbatch::io::Format;
    /// assert_eq!(Format::from_path("scan.PLY".as_ref()).unwrap(), Format::Ply);
    /// assert!(Format::from_path("scan.e57".as_ref()).is_err());
    /// ```
    pub fn from_path(path: &Path) -> Result<Self> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        Ok(match ext.as_str() {
            "ply" => Self::Ply,
            "xyz" | "txt" => Self::Xyz,
            "csv" => Self::Csv,
            "las" => Self::Las,
            "laz" => Self::Laz,
            "parquet" => Self::Parquet,
            _ => {
                return Err(Error::new(
                    ErrorKind::Unsupported,
                    format!(
                        "{}: unknown file extension {ext:?}; expected .ply, .xyz, .txt, .csv, \
                         .las, .laz or .parquet",
                        path.display()
                    ),
                ));
            }
        })
    }

    /// A short name: `PLY`, `XYZ`, `CSV`, `LAS`, `LAZ`, `Parquet`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ply => "PLY",
            Self::Xyz => "XYZ",
            Self::Csv => "CSV",
            Self::Las => "LAS",
            Self::Laz => "LAZ",
            Self::Parquet => "Parquet",
        }
    }

    fn is_las(self) -> bool {
        matches!(self, Self::Las | Self::Laz)
    }
}

/// Options of [`transform_file`].
#[derive(Clone, Copy)]
pub struct TransformOptions<'a> {
    /// Replace an existing output file.
    pub force: bool,
    /// Points per chunk (memory use is proportional to it).
    pub chunk_points: usize,
    /// Called after each chunk with the number of points done so far.
    pub progress: Option<&'a (dyn Fn(u64) + Sync)>,
    /// Checked once per chunk: when set (by a signal handler, say), the run stops with an
    /// [`ErrorKind::Io`] error of kind `Interrupted`, the temporary is removed and the
    /// output is left untouched.
    pub interrupt: Option<&'a AtomicBool>,
    /// Decimal places of x y z in text output (XYZ, CSV); `None` (the default) writes the
    /// shortest text that reads back to the same number.
    pub precision: Option<u8>,
}

impl Default for TransformOptions<'_> {
    fn default() -> Self {
        Self {
            force: false,
            chunk_points: DEFAULT_CHUNK_POINTS,
            progress: None,
            interrupt: None,
            precision: None,
        }
    }
}

impl std::fmt::Debug for TransformOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TransformOptions")
            .field("force", &self.force)
            .field("chunk_points", &self.chunk_points)
            .field("progress", &self.progress.is_some())
            .field("interrupt", &self.interrupt.is_some())
            .field("precision", &self.precision)
            .finish()
    }
}

/// What [`transform_file`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Report {
    /// Points written.
    pub points: u64,
    /// What the output format could not hold and was dropped (empty for same-format output).
    pub warnings: Vec<String>,
}

/// Reads `input`, transforms every point with `t` and writes `output`, all or nothing.
///
/// The formats come from the extensions. Refuses `output == input` and (without
/// [`TransformOptions::force`]) an existing `output`. Malformed input gives an
/// [`ErrorKind::Parse`] or [`ErrorKind::Unsupported`] error naming the file and the line or
/// byte offset; `output` is then left untouched.
pub fn transform_file(
    input: &Path,
    output: &Path,
    t: &dyn ChunkTransform,
    opts: &TransformOptions<'_>,
) -> Result<Report> {
    let (fin, fout) = (Format::from_path(input)?, Format::from_path(output)?);
    let timed = t.time_field();
    if let (Some(f), Format::Xyz) = (timed, fin) {
        return Err(convert::xyz_has_no_names(f).context(input.display()));
    }
    // Timed transforms (deskew) take text through the neutral model, which finds the time
    // column by name; the PLY and LAS record paths read the times from the records.
    let fast = timed.is_none();
    let (out, file) = output::AtomicOutput::create(input, output, opts.force)?;
    let chunk = opts.chunk_points.max(1);
    let progress = opts.progress.unwrap_or(&|_| {});
    let name = input.display();
    let guarded;
    let t: &dyn ChunkTransform = match opts.interrupt {
        Some(flag) => {
            guarded = job::Interruptible { inner: t, flag };
            &guarded
        }
        None => t,
    };
    let job = job::Job {
        input,
        temp: out.temp_path(),
        t,
        chunk,
        progress,
        interrupt: opts.interrupt,
        precision: opts.precision,
    };
    let report = match (fin, fout) {
        (Format::Ply, Format::Ply) => Report {
            points: ply::transform(&job, file).map_err(|e| e.context(&name))?,
            warnings: Vec::new(),
        },
        (Format::Xyz, Format::Xyz) if fast => {
            let (points, warnings) =
                text::transform_xyz(&job, file).map_err(|e| e.context(&name))?;
            Report { points, warnings }
        }
        (Format::Csv, Format::Csv) if fast => Report {
            points: text::transform_csv(&job, file).map_err(|e| e.context(&name))?,
            warnings: Vec::new(),
        },
        #[cfg(feature = "las")]
        (a, b) if a.is_las() && b.is_las() => {
            let (points, warnings) =
                las::transform(&job, file, b == Format::Laz).map_err(|e| e.context(&name))?;
            Report { points, warnings }
        }
        #[cfg(feature = "parquet")]
        (Format::Parquet, Format::Parquet) => {
            let (points, warnings) =
                parquet::transform(&job, file).map_err(|e| e.context(&name))?;
            Report { points, warnings }
        }
        _ => convert::convert(&job, fin, fout, file)?,
    };
    out.commit()?;
    Ok(report)
}

#[cfg(not(feature = "parquet"))]
fn no_parquet(path: &Path) -> Error {
    Error::new(
        ErrorKind::Unsupported,
        format!(
            "{}: Parquet support is not compiled in (enable feature `parquet`)",
            path.display()
        ),
    )
}

#[cfg(not(feature = "las"))]
fn no_las(path: &Path) -> Error {
    Error::new(
        ErrorKind::Unsupported,
        format!("{}: LAS/LAZ support is not compiled in (enable feature `las`)", path.display()),
    )
}
