//! Whole clouds in memory: read a file into positions plus every other column, write one
//! back. For programs that work on the points themselves (the Python package's
//! `read_points` / `write_points`); rewriting a file with transformed coordinates streams
//! instead, through [`transform_file`](super::transform_file).
//!
//! The model is the one format conversion uses: f64 positions and named columns, numeric
//! (with the type the file stores them in) or text (extra columns of XYZ/CSV files). So a
//! cloud read from one format can be written to another; [`write_cloud`] lists what the
//! target cannot hold.
//!
//! ```
//! use rotbatch::io::{read_cloud, write_cloud, Cloud, CloudColumn, ColumnValues, ValueType};
//! # fn main() -> rotbatch::Result<()> {
//! let dir = std::env::temp_dir().join(format!("rotbatch-cloud-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let intensity = ColumnValues::Numbers { ty: ValueType::U16, values: vec![7.0, 9.0] };
//! let mut cloud = Cloud {
//!     x: vec![1.0, 4.0],
//!     y: vec![2.0, 5.0],
//!     z: vec![3.0, 6.0],
//!     coord_type: ValueType::F32,
//!     columns: vec![CloudColumn { name: "intensity".into(), values: intensity }],
//! };
//! cloud.z.iter_mut().for_each(|z| *z += 10.0);
//! let path = dir.join("cloud.ply");
//! assert!(write_cloud(&path, &cloud, false)?.is_empty());
//! let back = read_cloud(&path)?;
//! assert_eq!(back, cloud);
//! // Text formats carry the extra columns as text.
//! let csv = dir.join("cloud.csv");
//! write_cloud(&csv, &back, false)?;
//! assert_eq!(read_cloud(&csv)?.columns[0].values, ColumnValues::Text(vec!["7".into(), "9".into()]));
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok(())
//! # }
//! ```

use super::convert::open_source;
#[cfg(feature = "las")]
use super::model::Stats;
use super::model::{Chunk, Column, Field, Kind, Sink};
use super::ply::header::Scalar;
use super::{DEFAULT_CHUNK_POINTS, Format, output, text};
use crate::{Error, ErrorKind, Result};
use std::path::Path;

/// The type a file stores a number in (PLY's eight scalar types; LAS and text map onto them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ValueType {
    /// Signed 8-bit integer (PLY `char`).
    I8,
    /// Unsigned 8-bit integer (PLY `uchar`).
    U8,
    /// Signed 16-bit integer (PLY `short`).
    I16,
    /// Unsigned 16-bit integer (PLY `ushort`).
    U16,
    /// Signed 32-bit integer (PLY `int`).
    I32,
    /// Unsigned 32-bit integer (PLY `uint`).
    U32,
    /// 32-bit float (PLY `float`).
    F32,
    /// 64-bit float (PLY `double`).
    F64,
}

impl ValueType {
    fn from_scalar(s: Scalar) -> Self {
        match s {
            Scalar::I8 => Self::I8,
            Scalar::U8 => Self::U8,
            Scalar::I16 => Self::I16,
            Scalar::U16 => Self::U16,
            Scalar::I32 => Self::I32,
            Scalar::U32 => Self::U32,
            Scalar::F32 => Self::F32,
            Scalar::F64 => Self::F64,
        }
    }

    fn to_scalar(self) -> Scalar {
        match self {
            Self::I8 => Scalar::I8,
            Self::U8 => Scalar::U8,
            Self::I16 => Scalar::I16,
            Self::U16 => Scalar::U16,
            Self::I32 => Scalar::I32,
            Self::U32 => Scalar::U32,
            Self::F32 => Scalar::F32,
            Self::F64 => Scalar::F64,
        }
    }

    /// The PLY spelling: `char`, `uchar`, `short`, `ushort`, `int`, `uint`, `float`, `double`.
    pub fn name(self) -> &'static str {
        self.to_scalar().name()
    }
}

/// The values of one column.
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnValues {
    /// Numbers (held as f64, which every stored type converts to exactly), with the type
    /// the file stores them in.
    Numbers {
        /// The stored type; [`write_cloud`] writes this type where the format allows.
        ty: ValueType,
        /// One value per point.
        values: Vec<f64>,
    },
    /// Text, carried verbatim (extra columns of XYZ and CSV files).
    Text(Vec<String>),
}

