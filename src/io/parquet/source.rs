//! Parquet in the neutral model: a reader for conversions, `info` and whole-cloud reads,
//! and a writer named as PDAL's Arrow/Parquet writer names its columns.

use super::pages::checked_reader;
use super::rewrite::open_metadata;
use super::{arrow_error, check_no_nulls, coordinate_columns, guarded, model_name, pdal_name};
use crate::io::model::{Chunk, Column, Field, Kind, Sink, Source};
use crate::io::output;
use crate::io::ply::header::Scalar;
use crate::{Error, ErrorKind, Result};
use arrow_array::cast::AsArray;
use arrow_array::types::*;
use arrow_array::{Array, ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field as ArrowField, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::{ArrowReaderMetadata, ParquetRecordBatchReader};
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How a carried column becomes a model column.
#[derive(Debug, Clone, Copy)]
enum Carry {
    /// A number type the model holds exactly in f64.
    Num(Scalar),
    /// Booleans as 0/1 bytes.
    Bool,
    /// 64-bit integers as decimal text: f64 would round values past 2⁵³.
    Int64Text,
    /// Strings as they are; nulls become empty text.
    Text,
    /// Numbers with nulls (or possibly, when the footer has no statistics): as decimal
    /// text, empty for a null, since the model's numbers have no null.
    NullableText,
}

fn carry_of(t: &DataType) -> Option<Carry> {
    Some(match t {
        DataType::Int8 => Carry::Num(Scalar::I8),
        DataType::UInt8 => Carry::Num(Scalar::U8),
        DataType::Int16 => Carry::Num(Scalar::I16),
        DataType::UInt16 => Carry::Num(Scalar::U16),
        DataType::Int32 => Carry::Num(Scalar::I32),
        DataType::UInt32 => Carry::Num(Scalar::U32),
        DataType::Float32 => Carry::Num(Scalar::F32),
        DataType::Float64 => Carry::Num(Scalar::F64),
        DataType::Boolean => Carry::Bool,
        DataType::Int64 | DataType::UInt64 => Carry::Int64Text,
        DataType::Utf8 | DataType::LargeUtf8 | DataType::Utf8View => Carry::Text,
        _ => return None,
    })
}

/// Reads the x, y, z columns and every column the model can hold.
pub(crate) struct ParquetSource {
    path: PathBuf,
    meta: ArrowReaderMetadata,
    /// Root columns read, in file order: x, y, z and the carried ones.
    roots: Vec<usize>,
    /// Positions of x, y, z among `roots` (the reader returns them in file order).
    pos: [usize; 3],
    carried: Vec<(usize, Carry)>,
    fields: Vec<Field>,
    coord: Scalar,
    dropped: Vec<String>,
    reader: Option<ParquetRecordBatchReader>,
    /// Row-group starts, for errors naming the row group of a row.
    group_starts: Vec<u64>,
    done: u64,
}

impl ParquetSource {
    pub(crate) fn open(path: &Path) -> Result<Self> {
        let meta = open_metadata(path)?;
        let schema = Arc::clone(meta.schema());
        let (xyz, ty) = coordinate_columns(&schema)?;
        let coord = if ty == DataType::Float32 { Scalar::F32 } else { Scalar::F64 };
        let mut carried = Vec::new();
        let mut fields = Vec::new();
        let mut dropped = Vec::new();
        for (i, f) in schema.fields().iter().enumerate() {
            if xyz.contains(&i) {
                continue;
            }
            // Leaves of this root: their statistics say whether it holds nulls.
            let leaves: Vec<usize> = (0..meta.parquet_schema().num_columns())
                .filter(|&l| meta.parquet_schema().get_column_root_idx(l) == i)
                .collect();
            let may_be_null = f.is_nullable()
                && meta.metadata().row_groups().iter().any(|g| {
                    leaves.iter().any(|&l| {
                        g.column(l).statistics().and_then(|s| s.null_count_opt()) != Some(0)
                    })
                });
            let carry = match carry_of(f.data_type()) {
                Some(Carry::Num(_) | Carry::Bool | Carry::Int64Text) if may_be_null => {
                    Some(Carry::NullableText)
                }
                c => c,
            };
            match carry {
                Some(c) => {
                    let kind = match c {
                        Carry::Num(s) => Kind::Num(s),
                        Carry::Bool => Kind::Num(Scalar::U8),
                        Carry::Int64Text | Carry::Text | Carry::NullableText => Kind::Text,
                    };
                    carried.push((i, c));
                    fields.push(Field { name: model_name(f.name()), kind });
                }
                None => dropped.push(format!("dropped column `{}` ({})", f.name(), f.data_type())),
            }
        }
        let mut roots: Vec<usize> = xyz.to_vec();
        roots.extend(carried.iter().map(|(i, _)| *i));
        roots.sort_unstable();
        let rank = |r: usize| roots.iter().position(|&x| x == r).unwrap_or(0);
        let pos = xyz.map(rank);
        let md = meta.metadata();
        let mut group_starts = Vec::with_capacity(md.num_row_groups());
        let mut s = 0u64;
        for g in md.row_groups() {
            group_starts.push(s);
            s += u64::try_from(g.num_rows()).unwrap_or(0);
        }
        Ok(Self {
            path: path.to_path_buf(),
            meta,
            roots,
            pos,
            carried,
            fields,
            coord,
            dropped,
            reader: None,
            group_starts,
            done: 0,
        })
    }

    /// The row group holding file row `row`, and that group's first row.
    fn group_of(&self, row: u64) -> (usize, u64) {
        let g = self.group_starts.partition_point(|&s| s <= row).saturating_sub(1);
        (g, self.group_starts.get(g).copied().unwrap_or(0))
    }

    fn check(&self, a: &dyn Array, root: usize) -> Result<()> {
        let name = self.meta.schema().field(root).name();
        if a.null_count() == 0 {
            return Ok(());
        }
        let nulls = a.logical_nulls();
        let first =
            nulls.as_ref().and_then(|n| (0..a.len()).find(|&i| n.is_null(i))).unwrap_or(0) as u64;
        let (g, start) = self.group_of(self.done + first);
        check_no_nulls(a, name, g, self.done, start)
    }
}

/// `a`'s values as f64 (numbers the model holds exactly).
fn numbers(a: &ArrayRef, out: &mut Vec<f64>) {
    macro_rules! ext {
        ($t:ty) => {
            out.extend(a.as_primitive::<$t>().values().iter().map(|&v| v as f64))
        };
    }
    match a.data_type() {
        DataType::Int8 => ext!(Int8Type),
        DataType::UInt8 => ext!(UInt8Type),
        DataType::Int16 => ext!(Int16Type),
        DataType::UInt16 => ext!(UInt16Type),
        DataType::Int32 => ext!(Int32Type),
        DataType::UInt32 => ext!(UInt32Type),
        DataType::Float32 => ext!(Float32Type),
        DataType::Float64 => out.extend_from_slice(a.as_primitive::<Float64Type>().values()),
        DataType::Boolean => {
            out.extend(a.as_boolean().values().iter().map(|b| if b { 1.0 } else { 0.0 }))
        }
        _ => {}
    }
}

fn texts(a: &ArrayRef, out: &mut Vec<String>) {
    match a.data_type() {
        DataType::Int64 => {
            out.extend(a.as_primitive::<Int64Type>().values().iter().map(|v| v.to_string()))
        }
        DataType::UInt64 => {
            out.extend(a.as_primitive::<UInt64Type>().values().iter().map(|v| v.to_string()))
        }
        DataType::Utf8 => {
            out.extend(a.as_string::<i32>().iter().map(|s| s.unwrap_or("").to_string()))
        }
        DataType::LargeUtf8 => {
            out.extend(a.as_string::<i64>().iter().map(|s| s.unwrap_or("").to_string()))
        }
        DataType::Utf8View => {
            out.extend(a.as_string_view().iter().map(|s| s.unwrap_or("").to_string()))
        }
        _ => {}
    }
}

/// Numbers as decimal text (the shortest that reads back), empty for a null.
fn nullable_texts(a: &ArrayRef, out: &mut Vec<String>) {
    let mut vals = Vec::with_capacity(a.len());
    let mut strs = Vec::new();
    match a.data_type() {
        DataType::Int64 | DataType::UInt64 => texts(a, &mut strs),
        _ => numbers(a, &mut vals),
    }
    for i in 0..a.len() {
        out.push(if a.is_null(i) {
            String::new()
        } else if strs.is_empty() {
            vals[i].to_string()
        } else {
            std::mem::take(&mut strs[i])
        });
    }
}

impl Source for ParquetSource {
    fn fields(&self) -> &[Field] {
        &self.fields
    }

    fn coord_type(&self) -> Scalar {
        self.coord
    }

    fn count(&self) -> Option<u64> {
        u64::try_from(self.meta.metadata().file_metadata().num_rows()).ok()
    }

    fn next_chunk(&mut self, max: usize, c: &mut Chunk) -> Result<usize> {
        c.clear();
        if self.reader.is_none() {
            let roots = self.roots.iter().copied();
            self.reader = Some(guarded("opening the columns", || {
                checked_reader(&self.path, &self.meta, roots, None, max)
            })?);
        }
        let Some(reader) = self.reader.as_mut() else { return Ok(0) };
        let Some(b) = guarded("decoding", || reader.next().transpose().map_err(arrow_error))?
        else {
            return Ok(0);
        };
        let n = b.num_rows();
        for (k, v) in [&mut c.x, &mut c.y, &mut c.z].into_iter().enumerate() {
            let root = self.roots[self.pos[k]];
            let a = b.column(self.pos[k]);
            self.check(a.as_ref(), root)?;
            numbers(a, v);
        }
        for ((root, carry), col) in self.carried.iter().zip(c.cols.iter_mut()) {
            let k = self.roots.iter().position(|r| r == root).unwrap_or(0);
            let a = b.column(k);
            match (carry, col) {
                (Carry::Num(_) | Carry::Bool, Column::Num(v)) => {
                    self.check(a.as_ref(), *root)?;
                    numbers(a, v)
                }
                (Carry::Int64Text, Column::Text(v)) => {
                    self.check(a.as_ref(), *root)?;
                    texts(a, v)
                }
                (Carry::Text, Column::Text(v)) => texts(a, v),
                (Carry::NullableText, Column::Text(v)) => nullable_texts(a, v),
                _ => {}
            }
        }
        if [&c.x, &c.y, &c.z].iter().any(|v| v.len() != n) {
            return Err(Error::new(
                ErrorKind::Parse,
                "coordinate columns decoded to different lengths",
            ));
        }
        self.done += n as u64;
        Ok(n)
    }

    fn not_carried(&self) -> Vec<String> {
        self.dropped.clone()
    }

    fn describe(&self) -> String {
        let md = self.meta.metadata();
        let fm = md.file_metadata();
        let codecs: Vec<String> = md
            .row_groups()
            .first()
            .map(|g| {
                let mut v: Vec<String> =
                    g.columns().iter().map(|c| c.compression().to_string()).collect();
                v.sort();
                v.dedup();
                v
            })
            .unwrap_or_default();
        format!(
            "Parquet (format version {}), {} row group{}{}{}",
            fm.version(),
            md.num_row_groups(),
            if md.num_row_groups() == 1 { "" } else { "s" },
            if codecs.is_empty() { String::new() } else { format!(", {}", codecs.join("/")) },
            fm.created_by().map(|c| format!(", created by {c}")).unwrap_or_default()
        )
    }

    fn properties(&self) -> Vec<(String, String)> {
        self.meta
            .schema()
            .fields()
            .iter()
            .map(|f| (f.name().clone(), f.data_type().to_string()))
            .collect()
    }
}

/// The Arrow type a model column is written as.
fn arrow_type(kind: Kind) -> DataType {
    match kind {
        Kind::Num(s) => match s {
            Scalar::I8 => DataType::Int8,
            Scalar::U8 => DataType::UInt8,
            Scalar::I16 => DataType::Int16,
            Scalar::U16 => DataType::UInt16,
            Scalar::I32 => DataType::Int32,
            Scalar::U32 => DataType::UInt32,
            Scalar::F32 => DataType::Float32,
            Scalar::F64 => DataType::Float64,
        },
        Kind::Text => DataType::Utf8,
    }
}

/// Writes the model as Parquet: `X`, `Y`, `Z` and the other columns under PDAL's names
/// (`Intensity`, `GpsTime`, …) in the type the source stored them in, Snappy-compressed as
/// PDAL's writer does, one row group per million rows (the `parquet` crate's default).
pub(crate) struct ParquetSink {
    w: ArrowWriter<BufWriter<File>>,
    schema: SchemaRef,
    temp: PathBuf,
    coord: Scalar,
    kinds: Vec<Kind>,
    names: Vec<String>,
    written: u64,
}

impl ParquetSink {
    pub(crate) fn new(file: File, temp: &Path, fields: &[Field], coord: Scalar) -> Result<Self> {
        let coord = if coord == Scalar::F32 { Scalar::F32 } else { Scalar::F64 };
        let ct = arrow_type(Kind::Num(coord));
        let mut af = vec![
            ArrowField::new("X", ct.clone(), false),
            ArrowField::new("Y", ct.clone(), false),
            ArrowField::new("Z", ct, false),
        ];
        let mut names = Vec::new();
        for f in fields {
            let name = pdal_name(&f.name);
            if af.iter().any(|g| g.name() == &name) {
                return Err(Error::new(
                    ErrorKind::Unsupported,
                    format!("Parquet output: two columns would be named `{name}`"),
                ));
            }
            af.push(ArrowField::new(&name, arrow_type(f.kind), false));
            names.push(name);
        }
        let schema = Arc::new(Schema::new(af));
        let props = WriterProperties::builder().set_compression(Compression::SNAPPY).build();
        let w = ArrowWriter::try_new(output::buffered(file), Arc::clone(&schema), Some(props))
            .map_err(|e| Error::new(ErrorKind::Io, format!("starting the Parquet writer: {e}")))?;
        Ok(Self {
            w,
            schema,
            temp: temp.to_path_buf(),
            coord,
            kinds: fields.iter().map(|f| f.kind).collect(),
            names,
            written: 0,
        })
    }
}

/// `v` as an array of `kind`, every value checked to fit the type exactly.
fn column_array(v: &Column, kind: Kind, name: &str, base: u64, lines: &[u64]) -> Result<ArrayRef> {
    let bad = |i: usize, what: String| {
        let at = lines.get(i).map(|l| format!("line {l}: ")).unwrap_or_default();
        Error::new(
            ErrorKind::OutOfRange,
            format!("{at}point {}: column `{name}` value {what}", base + i as u64),
        )
        .at_index(i)
    };
    macro_rules! ints {
        ($t:ty, $arr:ty, $vals:expr) => {{
            let mut out = Vec::with_capacity($vals.len());
            for (i, &x) in $vals.iter().enumerate() {
                let y = x as $t;
                if y as f64 != x {
                    return Err(bad(i, format!("{x} does not fit {}", stringify!($t))));
                }
                out.push(y);
            }
            Arc::new(<$arr>::from(out)) as ArrayRef
        }};
    }
    Ok(match (v, kind) {
        (Column::Num(v), Kind::Num(s)) => match s {
            Scalar::I8 => ints!(i8, arrow_array::Int8Array, v),
            Scalar::U8 => ints!(u8, arrow_array::UInt8Array, v),
            Scalar::I16 => ints!(i16, arrow_array::Int16Array, v),
            Scalar::U16 => ints!(u16, arrow_array::UInt16Array, v),
            Scalar::I32 => ints!(i32, arrow_array::Int32Array, v),
            Scalar::U32 => ints!(u32, arrow_array::UInt32Array, v),
            Scalar::F32 => {
                Arc::new(arrow_array::Float32Array::from_iter_values(v.iter().map(|&x| x as f32)))
            }
            Scalar::F64 => Arc::new(arrow_array::Float64Array::from(v.clone())),
        },
        (Column::Text(t), _) => Arc::new(arrow_array::StringArray::from_iter_values(t.iter())),
        (Column::Num(v), Kind::Text) => {
            Arc::new(arrow_array::StringArray::from_iter_values(v.iter().map(|x| x.to_string())))
        }
    })
}

impl Sink for ParquetSink {
    fn write(&mut self, c: &Chunk) -> Result<()> {
        let mut cols: Vec<ArrayRef> = Vec::with_capacity(3 + self.kinds.len());
        for v in [&c.x, &c.y, &c.z] {
            cols.push(match self.coord {
                Scalar::F32 => {
                    let a =
                        arrow_array::Float32Array::from_iter_values(v.iter().map(|&x| x as f32));
                    if let Some(i) = a.values().iter().position(|x| !x.is_finite()) {
                        return Err(Error::new(
                            ErrorKind::OutOfRange,
                            format!(
                                "point {}: coordinate overflows float",
                                self.written + i as u64
                            ),
                        ));
                    }
                    Arc::new(a)
                }
                _ => Arc::new(arrow_array::Float64Array::from(v.clone())),
            });
        }
        for ((col, &kind), name) in c.cols.iter().zip(&self.kinds).zip(&self.names) {
            cols.push(column_array(col, kind, name, self.written, &c.lines)?);
        }
        let b = RecordBatch::try_new(Arc::clone(&self.schema), cols).map_err(|e| {
            Error::new(ErrorKind::InvalidArgument, format!("building a batch: {e}"))
        })?;
        self.w.write(&b).map_err(|e| {
            Error::new(ErrorKind::Io, format!("writing {}: {e}", self.temp.display()))
        })?;
        self.written += c.len() as u64;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<()> {
        let temp = self.temp.clone();
        let w = self
            .w
            .into_inner()
            .map_err(|e| Error::new(ErrorKind::Io, format!("writing {}: {e}", temp.display())))?;
        output::finish(w, &temp)
    }
}
