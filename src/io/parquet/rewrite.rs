//! Parquet → Parquet: every column carried, the coordinates transformed, in parallel.
//!
//! A row group is cut into tasks, one per root column, plus one for the coordinates (and
//! normals); tasks run on the rayon pool, each opening the file itself (a cloned handle
//! would share the seek position) and streaming its column chunk in batches of the job's
//! chunk size into its own column writer. Memory is bounded by one row group's encoded
//! output plus a batch per task, whatever the file's size. The coordinate task decodes its
//! columns side by side, hands them to the transform and encodes them side by side, so a
//! file with nothing but x, y, z uses every core too.
//!
//! Kept from the input: the Arrow schema (written back as `ARROW:schema`), every other
//! key-value pair of the footer, the row-group boundaries, the writer version, and per
//! column the compression codec (at the codec's default level: Parquet does not record the
//! level) and whether its data pages ended up dictionary-encoded.

use super::pages::checked_reader;
use super::{arrow_error, parquet_error};
use super::{check_no_nulls, coordinate_columns, find_triple, float_triple, guarded};
use crate::arrow::{ArrowReal, FloatArray};
use crate::io::job::Job;
use crate::io::output;
use crate::io::transform::{Coord, apply_checked, apply_checked_timed};
use crate::{Error, ErrorKind, Result};
use arrow_array::cast::AsArray;
use arrow_array::{ArrayRef, RecordBatch};
use arrow_buffer::ScalarBuffer;
use arrow_schema::{DataType, SchemaRef};
use parquet::arrow::arrow_reader::{
    ArrowReaderMetadata, ArrowReaderOptions, ParquetRecordBatchReader,
};
use parquet::arrow::arrow_writer::{ArrowColumnChunk, ArrowColumnWriter, compute_leaves};
use parquet::arrow::{ArrowWriter, arrow_writer::ArrowWriterOptions};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{WriterProperties, WriterVersion};
use rayon::prelude::*;
use std::fs::File;
use std::sync::Arc;

/// What the coordinate task transforms, as root-column indices.
#[derive(Debug, Clone, Copy)]
struct Plan {
    pos: [usize; 3],
    normals: Option<[usize; 3]>,
    time: Option<usize>,
}

/// Opens the input's footer (metadata, Arrow schema), guarded against decoder panics.
pub(crate) fn open_metadata(path: &std::path::Path) -> Result<ArrowReaderMetadata> {
    let f = File::open(path).map_err(|e| Error::io("opening", e))?;
    let len = f.metadata().map_err(|e| Error::io("reading the size of", e))?.len();
    let meta = guarded("reading the footer", || {
        ArrowReaderMetadata::load(&f, ArrowReaderOptions::new()).map_err(parquet_error)
    })
    .map_err(not_parquet)?;
    check_extents(&meta, len)?;
    Ok(meta)
}

