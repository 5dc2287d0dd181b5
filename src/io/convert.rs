//! The format registry and conversion between formats through the neutral model
//! (`model.rs`): f64 positions plus named columns.
//!
//! Same-format rewrites never come here (they carry every byte they can); this path is for
//! `.ply → .las` and friends, and for `info` and the centroid pass, which only read.

use super::job::Job;
use super::model::{Chunk, Sink, Source, Stats, normal_columns, time_column, transform_chunk};
use super::{Format, Report, text};
use crate::{Error, ErrorKind, Result};
use std::fs::File;
use std::path::Path;

/// Opens `path` as a neutral-model reader.
pub(crate) fn open_source(path: &Path, fmt: Format) -> Result<Box<dyn Source>> {
    let s: Box<dyn Source> = match fmt {
        Format::Ply => Box::new(super::ply::PlySource::open(path)?),
        Format::Xyz => Box::new(text::XyzSource::open(path)?),
        Format::Csv => Box::new(text::CsvSource::open(path)?),
        #[cfg(feature = "las")]
        Format::Las | Format::Laz => Box::new(super::las::LasSource::open(path)?),
        #[cfg(not(feature = "las"))]
        Format::Las | Format::Laz => return Err(super::no_las(path)),
        #[cfg(feature = "parquet")]
        Format::Parquet => Box::new(super::parquet::ParquetSource::open(path)?),
        #[cfg(not(feature = "parquet"))]
        Format::Parquet => return Err(super::no_parquet(path)),
    };
    Ok(s)
}

/// Reads `input`, transforms, writes `fout` through the neutral model.
pub(crate) fn convert(job: &Job<'_>, fin: Format, fout: Format, file: File) -> Result<Report> {
    let (input, temp, t, chunk, progress) = (job.input, job.temp, job.t, job.chunk, job.progress);
    let name = input.display();
    let ctx = |e: Error| e.context(&name);
    let mut src = open_source(input, fin).map_err(ctx)?;
    let fields = src.fields().to_vec();
    let normals = normal_columns(&fields);
    // A timed transform (deskew) reads each point's time from a named column.
    let times = match t.time_field() {
        Some(n) if fin == Format::Xyz => return Err(ctx(xyz_has_no_names(n))),
        Some(n) => Some(time_column(&fields, n).map_err(ctx)?),
        None => None,
    };
    let mut c = Chunk::for_fields(&fields);
    // Writers whose header states counts or bounds get them from a first, read-only pass
    // (which also validates the whole input before anything is written).
    let needs_stats = fout.is_las() || (fout == Format::Ply && src.count().is_none());
    let stats = if needs_stats {
        let mut s = Stats::new();
        loop {
            let n = src.next_chunk(chunk, &mut c).map_err(ctx)?;
            if n == 0 {
                break;
            }
            transform_chunk(t, &mut c, normals, times, s.count).map_err(ctx)?;
            s.add(&c);
        }
        src = open_source(input, fin).map_err(ctx)?;
        Some(s)
    } else {
        None
    };
    let count = stats.map(|s| s.count).or(src.count()).unwrap_or(0);
    let mut warnings = Vec::new();
    let mut sink: Box<dyn Sink> = match fout {
        Format::Ply => Box::new(super::ply::PlySink::new(
            file,
            temp,
            &fields,
            src.coord_type(),
            count,
            &mut warnings,
        )?),
        Format::Xyz | Format::Csv => Box::new(text::TextSink::new(
            file,
            temp,
            &fields,
            src.coord_type(),
            fout == Format::Csv,
            job.precision,
        )?),
        #[cfg(feature = "las")]
        Format::Las | Format::Laz => Box::new(super::las::LasSink::new(
            file,
            fout == Format::Laz,
            &fields,
            stats.unwrap_or(Stats::new()),
            src.coord_type(),
            &mut warnings,
        )?),
        #[cfg(not(feature = "las"))]
        Format::Las | Format::Laz => return Err(super::no_las(temp)),
        #[cfg(feature = "parquet")]
        Format::Parquet => {
            Box::new(super::parquet::ParquetSink::new(file, temp, &fields, src.coord_type())?)
        }
        #[cfg(not(feature = "parquet"))]
        Format::Parquet => return Err(super::no_parquet(temp)),
    };
    let mut done = 0u64;
    loop {
        let n = src.next_chunk(chunk, &mut c).map_err(ctx)?;
        if n == 0 {
            break;
        }
        transform_chunk(t, &mut c, normals, times, done).map_err(ctx)?;
        sink.write(&c).map_err(ctx)?;
        done += n as u64;
        progress(done);
    }
    if let Some(s) = stats.filter(|s| s.count != done) {
        return Err(Error::new(
            ErrorKind::Io,
            format!("{name}: changed while being read ({} points, then {done})", s.count),
        ));
    }
    sink.finish()?;
    let mut lost = src.not_carried();
    lost.append(&mut warnings);
    Ok(Report { points: done, warnings: lost })
}

/// XYZ columns have no names, so no time field can be found in them.
pub(crate) fn xyz_has_no_names(field: &str) -> Error {
    Error::new(
        ErrorKind::Unsupported,
        format!(
            "XYZ columns have no names, so the time field `{field}` cannot be found; use CSV \
             (a header naming the columns) or PLY"
        ),
    )
}
