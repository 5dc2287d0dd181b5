//! Parquet (feature `parquet`), through the `parquet` crate's Arrow reader and writer.
//!
//! - `rewrite.rs`: the same-format rewrite. Row group by row group, every root column is
//!   its own task on the rayon pool: it streams its column chunk in batches and re-encodes
//!   it; the coordinate task also transforms x, y, z (and nx, ny, nz) through the
//!   [`ChunkTransform`](super::ChunkTransform) seam. The encoded chunks are appended in
//!   column order, so the Arrow schema, the key-value metadata, each column's codec and
//!   dictionary choice and the row-group boundaries are the input's.
//! - `pages.rs`: the column readers both use, built as the crate's reader builder builds
//!   them but with every page checked before the decoder sees it (the decoder trusts page
//!   headers and panics on some lies).
//! - `source.rs`: the neutral model, for conversions, `info` and whole-cloud reads. Columns
//!   are named as PDAL's Arrow/Parquet writer names its dimensions (`X`, `Y`, `Z`,
//!   `Intensity`, `ReturnNumber`, `GpsTime`, …), mapped to the model's names (`intensity`,
//!   `return_number`, `gps_time`, …) on reading and back on writing.
//!
//! Coordinates are the `x`, `y`, `z` columns matched case-insensitively, Float32 or Float64;
//! integer coordinates, nulls in a coordinate column and files that are not Parquet are
//! errors naming the column, row group and row.

mod pages;
mod rewrite;
mod source;

pub(crate) use rewrite::transform;
pub(crate) use source::{ParquetSink, ParquetSource};

use crate::{Error, ErrorKind, Result};
use arrow_array::Array;
use arrow_schema::{DataType, Schema};

/// PDAL's dimension names (its Arrow/Parquet writer uses them as column names) and the
/// neutral model's names for the same fields (the LAS field names of `io/las`).
const PDAL_NAMES: &[(&str, &str)] = &[
    ("Intensity", "intensity"),
    ("ReturnNumber", "return_number"),
    ("NumberOfReturns", "number_of_returns"),
    ("Classification", "classification"),
    ("ScanAngleRank", "scan_angle"),
    ("UserData", "user_data"),
    ("PointSourceId", "point_source_id"),
    ("GpsTime", "gps_time"),
    ("Red", "red"),
    ("Green", "green"),
    ("Blue", "blue"),
    ("Infrared", "nir"),
    ("NormalX", "nx"),
    ("NormalY", "ny"),
    ("NormalZ", "nz"),
];

/// The model's name for a Parquet column (PDAL names mapped, others as they are).
pub(crate) fn model_name(column: &str) -> String {
    PDAL_NAMES
        .iter()
        .find(|(p, _)| p.eq_ignore_ascii_case(column))
        .map_or_else(|| column.to_string(), |(_, m)| (*m).to_string())
}

/// The Parquet column name for a model field (PDAL's name where it has one).
pub(crate) fn pdal_name(field: &str) -> String {
    PDAL_NAMES
        .iter()
        .find(|(_, m)| m.eq_ignore_ascii_case(field))
        .map_or_else(|| field.to_string(), |(p, _)| (*p).to_string())
}

/// The root columns named `names` (case-insensitively), when every one is there.
pub(crate) fn find_triple(schema: &Schema, names: [&str; 3]) -> Option<[usize; 3]> {
    let find = |n: &str| schema.fields().iter().position(|f| f.name().eq_ignore_ascii_case(n));
    Some([find(names[0])?, find(names[1])?, find(names[2])?])
}

/// Where the coordinates are, and their type (Float32 or Float64).
pub(crate) fn coordinate_columns(schema: &Schema) -> Result<([usize; 3], DataType)> {
    let idx = find_triple(schema, ["x", "y", "z"]).ok_or_else(|| {
        let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
        Error::new(
            ErrorKind::Unsupported,
            format!(
                "no x, y, z columns (matched case-insensitively); the file has {}",
                if names.is_empty() { "no columns".into() } else { names.join(", ") }
            ),
        )
    })?;
    let ty = float_triple(schema, idx, "coordinate")?;
    Ok((idx, ty))
}

