//! LAS and LAZ through the `las` crate.
//!
//! A LAS → LAS/LAZ rewrite patches the three scaled-integer coordinates of each raw point
//! record and copies every other byte (all point fields, extra bytes) unchanged; the header
//! keeps version, point format and VLRs, with new offsets so the transformed cloud fits the
//! 32-bit integer range at the original scale.

mod header;
mod layers;
mod raw;

use super::job::Job;
use super::model::{Chunk, Column, Field, Kind, Sink, Source, Stats};
use super::output;
use super::ply::header::Scalar;

use crate::{Error, ErrorKind, Result};
use las::{Builder, Reader, Transform, Vector, Writer};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

fn las_err(what: &str, e: las::Error) -> Error {
    Error::new(ErrorKind::Parse, format!("{what}: {e}"))
}

thread_local! {
    /// Set while this thread runs a decoder call under [`guarded`].
    static IN_GUARD: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f`, turning a panic into `Err`. The LAZ decoder asserts on some corrupt inputs
/// instead of returning an error; such a panic is caught here and reported as a parse
/// error, and a panic hook installed on first use keeps it from also printing a crash
/// message (panics anywhere else still go to the previous hook).
fn guarded<R>(f: impl FnOnce() -> R) -> std::thread::Result<R> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !IN_GUARD.with(std::cell::Cell::get) {
                previous(info);
            }
        }));
    });
    IN_GUARD.with(|g| g.set(true));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    IN_GUARD.with(|g| g.set(false));
    r
}

/// Reads up to `n` points, corrupt compressed data being a parse error naming the point.
fn read_points(reader: &mut Reader, n: u64, first: u64) -> Result<las::PointData> {
    guarded(|| reader.read_points(n))
        .map_err(|_| {
            let last = first + n.max(1) - 1;
            Error::new(
                ErrorKind::Parse,
                format!("points {first}–{last}: corrupt compressed point data"),
            )
        })?
        .map_err(|e| las_err(&format!("point {first}"), e))
}

fn open(path: &Path) -> Result<Reader> {
    header::validate(path)?;
    guarded(|| Reader::from_path(path))
        .map_err(|_| Error::new(ErrorKind::Parse, "malformed LAS/LAZ header"))?
        .map_err(|e| las_err("not a readable LAS/LAZ file", e))
}

/// The transformed extent of a box: the bounding box of its eight transformed corners.
fn transformed_box(m: &[f64; 12], lo: [f64; 3], hi: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let (mut a, mut b) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for corner in 0..8 {
        let p = [0, 1, 2].map(|k| if corner >> k & 1 == 0 { lo[k] } else { hi[k] });
        for r in 0..3 {
            let v = m[4 * r] * p[0] + m[4 * r + 1] * p[1] + m[4 * r + 2] * p[2] + m[4 * r + 3];
            a[r] = a[r].min(v);
            b[r] = b[r].max(v);
        }
    }
    (a, b)
}

/// An offset for `[lo, hi]` at `scale`: the middle, on the scale grid, so the whole range is
/// within ±2³¹ steps. Errors when the range itself is too wide for 32-bit integers.
fn offset_for(axis: char, lo: f64, hi: f64, scale: f64) -> Result<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Ok(0.0);
    }
    let mid = ((lo + hi) / 2.0 / scale).round() * scale;
    let steps = ((hi - lo) / 2.0 / scale).ceil();
    if steps >= f64::from(i32::MAX) - 1.0 {
        return Err(Error::new(
            ErrorKind::OutOfRange,
            format!(
                "transformed {axis} range [{lo}, {hi}] needs more than 32 bits at the file's scale \
                 {scale}; LAS cannot hold it"
            ),
        ));
    }
    Ok(mid)
}

/// Owns a `las::Writer`, whose `Drop` panics when closing fails (e.g. when the header
/// statistics of a corrupt input cannot be encoded). On an error path the writer is closed
/// here; if that fails it is dropped under [`guarded`], so its `Drop` panic is caught (and
/// not printed) while unwinding still frees its fields: nothing leaks, nothing aborts.
struct Guard(Option<Writer<BufWriter<File>>>);

impl Guard {
    fn get(&mut self) -> &mut Writer<BufWriter<File>> {
        // Only `finish` empties the guard, and it consumes it.
        self.0.as_mut().unwrap_or_else(|| unreachable!())
    }

    fn finish(mut self) -> Result<()> {
        let Some(mut w) = self.0.take() else { return Ok(()) };
        if let Err(e) = w.close() {
            drop_quietly(w);
            return Err(werr(e));
        }
        let mut inner = w.into_inner().map_err(werr)?;
        inner.seek(std::io::SeekFrom::End(0)).map_err(|e| Error::io("writing LAS", e))?;
        inner.flush().map_err(|e| Error::io("writing LAS", e))
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(mut w) = self.0.take()
            && w.close().is_err()
        {
            drop_quietly(w);
        }
    }
}

/// Drops a writer whose close failed: its `Drop` retries the close and panics; the panic is
/// caught, and the unwinding drops (frees) the writer's buffer and file handle.
fn drop_quietly(w: Writer<BufWriter<File>>) {
    let _ = guarded(move || drop(w));
}

fn werr(e: impl std::fmt::Display) -> Error {
    Error::new(ErrorKind::Io, format!("writing LAS: {e}"))
}

/// Rewrites a LAS/LAZ file; returns the point count and any warning.
///
/// The output offsets come from the input's header bounds, transformed. When those bounds
/// turn out not to contain the points (some writers leave them stale), the points
/// themselves are measured in a second read and the output is written again.
pub(crate) fn transform(
    job: &Job<'_>,
    mut file: File,
    compress: bool,
) -> Result<(u64, Vec<String>)> {
    if let Some(name) = job.t.time_field() {
        return transform_timed(job, file, compress, name);
    }
    let input = raw::Input::open(job)?;
    let mut warnings = copc_warning(&input);
    let copy = file.try_clone().map_err(|e| Error::io("duplicating the output handle", e))?;
    match raw::rewrite(job, input, copy, compress, None) {
        Err(e) if e.message().contains(NO_FIT) => {
            let reopen = || raw::Input::open(job);
            let bounds = raw::measure(job, reopen()?)?;
            file.set_len(0).map_err(|e| Error::io("truncating the output", e))?;
            file.seek(std::io::SeekFrom::Start(0))
                .map_err(|e| Error::io("rewinding the output", e))?;
            let n = raw::rewrite(job, reopen()?, file, compress, Some(bounds))?;
            warnings.push(stale_warning(&e));
            Ok((n, warnings))
        }
        r => r.map(|n| (n, warnings)),
    }
}

/// The warning for a COPC input: the output is a plain LAZ (or LAS) 1.4 file.
fn copc_warning(input: &raw::Input) -> Vec<String> {
    if input.is_copc() {
        vec![
            "COPC octree records (the copc info VLR and hierarchy EVLR) not carried: the \
              moved points no longer fit the input's octree, so the output is plain LAS/LAZ \
              1.4; re-tile it (PDAL's writers.copc, untwine) to make COPC again"
                .into(),
        ]
    } else {
        Vec::new()
    }
}

/// [`transform`] for a timed transform (deskew): the times are the records' gps_time. Where
/// the points go depends on each one's time, so the header bounds predict nothing: the
/// points are measured in a read-only pass first (which also finds any bad time before
/// anything is written), then rewritten on offsets from the exact bounds.
fn transform_timed(
    job: &Job<'_>,
    file: File,
    compress: bool,
    name: &str,
) -> Result<(u64, Vec<String>)> {
    if !name.eq_ignore_ascii_case("gps_time") {
        let src = LasSource::open(job.input)?;
        let names: Vec<&str> = src.fields().iter().map(|f| f.name.as_str()).collect();
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!(
                "no point field `{name}` to take times from; LAS points have x, y, z, {} \
                 (their time is gps_time)",
                names.join(", ")
            ),
        ));
    }
    let open = || raw::Input::open(job);
    let bounds = raw::measure(job, open()?)?;
    let input = open()?;
    let warnings = copc_warning(&input);
    let n = raw::rewrite(job, input, file, compress, Some(bounds))?;
    Ok((n, warnings))
}

fn stale_warning(e: &Error) -> String {
    format!("the header bounds do not contain the points ({e}); offsets computed from the points")
}

const NO_FIT: &str = "does not fit a 32-bit integer";

/// The LAS point fields carried to other formats, by name and type.
const FIELDS: &[(&str, Scalar)] = &[
    ("intensity", Scalar::U16),
    ("return_number", Scalar::U8),
    ("number_of_returns", Scalar::U8),
    ("classification", Scalar::U8),
    ("scan_angle", Scalar::F32),
    ("user_data", Scalar::U8),
    ("point_source_id", Scalar::U16),
    ("gps_time", Scalar::F64),
    ("red", Scalar::U16),
    ("green", Scalar::U16),
    ("blue", Scalar::U16),
    ("nir", Scalar::U16),
];

/// Where a [`LasSource`] gets its points.
enum LasPoints {
    /// The `las` crate's reader.
    Reader(Reader),
    /// The record path's reader and a buffer, for LAZ without a chunk table (the `las`
    /// crate's decoder needs the table).
    Records(Box<raw::Records>, Vec<u8>),
}

/// LAS in the neutral model.
pub(crate) struct LasSource {
    points: LasPoints,
    header: las::Header,
    fields: Vec<Field>,
    total: u64,
    done: u64,
    detail: String,
    extra_bytes: u16,
}

impl LasSource {
    pub(crate) fn open(path: &Path) -> Result<Self> {
        let (points, header) = match raw::Records::needed(path)? {
            None => {
                let reader = open(path)?;
                let h = reader.header().clone();
                (LasPoints::Reader(reader), h)
            }
            Some(input) => {
                let f = File::open(path).map_err(|e| Error::io("opening", e))?;
                let h = guarded(|| las::Header::new(std::io::BufReader::new(f)))
                    .map_err(|_| Error::new(ErrorKind::Parse, "malformed LAS/LAZ header"))?
                    .map_err(|e| las_err("not a readable LAS/LAZ header", e))?;
                (LasPoints::Records(Box::new(raw::Records::new(path, input)), Vec::new()), h)
            }
        };
        let h = &header;
        let f = h.point_format();
        let fields = FIELDS
            .iter()
            .filter(|(n, _)| match *n {
                "gps_time" => f.has_gps_time,
                "red" | "green" | "blue" => f.has_color,
                "nir" => f.has_nir,
                _ => true,
            })
            .map(|(n, t)| Field { name: (*n).into(), kind: Kind::Num(*t) })
            .collect();
        let detail = format!(
            "{} {}, point format {}{}",
            if f.is_compressed { "LAZ" } else { "LAS" },
            h.version(),
            f.to_u8().map(|v| v.to_string()).unwrap_or_else(|_| "?".into()),
            if f.extra_bytes > 0 {
                format!(" + {} extra bytes", f.extra_bytes)
            } else {
                String::new()
            }
        );
        Ok(Self {
            total: h.number_of_points(),
            extra_bytes: f.extra_bytes,
            points,
            header,
            fields,
            done: 0,
            detail,
        })
    }
}

impl Source for LasSource {
    fn fields(&self) -> &[Field] {
        &self.fields
    }
    fn coord_type(&self) -> Scalar {
        Scalar::F64
    }
    fn count(&self) -> Option<u64> {
        Some(self.total)
    }
    fn next_chunk(&mut self, max: usize, c: &mut Chunk) -> Result<usize> {
        c.clear();
        let want = (self.total - self.done).min(max as u64);
        if want == 0 {
            return Ok(0);
        }
        let pd = match &mut self.points {
            LasPoints::Reader(r) => read_points(r, want, self.done)?,
            LasPoints::Records(r, buf) => {
                r.next(want, buf)?;
                let b = std::mem::take(buf);
                las::PointDataBuilder::new()
                    .for_header(&self.header)
                    .build_from_bytes(b)
                    .map_err(|e| las_err(&format!("point {}", self.done), e))?
            }
        };
        if pd.is_empty() {
            return Err(Error::new(
                ErrorKind::Parse,
                format!("file ends after {} points; the header declares {}", self.done, self.total),
            ));
        }
        for (i, p) in pd.points().enumerate() {
            let p = p.map_err(|e| las_err(&format!("point {}", self.done + i as u64), e))?;
            c.x.push(p.x);
            c.y.push(p.y);
            c.z.push(p.z);
            for (f, col) in self.fields.iter().zip(c.cols.iter_mut()) {
                let Column::Num(v) = col else { continue };
                let color = p.color.unwrap_or_default();
                v.push(match f.name.as_str() {
                    "intensity" => p.intensity.into(),
                    "return_number" => p.return_number.into(),
                    "number_of_returns" => p.number_of_returns.into(),
                    "classification" => u8::from(p.classification).into(),
                    "scan_angle" => p.scan_angle.into(),
                    "user_data" => p.user_data.into(),
                    "point_source_id" => p.point_source_id.into(),
                    "gps_time" => p.gps_time.unwrap_or(0.0),
                    "red" => color.red.into(),
                    "green" => color.green.into(),
                    "blue" => color.blue.into(),
                    _ => p.nir.unwrap_or(0).into(),
                });
            }
        }
        self.done += pd.len() as u64;
        Ok(pd.len())
    }
    fn not_carried(&self) -> Vec<String> {
        let mut w = vec![
            "dropped LAS flags (scan direction, edge of flight line, synthetic/key-point/withheld/overlap)"
                .to_string(),
        ];
        if self.extra_bytes > 0 {
            w.push(format!("dropped {} extra bytes per point", self.extra_bytes));
        }
        if !self.header.vlrs().is_empty() || !self.header.evlrs().is_empty() {
            w.push("dropped VLRs (coordinate system and other metadata)".into());
        }
        w
    }
    fn describe(&self) -> String {
        self.detail.clone()
    }
    fn properties(&self) -> Vec<(String, String)> {
        let mut p: Vec<(String, String)> = ["x", "y", "z"]
            .iter()
            .zip([
                self.header.transforms().x,
                self.header.transforms().y,
                self.header.transforms().z,
            ])
            .map(|(n, t)| (n.to_string(), format!("i32 × {} + {}", t.scale, t.offset)))
            .collect();
        p.extend(self.fields.iter().map(|f| {
            let Kind::Num(t) = f.kind else { unreachable!("LAS fields are numeric") };
            (f.name.clone(), t.name().to_string())
        }));
        if self.extra_bytes > 0 {
            p.push(("extra_bytes".into(), format!("{} bytes", self.extra_bytes)));
        }
        p
    }
}

/// Writes points from the neutral model as LAS 1.2 (formats 0–3) or LAZ.
pub(crate) struct LasSink {
    writer: Guard,
    /// For each LAS field, the source column it comes from.
    map: Vec<(usize, usize)>,
    names: Vec<String>,
    done: u64,
}

impl LasSink {
    pub(crate) fn new(
        file: File,
        compress: bool,
        fields: &[Field],
        stats: Stats,
        coord: Scalar,
        warnings: &mut Vec<String>,
    ) -> Result<Self> {
        let find = |n: &str| fields.iter().position(|f| f.name.eq_ignore_ascii_case(n));
        let mut map = Vec::new();
        for (k, (n, _)) in FIELDS.iter().enumerate() {
            if let Some(i) = find(n) {
                map.push((k, i));
            }
        }
        let has = |n: &str| map.iter().any(|&(k, _)| FIELDS[k].0 == n);
        let color = has("red") && has("green") && has("blue");
        let gps = has("gps_time");
        for f in fields {
            let known = FIELDS.iter().any(|(n, _)| f.name.eq_ignore_ascii_case(n));
            let colour = ["red", "green", "blue"].iter().any(|n| f.name.eq_ignore_ascii_case(n));
            if !known || f.name.eq_ignore_ascii_case("nir") || (colour && !color) {
                warnings.push(format!("dropped `{}`: LAS has no such point field", f.name));
            }
        }
        map.retain(|&(k, _)| {
            FIELDS[k].0 != "nir" && (color || !["red", "green", "blue"].contains(&FIELDS[k].0))
        });
        let fmt = match (gps, color) {
            (false, false) => 0,
            (true, false) => 1,
            (false, true) => 2,
            (true, true) => 3,
        };
        let mut b = Builder::from((1, 2));
        b.point_format = las::point::Format::new(fmt).map_err(werr)?;
        b.point_format.is_compressed = compress;
        b.generating_software = "rotbatch".into();
        // The finest power-of-ten grid on which the whole extent fits in 32-bit integers.
        let half = (0..3)
            .map(|k| (stats.max[k] - stats.min[k]) / 2.0)
            .filter(|h| h.is_finite())
            .fold(0.0f64, f64::max);
        let scale = 10f64.powf((half.max(1e-9) / 1e9).log10().ceil()).max(1e-9);
        let t = |k: usize, axis| -> Result<Transform> {
            Ok(Transform { scale, offset: offset_for(axis, stats.min[k], stats.max[k], scale)? })
        };
        b.transforms = Vector { x: t(0, 'x')?, y: t(1, 'y')?, z: t(2, 'z')? };
        warnings.push(format!(
            "LAS stores coordinates as 32-bit integers: {} values quantized to steps of {scale}",
            coord.name()
        ));
        let header = b.into_header().map_err(werr)?;
        let writer = Guard(Some(Writer::new(output::buffered(file), header).map_err(werr)?));
        Ok(Self { writer, map, names: fields.iter().map(|f| f.name.clone()).collect(), done: 0 })
    }
}

fn int_field<T: TryFrom<i64>>(v: f64, name: &str, i: u64) -> Result<T> {
    let bad = || {
        Error::new(
            ErrorKind::OutOfRange,
            format!(
                "point {i}: `{name}` = {v} does not fit the LAS field ({})",
                std::any::type_name::<T>()
            ),
        )
    };
    if v.fract() != 0.0 || !v.is_finite() {
        return Err(bad());
    }
    T::try_from(v as i64).map_err(|_| bad())
}

impl Sink for LasSink {
    fn write(&mut self, c: &Chunk) -> Result<()> {
        for i in 0..c.len() {
            let idx = self.done + i as u64;
            let mut p = las::Point { x: c.x[i], y: c.y[i], z: c.z[i], ..Default::default() };
            let fmt = *self.writer.get().header().point_format();
            if fmt.has_gps_time {
                p.gps_time = Some(0.0);
            }
            let mut color = las::Color::default();
            for &(k, col) in &self.map {
                let name = &self.names[col];
                let v = match &c.cols[col] {
                    Column::Num(v) => v[i],
                    Column::Text(t) => t[i].trim().parse::<f64>().map_err(|_| {
                        Error::new(
                            ErrorKind::Parse,
                            format!("point {idx}: `{name}` value {:?} is not a number", t[i]),
                        )
                    })?,
                };
                match FIELDS[k].0 {
                    "intensity" => p.intensity = int_field(v, name, idx)?,
                    "return_number" => p.return_number = int_field(v, name, idx)?,
                    "number_of_returns" => p.number_of_returns = int_field(v, name, idx)?,
                    "classification" => {
                        p.classification = las::point::Classification::new(int_field(v, name, idx)?)
                            .map_err(|e| {
                                Error::new(ErrorKind::OutOfRange, format!("point {idx}: {e}"))
                            })?
                    }
                    "scan_angle" => p.scan_angle = v as f32,
                    "user_data" => p.user_data = int_field(v, name, idx)?,
                    "point_source_id" => p.point_source_id = int_field(v, name, idx)?,
                    "gps_time" => p.gps_time = Some(v),
                    "red" => color.red = int_field(v, name, idx)?,
                    "green" => color.green = int_field(v, name, idx)?,
                    _ => color.blue = int_field(v, name, idx)?,
                }
            }
            if fmt.has_color {
                p.color = Some(color);
            }
            self.writer.get().write_point(p).map_err(|e| {
                Error::new(
                    ErrorKind::OutOfRange,
                    format!("point {idx}: cannot be written as LAS: {e}"),
                )
            })?;
        }
        self.done += c.len() as u64;
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<()> {
        self.writer.finish()
    }
}