impl ColumnValues {
    /// The number of values.
    pub fn len(&self) -> usize {
        match self {
            Self::Numbers { values, .. } => values.len(),
            Self::Text(v) => v.len(),
        }
    }

    /// True when there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A named column besides x, y, z.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudColumn {
    /// The property, field or header name (`intensity`, `nx`, `red`, `classification`, …).
    pub name: String,
    /// One value per point.
    pub values: ColumnValues,
}

/// A whole point cloud: positions and every other column the file has.
#[derive(Debug, Clone, PartialEq)]
pub struct Cloud {
    /// x of every point.
    pub x: Vec<f64>,
    /// y of every point.
    pub y: Vec<f64>,
    /// z of every point.
    pub z: Vec<f64>,
    /// The type the positions are stored in ([`ValueType::F32`] or [`ValueType::F64`]).
    pub coord_type: ValueType,
    /// The other columns, in file order.
    pub columns: Vec<CloudColumn>,
}

impl Cloud {
    /// The number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    fn check(&self) -> Result<()> {
        let n = self.x.len();
        let lens = [("y", self.y.len()), ("z", self.z.len())].into_iter();
        let cols = self.columns.iter().map(|c| (c.name.as_str(), c.values.len()));
        for (name, len) in lens.chain(cols) {
            if len != n {
                return Err(Error::new(
                    ErrorKind::LengthMismatch,
                    format!("column {name} has {len} values for {n} points"),
                ));
            }
        }
        if let Some(i) = (0..n)
            .find(|&i| !(self.x[i].is_finite() && self.y[i].is_finite() && self.z[i].is_finite()))
        {
            return Err(Error::new(
                ErrorKind::NonFinite,
                format!(
                    "point {i}: ({}, {}, {}) is not finite; files hold finite coordinates",
                    self.x[i], self.y[i], self.z[i]
                ),
            )
            .at_index(i));
        }
        Ok(())
    }
}

/// Reads the whole file into a [`Cloud`] (format by extension, as for
/// [`transform_file`](super::transform_file)).
///
/// # Errors
/// [`ErrorKind::Io`] when the file cannot be read, [`ErrorKind::Parse`] or
/// [`ErrorKind::Unsupported`] naming the file and the line or byte for malformed content.
pub fn read_cloud(path: &Path) -> Result<Cloud> {
    let fmt = Format::from_path(path)?;
    let name = path.display();
    let ctx = |e: Error| e.context(&name);
    let mut src = open_source(path, fmt).map_err(ctx)?;
    let fields = src.fields().to_vec();
    let coord_type = ValueType::from_scalar(src.coord_type());
    let mut cloud = Cloud {
        x: Vec::new(),
        y: Vec::new(),
        z: Vec::new(),
        coord_type,
        columns: fields
            .iter()
            .map(|f| CloudColumn {
                name: f.name.clone(),
                values: match f.kind {
                    Kind::Num(t) => {
                        ColumnValues::Numbers { ty: ValueType::from_scalar(t), values: Vec::new() }
                    }
                    Kind::Text => ColumnValues::Text(Vec::new()),
                },
            })
            .collect(),
    };
    if let Some(n) = src.count().and_then(|n| usize::try_from(n).ok()) {
        cloud.x.reserve(n);
        cloud.y.reserve(n);
        cloud.z.reserve(n);
    }
    let mut c = Chunk::for_fields(&fields);
    while src.next_chunk(DEFAULT_CHUNK_POINTS, &mut c).map_err(ctx)? > 0 {
        cloud.x.extend_from_slice(&c.x);
        cloud.y.extend_from_slice(&c.y);
        cloud.z.extend_from_slice(&c.z);
        for (col, chunk_col) in cloud.columns.iter_mut().zip(&c.cols) {
            match (&mut col.values, chunk_col) {
                (ColumnValues::Numbers { values, .. }, Column::Num(v)) => {
                    values.extend_from_slice(v)
                }
                (ColumnValues::Text(values), Column::Text(v)) => values.extend_from_slice(v),
                _ => {
                    return Err(Error::new(
                        ErrorKind::Parse,
                        format!("{name}: column {} changed type while reading", col.name),
                    ));
                }
            }
        }
    }
    Ok(cloud)
}