/// Every row count, column-chunk offset and size the footer states must fit the file: the
/// `parquet` crate asserts on negative ones (found by fuzzing:
/// `fuzz/regressions/parquet-negative-column-offset.parquet`) and would seek past the end on
/// others. Checked before any column is read.
fn check_extents(meta: &ArrowReaderMetadata, file_len: u64) -> Result<()> {
    for (g, rg) in meta.metadata().row_groups().iter().enumerate() {
        if rg.num_rows() < 0 {
            return Err(Error::new(
                ErrorKind::Parse,
                format!("row group {g}: negative row count {}", rg.num_rows()),
            ));
        }
        for (c, col) in rg.columns().iter().enumerate() {
            let start = col.dictionary_page_offset().unwrap_or(col.data_page_offset());
            let size = col.compressed_size();
            let fits = start >= 0
                && size >= 0
                && col.data_page_offset() >= 0
                && (start as u64).checked_add(size as u64).is_some_and(|end| end <= file_len);
            if !fits {
                return Err(Error::new(
                    ErrorKind::Parse,
                    format!(
                        "row group {g}, column {c} (`{}`): the footer puts its {size} bytes at offset {start}, outside the file's {file_len} bytes",
                        col.column_path()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// A footer that does not parse usually means the file is not Parquet at all: say so.
fn not_parquet(e: Error) -> Error {
    if e.kind() == ErrorKind::Parse {
        Error::new(ErrorKind::Parse, format!("not a readable Parquet file ({})", e.message()))
    } else {
        e
    }
}

/// The column the timed transform takes its times from (case-insensitively; PDAL's
/// `GpsTime` for `gps_time`), Float32 or Float64.
fn time_column(schema: &SchemaRef, name: &str) -> Result<usize> {
    let alt = super::pdal_name(name);
    let i = schema
        .fields()
        .iter()
        .position(|f| f.name().eq_ignore_ascii_case(name) || f.name().eq_ignore_ascii_case(&alt))
        .ok_or_else(|| {
            let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
            Error::new(
                ErrorKind::InvalidArgument,
                format!(
                    "no column `{name}` to take times from; the file has {} (choose one with \
                     --time-field)",
                    names.join(", ")
                ),
            )
        })?;
    match schema.field(i).data_type() {
        DataType::Float32 | DataType::Float64 => Ok(i),
        t => Err(Error::new(
            ErrorKind::Unsupported,
            format!("time column `{}` is {t}; expected Float32 or Float64", schema.field(i).name()),
        )),
    }
}

/// Rewrites `job.input` into `file`; returns the rows written and the warnings.
pub(crate) fn transform(job: &Job<'_>, file: File) -> Result<(u64, Vec<String>)> {
    let meta = open_metadata(job.input)?;
    let schema = Arc::clone(meta.schema());
    let (pos, _) = coordinate_columns(&schema)?;
    let mut warnings = Vec::new();
    let normals = find_triple(&schema, ["nx", "ny", "nz"])
        .or_else(|| find_triple(&schema, ["NormalX", "NormalY", "NormalZ"]));
    let normals = match normals.map(|n| (n, float_triple(&schema, n, "normal"))) {
        Some((n, Ok(_))) => Some(n),
        Some((_, Err(e))) => {
            warnings.push(format!("normals carried unrotated: {}", e.message()));
            None
        }
        None => None,
    };
    let time = job.t.time_field().map(|n| time_column(&schema, n)).transpose()?;
    let plan = Plan { pos, normals, time };

    let md = Arc::clone(meta.metadata());
    let props = writer_properties(&md)?;
    let opts = ArrowWriterOptions::new().with_properties(props);
    let w = ArrowWriter::try_new_with_options(output::buffered(file), Arc::clone(&schema), opts)
        .map_err(|e| write_error(job, e))?;
    let (mut writer, factory) = w.into_serialized_writer().map_err(|e| write_error(job, e))?;
    let out_descr = writer.schema_descr();
    // Leaves of each root column, in the writer's schema (leaf order is column order).
    let mut leaves_of: Vec<Vec<usize>> = vec![Vec::new(); schema.fields().len()];
    for leaf in 0..out_descr.num_columns() {
        let root = out_descr.get_column_root_idx(leaf);
        leaves_of
            .get_mut(root)
            .ok_or_else(|| {
                Error::new(
                    ErrorKind::Unsupported,
                    "the Parquet schema has more roots than the Arrow schema",
                )
            })?
            .push(leaf);
    }

    let mut done = 0u64;
    for rg in 0..md.num_row_groups() {
        job.check_interrupted()?;
        let rows = md.row_group(rg).num_rows();
        let rows = u64::try_from(rows).map_err(|_| {
            Error::new(ErrorKind::Parse, format!("row group {rg}: negative row count {rows}"))
        })?;
        let mut writers: Vec<Option<ArrowColumnWriter>> = factory
            .create_column_writers(rg)
            .map_err(|e| write_error(job, e))?
            .into_iter()
            .map(Some)
            .collect();
        let mut take = |root: usize| -> Vec<(usize, ArrowColumnWriter)> {
            leaves_of[root].iter().filter_map(|&l| writers[l].take().map(|w| (l, w))).collect()
        };
        let coord_roots: Vec<usize> =
            plan.pos.iter().chain(plan.normals.iter().flatten()).copied().collect();
        let mut tasks: Vec<Task> = Vec::new();
        tasks.push(Task::Coords(coord_roots.iter().map(|&r| (r, take(r))).collect()));
        for r in (0..schema.fields().len()).filter(|r| !coord_roots.contains(r)) {
            tasks.push(Task::Plain(r, take(r)));
        }
        let ctx = Ctx { job, meta: &meta, schema: &schema, plan, rg, start: done, rows };
        let chunks: Vec<Vec<(usize, ArrowColumnChunk)>> =
            tasks.into_par_iter().map(|t| t.run(&ctx)).collect::<Result<_>>()?;
        let mut chunks: Vec<(usize, ArrowColumnChunk)> = chunks.into_iter().flatten().collect();
        chunks.sort_by_key(|(leaf, _)| *leaf);
        let mut rgw = writer.next_row_group().map_err(|e| write_error(job, e))?;
        for (_, c) in chunks {
            c.append_to_row_group(&mut rgw).map_err(|e| write_error(job, e))?;
        }
        rgw.close().map_err(|e| write_error(job, e))?;
        done += rows;
        (job.progress)(done);
    }
    let w = writer.into_inner().map_err(|e| write_error(job, e))?;
    output::finish(w, job.temp)?;
    Ok((done, warnings))
}

fn write_error(job: &Job<'_>, e: parquet::errors::ParquetError) -> Error {
    match e {
        parquet::errors::ParquetError::External(inner) => {
            match inner.downcast::<std::io::Error>() {
                Ok(io) => Error::io(format!("writing {}", job.temp.display()), *io),
                Err(other) => Error::new(ErrorKind::Io, format!("writing Parquet: {other}")),
            }
        }
        other => Error::new(ErrorKind::Io, format!("writing Parquet: {other}")),
    }
}

/// The input's writer version, key-value metadata, and per-column codec and dictionary use.
fn writer_properties(md: &parquet::file::metadata::ParquetMetaData) -> Result<WriterProperties> {
    let fm = md.file_metadata();
    let kv: Vec<KeyValue> = fm
        .key_value_metadata()
        .map(|kv| kv.iter().filter(|k| k.key != "ARROW:schema").cloned().collect())
        .unwrap_or_default();
    let mut b = WriterProperties::builder()
        .set_writer_version(if fm.version() >= 2 {
            WriterVersion::PARQUET_2_0
        } else {
            WriterVersion::PARQUET_1_0
        })
        .set_key_value_metadata((!kv.is_empty()).then_some(kv))
        // Row groups are cut where the input cut them, not by the writer.
        .set_max_row_group_row_count(None)
        .set_max_row_group_bytes(None);
    if md.num_row_groups() > 0 {
        for c in md.row_group(0).columns() {
            b = b
                .set_column_compression(c.column_path().clone(), c.compression())
                .set_column_dictionary_enabled(c.column_path().clone(), dictionary_kept(c));
        }
    }
    Ok(b.build())
}

/// Whether the input's writer ended up dictionary-encoding a column: it has a dictionary
/// page and its data pages did not fall back to PLAIN (as writers do when the dictionary
/// grows too large, e.g. for float coordinates). Trying a dictionary on such a column again
/// costs an encoding pass per page for nothing.
fn dictionary_kept(c: &parquet::file::metadata::ColumnChunkMetaData) -> bool {
    c.dictionary_page_offset().is_some()
        && !c.page_encoding_stats_mask().is_some_and(|m| m.is_set(parquet::basic::Encoding::PLAIN))
}

/// What every task of one row group needs.
struct Ctx<'a> {
    job: &'a Job<'a>,
    meta: &'a ArrowReaderMetadata,
    schema: &'a SchemaRef,
    plan: Plan,
    rg: usize,
    /// The file row of the row group's first row.
    start: u64,
    rows: u64,
}

impl Ctx<'_> {
    /// A reader of one root column of this row group, on its own file handle.
    fn reader(&self, root: usize) -> Result<ParquetRecordBatchReader> {
        guarded("opening a column", || {
            checked_reader(self.job.input, self.meta, [root], Some(vec![self.rg]), self.job.chunk)
        })
    }

    fn name(&self, root: usize) -> &str {
        self.schema.field(root).name()
    }

    fn context(&self, root: usize, e: Error) -> Error {
        e.context(format!("column `{}`, row group {}", self.name(root), self.rg))
    }
}

/// The next batch of a reader, its decoder's panics and errors made ours.
fn next_batch(r: &mut ParquetRecordBatchReader) -> Result<Option<RecordBatch>> {
    guarded("decoding", || r.next().transpose().map_err(arrow_error))
}

enum Task {
    /// One root column carried as it is, with its leaves' writers.
    Plain(usize, Vec<(usize, ArrowColumnWriter)>),
    /// The coordinate (and normal) roots with their writers.
    Coords(Vec<(usize, Vec<(usize, ArrowColumnWriter)>)>),
}

/// Encodes one root column's batch into its leaves' writers.
fn encode(
    ctx: &Ctx<'_>,
    root: usize,
    array: &ArrayRef,
    writers: &mut [(usize, ArrowColumnWriter)],
) -> Result<()> {
    let field = ctx.schema.field(root);
    let leaves = compute_leaves(field, array).map_err(|e| ctx.context(root, parquet_error(e)))?;
    if leaves.len() != writers.len() {
        return Err(ctx.context(
            root,
            Error::new(
                ErrorKind::Unsupported,
                format!("{} leaves where the schema has {}", leaves.len(), writers.len()),
            ),
        ));
    }
    for (leaf, (_, w)) in leaves.iter().zip(writers.iter_mut()) {
        w.write(leaf).map_err(|e| ctx.context(root, parquet_error(e)))?;
    }
    Ok(())
}

fn close(writers: Vec<(usize, ArrowColumnWriter)>) -> Result<Vec<(usize, ArrowColumnChunk)>> {
    writers.into_iter().map(|(l, w)| w.close().map(|c| (l, c)).map_err(parquet_error)).collect()
}

impl Task {
    fn run(self, ctx: &Ctx<'_>) -> Result<Vec<(usize, ArrowColumnChunk)>> {
        match self {
            Task::Plain(root, mut writers) => {
                let mut r = ctx.reader(root)?;
                let mut n = 0u64;
                while let Some(b) = next_batch(&mut r).map_err(|e| ctx.context(root, e))? {
                    n += b.num_rows() as u64;
                    encode(ctx, root, b.column(0), &mut writers)?;
                }
                check_rows(ctx, root, n)?;
                close(writers)
            }
            Task::Coords(cols) => run_coords(ctx, cols),
        }
    }
}

/// A column that decoded to fewer or more rows than its row group declares is corrupt.
fn check_rows(ctx: &Ctx<'_>, root: usize, n: u64) -> Result<()> {
    if n == ctx.rows {
        return Ok(());
    }
    Err(ctx.context(
        root,
        Error::new(
            ErrorKind::Parse,
            format!("decoded {n} rows where the row group declares {}", ctx.rows),
        ),
    ))
}

/// Decodes the coordinate (and normal, and time) columns side by side, transforms them and
/// encodes them side by side.
fn run_coords(
    ctx: &Ctx<'_>,
    mut cols: Vec<(usize, Vec<(usize, ArrowColumnWriter)>)>,
) -> Result<Vec<(usize, ArrowColumnChunk)>> {
    let plan = ctx.plan;
    let mut roots: Vec<usize> = cols.iter().map(|(r, _)| *r).collect();
    roots.extend(plan.time);
    let mut readers: Vec<ParquetRecordBatchReader> =
        roots.par_iter().map(|&r| ctx.reader(r)).collect::<Result<_>>()?;
    let mut n = 0u64;
    loop {
        let batches: Vec<Option<RecordBatch>> = readers
            .par_iter_mut()
            .zip(&roots)
            .map(|(r, &root)| next_batch(r).map_err(|e| ctx.context(root, e)))
            .collect::<Result<_>>()?;
        if batches.iter().all(Option::is_none) {
            break;
        }
        let arrays: Vec<ArrayRef> = batches
            .iter()
            .zip(&roots)
            .map(|(b, &root)| match b {
                Some(b) => Ok(Arc::clone(b.column(0))),
                None => Err(ctx.context(
                    root,
                    Error::new(ErrorKind::Parse, "ends before the other coordinate columns"),
                )),
            })
            .collect::<Result<_>>()?;
        let len = arrays[0].len();
        if let Some(k) = arrays.iter().position(|a| a.len() != len) {
            return Err(ctx.context(
                roots[k],
                Error::new(ErrorKind::Parse, "batch lengths differ between coordinate columns"),
            ));
        }
        for (a, &root) in arrays.iter().zip(&roots) {
            check_no_nulls(a.as_ref(), ctx.name(root), ctx.rg, ctx.start + n, ctx.start)?;
        }
        let base = ctx.start + n;
        let times: Option<Vec<f64>> = plan.time.map(|_| to_f64(&arrays[arrays.len() - 1]));
        let mut out: Vec<ArrayRef> = Vec::with_capacity(6);
        for (k, normals) in [(0usize, false), (3, true)] {
            if k >= cols.len() {
                break;
            }
            let tri = [&arrays[k], &arrays[k + 1], &arrays[k + 2]];
            let r = match tri[0].data_type() {
                DataType::Float32 => triple::<f32>(ctx, normals, base, tri, times.as_deref()),
                _ => triple::<f64>(ctx, normals, base, tri, times.as_deref()),
            };
            out.extend(r.map_err(|e| e.context(format!("row group {}", ctx.rg)))?);
        }
        cols.par_iter_mut().zip(&out).try_for_each(|((root, w), a)| encode(ctx, *root, a, w))?;
        n += len as u64;
    }
    check_rows(ctx, roots[0], n)?;
    let mut chunks = Vec::new();
    for (_, w) in cols {
        chunks.extend(close(w)?);
    }
    Ok(chunks)
}

/// A float column's values as f64 (times).
fn to_f64(a: &ArrayRef) -> Vec<f64> {
    match a.data_type() {
        DataType::Float32 => a
            .as_primitive::<arrow_array::types::Float32Type>()
            .values()
            .iter()
            .map(|&v| f64::from(v))
            .collect(),
        _ => a.as_primitive::<arrow_array::types::Float64Type>().values().to_vec(),
    }
}

/// Transforms three columns of type `T` into three new arrays: the values are copied once
/// into buffers the transform works on in place, which then become the arrays (no second
/// copy). With `times`, through the timed seam in f64.
fn triple<T: ArrowReal + Coord>(
    ctx: &Ctx<'_>,
    normals: bool,
    base: u64,
    a: [&ArrayRef; 3],
    times: Option<&[f64]>,
) -> Result<[ArrayRef; 3]> {
    let v = a.map(|a| a.as_primitive::<T::ArrowType>().values());
    let t = ctx.job.t;
    let [mut x, mut y, mut z] = v.map(|v| v.to_vec());
    match times {
        None => apply_checked(t, normals, base, &mut x, &mut y, &mut z)?,
        Some(tv) => {
            let [mut wx, mut wy, mut wz] =
                [&x, &y, &z].map(|v| v.iter().map(|c| c.to_f64()).collect::<Vec<f64>>());
            apply_checked_timed(t, normals, base, tv, &mut wx, &mut wy, &mut wz)?;
            for (dst, src) in [(&mut x, &wx), (&mut y, &wy), (&mut z, &wz)] {
                for (i, (d, s)) in dst.iter_mut().zip(src).enumerate() {
                    *d = T::from_f64(*s);
                    if !d.is_finite() {
                        return Err(Error::new(
                            ErrorKind::OutOfRange,
                            format!(
                                "point {}: transformed value overflows {}",
                                base + i as u64,
                                T::NAME
                            ),
                        ));
                    }
                }
            }
        }
    }
    Ok([x, y, z].map(|v| Arc::new(FloatArray::<T>::new(ScalarBuffer::from(v), None)) as ArrayRef))
}