/// The one float type of three columns, or an error naming the column that is not.
pub(crate) fn float_triple(schema: &Schema, idx: [usize; 3], what: &str) -> Result<DataType> {
    let f = idx.map(|i| schema.field(i));
    for g in f {
        if !matches!(g.data_type(), DataType::Float32 | DataType::Float64) {
            return Err(Error::new(
                ErrorKind::Unsupported,
                format!(
                    "{what} column `{}` is {}; expected Float32 or Float64 (scaled integer \
                     coordinates are not supported)",
                    g.name(),
                    g.data_type()
                ),
            ));
        }
    }
    if f[1].data_type() != f[0].data_type() || f[2].data_type() != f[0].data_type() {
        return Err(Error::new(
            ErrorKind::Unsupported,
            format!(
                "{what} columns `{}`, `{}`, `{}` are {}, {}, {}; expected one float type",
                f[0].name(),
                f[1].name(),
                f[2].name(),
                f[0].data_type(),
                f[1].data_type(),
                f[2].data_type()
            ),
        ));
    }
    Ok(f[0].data_type().clone())
}

/// An error for the first null of a column that must have a value in every row, naming the
/// row group and the row (within the group and within the file).
pub(crate) fn check_no_nulls(
    a: &dyn Array,
    column: &str,
    row_group: usize,
    first_row: u64,
    group_start: u64,
) -> Result<()> {
    let Some(nulls) = a.logical_nulls() else { return Ok(()) };
    if nulls.null_count() == 0 {
        return Ok(());
    }
    let i = (0..a.len()).find(|&i| nulls.is_null(i)).unwrap_or(0);
    let row = first_row + i as u64;
    Err(Error::new(
        ErrorKind::Parse,
        format!(
            "column `{column}`, row group {row_group}, row {} (row {row} of the file): null; \
             every point needs a value here",
            row - group_start
        ),
    ))
}

/// A `parquet` crate error as ours: the file is malformed or not Parquet.
pub(crate) fn parquet_error(e: parquet::errors::ParquetError) -> Error {
    use parquet::errors::ParquetError as P;
    match e {
        P::External(inner) => match inner.downcast::<std::io::Error>() {
            Ok(io) => Error::io("reading Parquet", *io),
            Err(other) => Error::new(ErrorKind::Parse, format!("Parquet: {other}")),
        },
        // Its Display says "Parquet error: " first; ours says "Parquet: ".
        P::General(m) => Error::new(ErrorKind::Parse, format!("Parquet: {m}")),
        other => Error::new(ErrorKind::Parse, format!("Parquet: {other}")),
    }
}

/// An `arrow` error met while decoding, as ours.
pub(crate) fn arrow_error(e: arrow_schema::ArrowError) -> Error {
    match e {
        arrow_schema::ArrowError::ParquetError(m) => {
            // The `parquet` crate's message, with its "Parquet error: " in front.
            let m = m.strip_prefix("Parquet error: ").unwrap_or(&m);
            Error::new(ErrorKind::Parse, format!("Parquet: {m}"))
        }
        arrow_schema::ArrowError::IoError(m, io) => Error::io(format!("reading Parquet: {m}"), io),
        other => Error::new(ErrorKind::Parse, format!("Parquet: {other}")),
    }
}

/// Runs `f`, turning a panic inside the `parquet` crate into a parse error, so bad input never
/// aborts the program. A last resort: the inputs known to reach a panic are refused before
/// the crate gets to it (the footer's extents in `rewrite::check_extents`, the pages in
/// `pages.rs`), and the fuzz build aborts on any panic, so the guard hides none from it.
pub(crate) fn guarded<R>(what: &str, f: impl FnOnce() -> Result<R>) -> Result<R> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown failure".into());
            Err(Error::new(
                ErrorKind::Parse,
                format!("{what}: malformed Parquet data (the decoder failed: {msg})"),
            ))
        }
    }
}