/// Writes `cloud` to `path` (format by extension), all or nothing: a temporary file beside
/// the target is renamed over it on success. Returns what the format could not hold (e.g.
/// text columns in PLY become numbers or are dropped, as in format conversion).
///
/// # Errors
/// [`ErrorKind::InvalidArgument`] when `path` exists and `force` is false;
/// [`ErrorKind::LengthMismatch`] when a column's length differs from the point count;
/// [`ErrorKind::NonFinite`] for a NaN or infinite coordinate; [`ErrorKind::Io`] for write
/// failures; what the format's writer refuses (values out of range for LAS, …).
pub fn write_cloud(path: &Path, cloud: &Cloud, force: bool) -> Result<Vec<String>> {
    let fmt = Format::from_path(path)?;
    cloud.check()?;
    let fields: Vec<Field> = cloud
        .columns
        .iter()
        .map(|c| Field {
            name: c.name.clone(),
            kind: match &c.values {
                ColumnValues::Numbers { ty, .. } => Kind::Num(ty.to_scalar()),
                ColumnValues::Text(_) => Kind::Text,
            },
        })
        .collect();
    let coord = cloud.coord_type.to_scalar();
    // No input file here: an empty path never names the target, so only `force` is checked.
    let (out, file) = output::AtomicOutput::create(Path::new(""), path, force)?;
    let temp = out.temp_path().to_path_buf();
    let mut warnings = Vec::new();
    let mut sink: Box<dyn Sink> = match fmt {
        Format::Ply => Box::new(super::ply::PlySink::new(
            file,
            &temp,
            &fields,
            coord,
            cloud.len() as u64,
            &mut warnings,
        )?),
        Format::Xyz | Format::Csv => {
            Box::new(text::TextSink::new(file, &temp, &fields, coord, fmt == Format::Csv, None)?)
        }
        #[cfg(feature = "las")]
        Format::Las | Format::Laz => {
            let mut stats = Stats::new();
            stats.count = cloud.len() as u64;
            for (k, v) in [&cloud.x, &cloud.y, &cloud.z].into_iter().enumerate() {
                for &p in v.iter() {
                    stats.min[k] = stats.min[k].min(p);
                    stats.max[k] = stats.max[k].max(p);
                }
            }
            Box::new(super::las::LasSink::new(
                file,
                fmt == Format::Laz,
                &fields,
                stats,
                coord,
                &mut warnings,
            )?)
        }
        #[cfg(not(feature = "las"))]
        Format::Las | Format::Laz => return Err(super::no_las(path)),
        #[cfg(feature = "parquet")]
        Format::Parquet => Box::new(super::parquet::ParquetSink::new(file, &temp, &fields, coord)?),
        #[cfg(not(feature = "parquet"))]
        Format::Parquet => return Err(super::no_parquet(path)),
    };
    let name = path.display();
    let mut c = Chunk::for_fields(&fields);
    let mut start = 0;
    while start < cloud.len() {
        let end = (start + DEFAULT_CHUNK_POINTS).min(cloud.len());
        c.clear();
        c.x.extend_from_slice(&cloud.x[start..end]);
        c.y.extend_from_slice(&cloud.y[start..end]);
        c.z.extend_from_slice(&cloud.z[start..end]);
        for (dst, col) in c.cols.iter_mut().zip(&cloud.columns) {
            match (dst, &col.values) {
                (Column::Num(d), ColumnValues::Numbers { values, .. }) => {
                    d.extend_from_slice(&values[start..end]);
                }
                (Column::Text(d), ColumnValues::Text(values)) => {
                    d.extend_from_slice(&values[start..end]);
                }
                _ => unreachable!("the chunk's columns are made from the cloud's"),
            }
        }
        sink.write(&c).map_err(|e| e.context(&name))?;
        start = end;
    }
    sink.finish().map_err(|e| e.context(&name))?;
    out.commit()?;
    Ok(warnings)
}
