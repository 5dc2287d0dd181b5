//! The LAS/LAZ record-buffer path: X Y Z are decoded, transformed and encoded in place
//! inside the raw point records (i32 at bytes 0, 4, 8 in every point format), every other
//! byte is left as it was, and the header, VLRs and EVLRs are copied with only the offsets,
//! bounds and pointers patched.
//!
//! LAS → LAS is a positional pass (`Job::rewrite_fixed`): every worker reads, transforms
//! and writes parts of its own in place. Everything else is the ordered pass
//! ([`Ordered`]): LAZ is split along its own chunk table, each compressed chunk read,
//! decompressed, transformed and recompressed by one rayon worker, so the codec's cost
//! scales with the threads, and a writer thread puts the chunks in file order. Either way
//! the file is touched once and at most a few chunks per worker are in memory; the output
//! is chunked with a chunk table (the input's chunking when it is LAZ) so other readers can
//! parallelize too.

use super::header::{self, ChunkTableAt, Layout, VLR_HEADER, Vlr, read_at};
use super::{NO_FIT, guarded, offset_for, transformed_box};
use crate::io::job::{FixedRecords, Job, POSITIONAL, read_exact_at};
use crate::io::transform::{
    apply_checked, apply_checked_timed, apply_timed_finite_input, renumber,
};
use crate::{Error, ErrorKind, Result};
use laz::LazVlr;
use laz::laszip::{ChunkTable, ChunkTableEntry};
use rayon::prelude::*;
use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};

/// Where gps_time (f64 LE) sits in a point record of `format`, or `None` for the formats
/// without it (0 and 2).
fn time_offset(format: u8) -> Option<usize> {
    match format {
        1 | 3 | 4 | 5 => Some(20),
        6..=10 => Some(22),
        _ => None,
    }
}

/// For a timed transform, the gps_time offset of the input's point format; an error when
/// the format has no times. `None` for untimed transforms.
fn time_at(job: &Job<'_>, format: u8) -> Result<Option<usize>> {
    if job.t.time_field().is_none() {
        return Ok(None);
    }
    time_offset(format).map(Some).ok_or_else(|| {
        Error::new(
            ErrorKind::Unsupported,
            format!(
                "LAS point format {format} has no gps_time, so points have no time to deskew by \
                 (point formats 1 and 3–10 have one)"
            ),
        )
    })
}

/// Decodes the gps_time of every record into `t`.
fn decode_times(rec: &[u8], rl: usize, at: usize, t: &mut Vec<f64>) {
    t.clear();
    t.extend(rec.chunks_exact(rl).map(|r| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&r[at..at + 8]);
        f64::from_le_bytes(b)
    }));
}

/// Points per chunk of LAZ written from uncompressed input (laszip's default).
const LAZ_CHUNK: u64 = 50_000;

/// Scale and offset of one axis.
#[derive(Debug, Clone, Copy)]
struct Axis {
    scale: f64,
    offset: f64,
}

/// Transformed bounds of the quantized output coordinates.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    min: [f64; 3],
    max: [f64; 3],
}

impl Bounds {
    fn empty() -> Self {
        Self { min: [f64::INFINITY; 3], max: [f64::NEG_INFINITY; 3] }
    }
    fn merge(&mut self, o: &Bounds) {
        for k in 0..3 {
            self.min[k] = self.min[k].min(o.min[k]);
            self.max[k] = self.max[k].max(o.max[k]);
        }
    }
}

/// Where the input's points come from.
enum Points {
    /// Uncompressed records.
    Las,
    /// LAZ chunks: (byte offset, entry) for each, with the VLR that decodes them.
    Laz { vlr: LazVlr, chunks: Vec<(u64, ChunkTableEntry)> },
    /// LAZ without a chunk table, in fixed-size chunks of sequential (point format 0–5)
    /// items: a chunk does not state its length, so only one decoder walking the stream from
    /// the first chunk finds where the next begins. The records are decoded in order on the
    /// reader thread; transforming and compressing still run on the workers.
    LazStream { vlr: LazVlr },
}

/// A source the `laz` decoder cannot seek: told so, it skips the chunk-table offset and
/// decodes the chunks in order (laz 0.13, `LasZipDecompressor::selective`; on a seekable
/// file with no table it reads the last 8 bytes, finds no table and then fails at the end of
/// the file).
struct NoSeek<R>(R);

impl<R: Read> Read for NoSeek<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.0.read(buf)
    }
}

impl<R> Seek for NoSeek<R> {
    fn seek(&mut self, _: SeekFrom) -> std::io::Result<u64> {
        Err(std::io::Error::new(std::io::ErrorKind::Unsupported, "sequential LAZ stream"))
    }
}

type StreamDecoder = laz::LasZipDecompressor<'static, NoSeek<std::io::BufReader<File>>>;

/// The sequential decoder of a [`Points::LazStream`] input, at its first point.
fn stream_decoder(path: &std::path::Path, l: &Layout, vlr: &LazVlr) -> Result<StreamDecoder> {
    let mut f = File::open(path).map_err(|e| Error::io("opening", e))?;
    f.seek(SeekFrom::Start(l.offset_to_points)).map_err(|e| Error::io("seeking", e))?;
    // The point data only: a decoder reading past it meets the end of the stream.
    let f = std::io::BufReader::with_capacity(1 << 20, f);
    let src = NoSeek(f);
    let bad = |e: String| Error::new(ErrorKind::Parse, format!("LAZ stream: {e}"));
    guarded(|| laz::LasZipDecompressor::new(src, vlr.clone()))
        .map_err(|_| bad("corrupt start of the point data".into()))?
        .map_err(|e| bad(e.to_string()))
}

/// Decodes the next `n` records (points `first..first + n`) of a stream into `b`.
fn stream_into(
    dec: &mut StreamDecoder,
    n: u64,
    rl: u64,
    first: u64,
    b: &mut Vec<u8>,
) -> Result<()> {
    b.clear();
    b.resize((n * rl) as usize, 0);
    let corrupt = || {
        Error::new(
            ErrorKind::Parse,
            format!("points {first}–{}: corrupt compressed point data", first + n.max(1) - 1),
        )
    };
    guarded(|| laz::LazDecompressor::decompress_many(dec, b))
        .map_err(|_| corrupt())?
        .map_err(|e| corrupt().context(format_args!("{e}")))
}

/// The input as read by the record-buffer path.
pub(crate) struct Input {
    layout: Layout,
    file: File,
    points: Points,
}

impl Input {
    /// Whether the input is a COPC file (its octree records are not carried: see
    /// [`Vlr::is_copc`]).
    pub(crate) fn is_copc(&self) -> bool {
        self.layout.vlrs.iter().chain(&self.layout.evlrs).any(Vlr::is_copc)
    }

    /// Opens the input. A LAZ file without a chunk table is walked chunk by chunk when its
    /// chunks state their lengths (layered items, point formats 6–10), else decoded as one
    /// stream ([`Points::LazStream`]); variable-size chunks of sequential items cannot be
    /// read without the table, which alone holds their point counts.
    pub(crate) fn open(job: &Job<'_>) -> Result<Self> {
        Self::open_path(job.input)
    }

    /// [`Self::open`] by path.
    pub(crate) fn open_path(path: &std::path::Path) -> Result<Self> {
        let (layout, mut file) = Layout::open(path)?;
        let points = if layout.compressed {
            let vlr = LazVlr::from_buffer(layout.laszip_payload(&mut file)?)
                .map_err(|e| Error::new(ErrorKind::Parse, format!("laszip VLR: {e}")))?;
            if vlr.items_size() != u64::from(layout.record_len) {
                return Err(Error::new(
                    ErrorKind::Parse,
                    format!(
                        "laszip VLR describes {}-byte points, the header {}-byte records (byte 105)",
                        vlr.items_size(),
                        layout.record_len
                    ),
                ));
            }
            match header::check_chunk_table(&layout, &mut file)? {
                Some(at) => {
                    let chunks = read_chunk_table(&layout, &mut file, &vlr, at)?;
                    super::layers::check_chunks(&mut file, vlr.items(), &chunks)?;
                    Points::Laz { vlr, chunks }
                }
                None => {
                    let (start, end) = (layout.offset_to_points + 8, layout.end_of_points);
                    let walk = super::layers::walk_chunks;
                    match walk(&mut file, vlr.items(), start, end, layout.points)? {
                        Some(chunks) => Points::Laz { vlr, chunks },
                        None if vlr.uses_variable_size_chunks() => {
                            return Err(Error::new(
                                ErrorKind::Unsupported,
                                "LAZ without a chunk table in variable-size chunks of point \
                                 format 0–5 items: only the missing table says how many points \
                                 each chunk holds, so the chunks cannot be told apart",
                            ));
                        }
                        None => Points::LazStream { vlr },
                    }
                }
            }
        } else {
            Points::Las
        };
        Ok(Self { layout, file, points })
    }
}

/// The input's point records in file order, decompressed: what the neutral-model reader
/// (`LasSource`) decodes fields from when the `las` crate cannot read the points (LAZ
/// without a chunk table).
pub(crate) struct Records {
    path: std::path::PathBuf,
    layout: Layout,
    file: File,
    points: Points,
    /// Points handed out so far; for [`Points::Laz`], the next chunk and what is left of the
    /// last one decompressed (`left` from byte `at`).
    done: u64,
    next: usize,
    left: Vec<u8>,
    at: usize,
    dec: Option<StreamDecoder>,
}

impl Records {
    pub(crate) fn new(path: &std::path::Path, input: Input) -> Self {
        let Input { layout, file, points } = input;
        let path = path.to_path_buf();
        Self { path, layout, file, points, done: 0, next: 0, left: Vec::new(), at: 0, dec: None }
    }

    /// Whether the file is LAZ without a chunk table (the case the `las` crate cannot read).
    pub(crate) fn needed(path: &std::path::Path) -> Result<Option<Input>> {
        let (layout, mut file) = Layout::open(path)?;
        if !layout.compressed || header::check_chunk_table(&layout, &mut file)?.is_some() {
            return Ok(None);
        }
        Input::open_path(path).map(Some)
    }

    /// Replaces `out` with the next records, at most `max` of them; empty at the end.
    pub(crate) fn next(&mut self, max: u64, out: &mut Vec<u8>) -> Result<()> {
        out.clear();
        let rl = u64::from(self.layout.record_len);
        let n = max.min(self.layout.points - self.done);
        if n == 0 {
            return Ok(());
        }
        match &self.points {
            Points::Las => {
                let at = self.layout.offset_to_points + self.done * rl;
                read_into(&mut self.file, at, n * rl, out)?;
            }
            Points::LazStream { vlr } => {
                if self.dec.is_none() {
                    self.dec = Some(stream_decoder(&self.path, &self.layout, vlr)?);
                }
                let dec = self.dec.as_mut().expect("made above");
                stream_into(dec, n, rl, self.done, out)?;
            }
            Points::Laz { vlr, chunks } => {
                while (out.len() as u64) < n * rl {
                    if self.at == self.left.len() {
                        let Some(&(pos, e)) = chunks.get(self.next) else { break };
                        let mut c = Vec::new();
                        read_into(&mut self.file, pos, e.byte_count, &mut c)?;
                        let first = self.done + out.len() as u64 / rl;
                        self.left = decompress(&c, e.point_count, vlr, rl, first)?;
                        self.at = 0;
                        self.next += 1;
                    }
                    let take = (n * rl - out.len() as u64).min((self.left.len() - self.at) as u64);
                    out.extend_from_slice(&self.left[self.at..self.at + take as usize]);
                    self.at += take as usize;
                }
            }
        }
        self.done += out.len() as u64 / rl;
        Ok(())
    }
}

/// Reads the chunk table (its count already checked against the file) and checks that the
/// chunks lie inside the point data and hold the header's point count.
pub(crate) fn read_chunk_table(
    l: &Layout,
    f: &mut File,
    vlr: &LazVlr,
    at: ChunkTableAt,
) -> Result<Vec<(u64, ChunkTableEntry)>> {
    let end = l.end_of_points.max(at.at + 8).min(l.file_len);
    let mut buf = vec![0u8; (end - at.at) as usize];
    read_at(f, at.at, &mut buf)?;
    let variable = vlr.uses_variable_size_chunks();
    let table = guarded(|| ChunkTable::read(&mut std::io::Cursor::new(&buf), variable))
        .map_err(|_| {
            Error::new(ErrorKind::Parse, format!("byte {}: corrupt LAZ chunk table", at.at))
        })?
        .map_err(|e| {
            Error::new(ErrorKind::Parse, format!("byte {}: LAZ chunk table: {e}", at.at))
        })?;
    let mut pos = l.offset_to_points + 8;
    let mut left = l.points;
    // The count was checked against the file before the table was read.
    let mut out = Vec::with_capacity(at.chunks as usize);
    for (i, e) in table.as_ref().iter().enumerate() {
        let mut e = *e;
        if !variable {
            e.point_count = u64::from(vlr.chunk_size()).min(left);
        }
        if e.point_count == 0 && left > 0 || e.point_count > left {
            return Err(Error::new(
                ErrorKind::Parse,
                format!(
                    "LAZ chunk {i} (table at byte {}) holds {} points, but only {left} of the \
                     header's {} remain",
                    at.at, e.point_count, l.points
                ),
            ));
        }
        if pos + e.byte_count > at.at {
            return Err(Error::new(
                ErrorKind::Parse,
                format!(
                    "LAZ chunk {i} of {} bytes at byte {pos} runs into the chunk table at byte {}",
                    e.byte_count, at.at
                ),
            ));
        }
        if e.point_count > 0 {
            out.push((pos, e));
        }
        pos += e.byte_count;
        left -= e.point_count;
    }
    if left > 0 {
        return Err(Error::new(
            ErrorKind::Parse,
            format!(
                "the LAZ chunk table (byte {}) covers {} points; the header declares {}",
                at.at,
                l.points - left,
                l.points
            ),
        ));
    }
    Ok(out)
}

/// Rewrites the input with every coordinate transformed; returns the point count. With
/// `bounds`, the output offsets are chosen for those (transformed) bounds; otherwise from
/// the header's bounds, transformed.
pub(crate) fn rewrite(
    job: &Job<'_>,
    input: Input,
    out: File,
    compress: bool,
    bounds: Option<([f64; 3], [f64; 3])>,
) -> Result<u64> {
    let Input { layout: l, file: mut fin, points } = input;
    let time_at = time_at(job, l.format)?;
    let m = job.t.affine();
    let (lo, hi) = bounds.unwrap_or_else(|| transformed_box(&m, l.min, l.max));
    let old = [0, 1, 2].map(|k| Axis { scale: l.scale[k], offset: l.offset[k] });
    let mut new = old;
    for (k, axis) in ['x', 'y', 'z'].into_iter().enumerate() {
        new[k].offset = offset_for(axis, lo[k], hi[k], old[k].scale)?;
    }
    let out_vlr = match (&points, compress) {
        (_, false) => None,
        (Points::Laz { vlr, .. }, true) => Some(vlr.clone()),
        (Points::Las | Points::LazStream { .. }, true) => {
            let extra = l.record_len - min_len(l.format);
            let b = laz::LazVlrBuilder::default()
                .with_point_format(l.format, extra)
                .map_err(|e| Error::new(ErrorKind::Unsupported, format!("LAZ: {e}")))?;
            Some(b.with_fixed_chunk_size(LAZ_CHUNK as u32).build())
        }
    };
    let mut w = BufWriter::with_capacity(1 << 20, out);
    let werr = |e: std::io::Error| Error::io(format!("writing {}", job.temp.display()), e);
    let mut head = l.header.clone();
    w.write_all(&head).map_err(werr)?;
    // VLRs, minus the input's laszip record; the output's own when compressing.
    let mut n_vlrs = 0u32;
    let mut vlr_end = l.header.len() as u64;
    for v in &l.vlrs {
        vlr_end = v.at + v.total;
        if v.is_laszip() || v.is_copc() {
            continue;
        }
        let mut b = vec![0u8; v.total as usize];
        read_at(&mut fin, v.at, &mut b)?;
        w.write_all(&b).map_err(werr)?;
        n_vlrs += 1;
    }
    if let Some(vlr) = &out_vlr {
        let mut payload = Vec::new();
        vlr.write_to(&mut payload).map_err(werr)?;
        let mut h = [0u8; VLR_HEADER as usize];
        h[2..2 + LazVlr::USER_ID.len()].copy_from_slice(LazVlr::USER_ID.as_bytes());
        h[18..20].copy_from_slice(&LazVlr::RECORD_ID.to_le_bytes());
        h[20..22].copy_from_slice(&(payload.len() as u16).to_le_bytes());
        h[22..22 + LazVlr::DESCRIPTION.len()].copy_from_slice(LazVlr::DESCRIPTION.as_bytes());
        w.write_all(&h).and_then(|_| w.write_all(&payload)).map_err(werr)?;
        n_vlrs += 1;
    }
    // Bytes between the VLRs and the points (user-defined padding) are carried.
    let mut gap = vec![0u8; (l.offset_to_points - vlr_end) as usize];
    read_at(&mut fin, vlr_end, &mut gap)?;
    w.write_all(&gap).map_err(werr)?;
    let offset_to_points = w.stream_position().map_err(werr)?;
    let table_at = offset_to_points;
    if out_vlr.is_some() {
        // The chunk-table offset, patched at the end.
        w.write_all(&[0u8; 8]).map_err(werr)?;
    }

    let rl = u64::from(l.record_len);
    let mut bounds = Bounds::empty();
    let (mut w, table, done) = if POSITIONAL && out_vlr.is_none() && matches!(points, Points::Las) {
        // LAS to LAS: every worker reads, transforms and writes parts of its own.
        w.flush().map_err(werr)?;
        let recs = FixedRecords {
            input: &fin,
            from: l.offset_to_points,
            output: w.get_ref(),
            to: offset_to_points,
            len: rl,
            count: l.points,
        };
        let part = |b: &mut Bounds, first: u64, rec: &mut [u8]| -> Result<()> {
            let bb = transform_records(job, rec, rl as usize, first, old, new, time_at)?;
            b.merge(&bb);
            Ok(())
        };
        for b in job.rewrite_fixed(&recs, Bounds::empty, part)? {
            bounds.merge(&b);
        }
        w.seek(SeekFrom::Start(offset_to_points + l.points * rl)).map_err(werr)?;
        (w, ChunkTable::default(), l.points)
    } else {
        let pass =
            Ordered { job, l: &l, fin: &fin, points: &points, out_vlr: out_vlr.as_ref(), old, new };
        let (w, table, b, done) = pass.run(w, time_at)?;
        bounds = b;
        (w, table, done)
    };
    if done != l.points {
        return Err(Error::new(
            ErrorKind::Parse,
            format!("read {done} points; the header declares {}", l.points),
        ));
    }
    if let Some(vlr) = &out_vlr {
        let at = w.stream_position().map_err(werr)?;
        table.write_to(&mut w, vlr).map_err(werr)?;
        w.seek(SeekFrom::Start(table_at)).map_err(werr)?;
        w.write_all(&(at as i64).to_le_bytes()).map_err(werr)?;
        w.seek(SeekFrom::End(0)).map_err(werr)?;
    }
    // EVLRs, verbatim.
    let evlr_start = w.stream_position().map_err(werr)?;
    let evlrs: Vec<&Vlr> = l.evlrs.iter().filter(|v| !v.is_copc()).collect();
    let old_waveform = (head.len() >= header::AT_WAVEFORM + 8 && l.version.1 >= 3)
        .then(|| u64::from_le_bytes(head[header::AT_WAVEFORM..][..8].try_into().unwrap()));
    let mut new_waveform = None;
    for v in &evlrs {
        if old_waveform == Some(v.at) {
            new_waveform = Some(w.stream_position().map_err(werr)?);
        }
        let mut b = vec![0u8; v.total as usize];
        read_at(&mut fin, v.at, &mut b)?;
        w.write_all(&b).map_err(werr)?;
    }
    // The waveform record moved with the EVLRs; the packets' offsets inside the records are
    // relative to its start, so they stay valid.
    if let Some(at) = new_waveform {
        head[header::AT_WAVEFORM..][..8].copy_from_slice(&at.to_le_bytes());
    }
    // The header, patched: where the points start, the VLR count, compression, offsets,
    // exact bounds and the EVLR pointer.
    head[header::AT_OFFSET_TO_POINTS..][..4]
        .copy_from_slice(&(offset_to_points as u32).to_le_bytes());
    head[header::AT_NUMBER_OF_VLRS..][..4].copy_from_slice(&n_vlrs.to_le_bytes());
    let fmt = head[header::AT_POINT_FORMAT] & 0x3f;
    head[header::AT_POINT_FORMAT] = if compress { fmt | 0x80 } else { fmt };
    for k in 0..3 {
        head[header::AT_OFFSET + 8 * k..][..8].copy_from_slice(&new[k].offset.to_le_bytes());
        let (lo, hi) = if done == 0 { (0.0, 0.0) } else { (bounds.min[k], bounds.max[k]) };
        head[header::AT_BOUNDS + 16 * k..][..8].copy_from_slice(&hi.to_le_bytes());
        head[header::AT_BOUNDS + 16 * k + 8..][..8].copy_from_slice(&lo.to_le_bytes());
    }
    if l.version.1 >= 4 && head.len() >= header::AT_NUMBER_OF_EVLRS + 4 {
        let v = if evlrs.is_empty() { 0 } else { evlr_start };
        head[header::AT_EVLR_START..][..8].copy_from_slice(&v.to_le_bytes());
        head[header::AT_NUMBER_OF_EVLRS..][..4]
            .copy_from_slice(&(evlrs.len() as u32).to_le_bytes());
    }
    w.seek(SeekFrom::Start(0)).map_err(werr)?;
    w.write_all(&head).map_err(werr)?;
    w.seek(SeekFrom::End(0)).map_err(werr)?;
    crate::io::output::finish(w, job.temp)?;
    Ok(done)
}

/// Parts in flight beyond the last one written, per worker: enough that a worker the OS
/// holds up does not stall the others, few enough that memory stays at a few chunks each.
const AHEAD_PER_WORKER: usize = 4;

/// The pass for everything but LAS → LAS: the point data in parts (LAZ chunks along the
/// chunk table, or runs of records: LAZ chunks of 50 000 points when compressing, else
/// chunks of the job's size), each read, decompressed, transformed and compressed by one
/// worker, which then takes the next part; a writer thread puts the parts in file order.
/// No stage waits for a batch to finish, so every core stays busy to the end (the earlier
/// design handed batches of eight chunks through a reader and a writer thread and joined
/// each batch, leaving a core idle at every join and whenever the OS held up a stage).
/// Parts are claimed in order and at most a few per worker ahead of the writer, so memory
/// stays at a few chunks per worker.
struct Ordered<'a> {
    job: &'a Job<'a>,
    l: &'a Layout,
    fin: &'a File,
    points: &'a Points,
    /// The output's laszip VLR when compressing.
    out_vlr: Option<&'a LazVlr>,
    old: [Axis; 3],
    new: [Axis; 3],
}

/// A part done by a worker: its bytes as written and its point count.
type Done = (Vec<u8>, u64);

/// What the workers share: the next part to claim, how many the writer has written, the
/// stream decoder of a [`Points::LazStream`] input (parts decoded in order, under the lock)
/// and whether to stop claiming.
struct Claims {
    next: usize,
    written: usize,
    stop: bool,
    dec: Option<StreamDecoder>,
}

impl Ordered<'_> {
    /// Points of part `k` and the index of its first point, for record runs of `per` points.
    fn span(&self, k: usize, per: u64) -> (u64, u64) {
        let first = k as u64 * per;
        (first, per.min(self.l.points - first))
    }

    fn run(
        &self,
        mut w: BufWriter<File>,
        time_at: Option<usize>,
    ) -> Result<(BufWriter<File>, ChunkTable, Bounds, u64)> {
        use std::collections::BTreeMap;
        use std::sync::{Condvar, Mutex};
        let (job, l) = (self.job, self.l);
        let rl = u64::from(l.record_len);
        let per = if self.out_vlr.is_some() { LAZ_CHUNK } else { job.chunk.max(1) as u64 };
        // First point of every LAZ chunk.
        let starts: Vec<u64> = match self.points {
            Points::Laz { chunks, .. } => chunks
                .iter()
                .scan(0, |f, (_, e)| {
                    let at = *f;
                    *f += e.point_count;
                    Some(at)
                })
                .collect(),
            _ => Vec::new(),
        };
        let parts = match self.points {
            Points::Laz { chunks, .. } => chunks.len(),
            _ => l.points.div_ceil(per) as usize,
        };
        let dec = match self.points {
            Points::LazStream { vlr } => Some(stream_decoder(job.input, l, vlr)?),
            _ => None,
        };
        let threads = rayon::current_num_threads().max(1);
        let ahead = AHEAD_PER_WORKER * threads;
        let claims = Mutex::new(Claims { next: 0, written: 0, stop: false, dec });
        let turn = Condvar::new();
        let lock = || claims.lock().unwrap_or_else(|p| p.into_inner());
        let halt = || {
            lock().stop = true;
            turn.notify_all();
        };
        // Written buffers come back here for the workers' next parts.
        let spare: Mutex<Vec<Vec<u8>>> = Mutex::new(Vec::new());
        let werr = |e: std::io::Error| Error::io(format!("writing {}", job.temp.display()), e);
        let (spare, turn) = (&spare, &turn);
        std::thread::scope(|s| {
            let (tx, rx) = std::sync::mpsc::channel::<(usize, Result<Done>)>();
            let writer = s.spawn(move || {
                let mut table = ChunkTable::default();
                let (mut pending, mut next, mut done) = (BTreeMap::new(), 0usize, 0u64);
                let mut failed: Option<(usize, Error)> = None;
                let mut wrote = Ok(());
                for (k, r) in rx {
                    match r {
                        Ok(d) => {
                            pending.insert(k, d);
                        }
                        Err(e) => {
                            if failed.as_ref().is_none_or(|(j, _)| k < *j) {
                                failed = Some((k, e));
                            }
                            halt();
                        }
                    }
                    while wrote.is_ok() {
                        let Some((b, n)) = pending.remove(&next) else { break };
                        wrote = w.write_all(&b).map_err(werr);
                        table.push(ChunkTableEntry { point_count: n, byte_count: b.len() as u64 });
                        done += n;
                        next += 1;
                        spare.lock().unwrap_or_else(|p| p.into_inner()).push(b);
                        lock().written = next;
                        turn.notify_all();
                        (job.progress)(done);
                    }
                    if wrote.is_err() {
                        halt();
                    }
                }
                (wrote, w, table, done, failed)
            });
            let bounds: Vec<Bounds> = (0..threads)
                .into_par_iter()
                .map_with(tx, |tx, _| {
                    let mut b = Bounds::empty();
                    let (mut raw, mut rec) = (Vec::new(), Vec::new());
                    loop {
                        // Claim the next part, no more than `ahead` beyond the writer; a
                        // stream input is decoded here, in order.
                        let mut c = lock();
                        while !c.stop && c.next < parts && c.next >= c.written + ahead {
                            c = turn.wait(c).unwrap_or_else(|p| p.into_inner());
                        }
                        if c.stop || c.next >= parts {
                            break;
                        }
                        let k = c.next;
                        c.next += 1;
                        let r = (|| -> Result<(Done, Bounds)> {
                            job.check_interrupted()?;
                            let (first, n) = match self.points {
                                Points::Laz { chunks, vlr } => {
                                    let (pos, e) = chunks[k];
                                    drop(c);
                                    raw.resize(e.byte_count as usize, 0);
                                    read_exact_at(self.fin, &mut raw, pos)?;
                                    decompress_into(
                                        &raw,
                                        e.point_count,
                                        vlr,
                                        rl,
                                        starts[k],
                                        &mut rec,
                                    )?;
                                    (starts[k], e.point_count)
                                }
                                Points::LazStream { .. } => {
                                    let (first, n) = self.span(k, per);
                                    let dec = c.dec.as_mut().expect("made for a stream input");
                                    let r = stream_into(dec, n, rl, first, &mut rec);
                                    drop(c);
                                    r?;
                                    (first, n)
                                }
                                Points::Las => {
                                    drop(c);
                                    let (first, n) = self.span(k, per);
                                    rec.resize((n * rl) as usize, 0);
                                    read_exact_at(
                                        self.fin,
                                        &mut rec,
                                        l.offset_to_points + first * rl,
                                    )?;
                                    (first, n)
                                }
                            };
                            let bb = transform_records(
                                job,
                                &mut rec,
                                rl as usize,
                                first,
                                self.old,
                                self.new,
                                time_at,
                            )?;
                            let mut out = spare
                                .lock()
                                .unwrap_or_else(|p| p.into_inner())
                                .pop()
                                .unwrap_or_default();
                            match self.out_vlr {
                                Some(vlr) => compress_chunk(&rec, n, vlr, first, &mut out)?,
                                // The records are the part; the spare buffer decodes the next.
                                None => std::mem::swap(&mut out, &mut rec),
                            }
                            Ok(((out, n), bb))
                        })();
                        let r = r.map(|(d, bb)| {
                            b.merge(&bb);
                            d
                        });
                        let failed = r.is_err();
                        if tx.send((k, r)).is_err() || failed {
                            break;
                        }
                    }
                    b
                })
                .collect();
            let (wrote, w, table, done, failed) =
                writer.join().map_err(|_| Error::new(ErrorKind::Io, "writer thread failed"))?;
            if let Some((_, e)) = failed {
                return Err(e);
            }
            wrote?;
            let mut all = Bounds::empty();
            for b in &bounds {
                all.merge(b);
            }
            Ok((w, table, all, done))
        })
    }
}

/// Replaces `b`'s contents with the `len` bytes at `at`, reusing its allocation: one
/// `read` call for the whole part (`read_to_end` reads in growing steps from 8 KiB, nine
/// calls for a 1 MiB part), and no zeroing when the recycled buffer has the length already.
fn read_into(f: &mut File, at: u64, len: u64, b: &mut Vec<u8>) -> Result<()> {
    let err = |e| Error::io(format!("reading {len} bytes at byte {at}"), e);
    b.resize(len as usize, 0);
    f.seek(SeekFrom::Start(at)).map_err(err)?;
    let mut got = 0;
    while got < b.len() {
        match f.read(&mut b[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(err(e)),
        }
    }
    if (got as u64) < len {
        return Err(Error::new(
            ErrorKind::Parse,
            format!("file ends at byte {}; {len} bytes expected from byte {at}", at + got as u64),
        ));
    }
    Ok(())
}

fn min_len(format: u8) -> u16 {
    [20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67][usize::from(format.min(10))]
}

/// Decompresses one LAZ chunk of `n` points into `out` (its allocation reused).
fn decompress_into(
    b: &[u8],
    n: u64,
    vlr: &LazVlr,
    rl: u64,
    first: u64,
    out: &mut Vec<u8>,
) -> Result<()> {
    out.resize((n * rl) as usize, 0);
    let entry = ChunkTableEntry { point_count: n, byte_count: b.len() as u64 };
    let corrupt = || {
        Error::new(
            ErrorKind::Parse,
            format!("points {first}–{}: corrupt compressed point data", first + n - 1),
        )
    };
    guarded(|| laz::par_decompress(b, out, vlr, &[entry]))
        .map_err(|_| corrupt())?
        .map_err(|e| corrupt().context(format_args!("{e}")))
}

/// Decompresses one LAZ chunk of `n` points.
fn decompress(b: &[u8], n: u64, vlr: &LazVlr, rl: u64, first: u64) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    decompress_into(b, n, vlr, rl, first, &mut out)?;
    Ok(out)
}

/// Compresses `n` records as one LAZ chunk into `out` (cleared first, its allocation reused).
fn compress_chunk(rec: &[u8], n: u64, vlr: &LazVlr, first: u64, out: &mut Vec<u8>) -> Result<()> {
    // A fixed-size VLR of exactly this chunk's length makes the codec emit one chunk.
    let one =
        laz::LazVlrBuilder::new(vlr.items().clone()).with_fixed_chunk_size(n.max(1) as u32).build();
    out.clear();
    guarded(|| laz::laszip::parallel::par_compress(out, rec, &one))
        .map_err(|_| Error::new(ErrorKind::Io, format!("point {first}: LAZ encoder failed")))?
        .map_err(|e| Error::new(ErrorKind::Io, format!("point {first}: LAZ encoder: {e}")))?;
    Ok(())
}

/// Decodes X Y Z of each record, transforms them and encodes them back on the new offsets;
/// returns the bounds of the written (quantized) coordinates.
fn transform_records(
    job: &Job<'_>,
    rec: &mut [u8],
    rl: usize,
    first: u64,
    old: [Axis; 3],
    new: [Axis; 3],
    time_at: Option<usize>,
) -> Result<Bounds> {
    // The worker's own arrays, kept across chunks: fresh ones would fault in new pages
    // on every chunk (a tenth of the whole run).
    thread_local! {
        static SCRATCH: std::cell::RefCell<([Vec<f64>; 4], Vec<i32>)> = const {
            std::cell::RefCell::new(([Vec::new(), Vec::new(), Vec::new(), Vec::new()], Vec::new()))
        };
    }
    SCRATCH.with(|s| {
        let ([x, y, z, t], q) = &mut *s.borrow_mut();
        let times = time_at.map(|at| {
            decode_times(rec, rl, at, t);
            &t[..]
        });
        encode_records(job, rec, rl, first, old, new, [x, y, z], q, times)
    })
}

/// Records decoded, transformed and encoded per block: the block's coordinates stay in L1
/// between the three steps, and the record bytes are walked twice (decode, encode) while
/// they are in L1 or L2 instead of six times over the whole part.
const BLOCK: usize = 1024;

#[allow(clippy::too_many_arguments)]
fn encode_records(
    job: &Job<'_>,
    rec: &mut [u8],
    rl: usize,
    first: u64,
    old: [Axis; 3],
    new: [Axis; 3],
    xyz: [&mut Vec<f64>; 3],
    q: &mut Vec<i32>,
    times: Option<&[f64]>,
) -> Result<Bounds> {
    let [x, y, z] = xyz;
    for v in [&mut *x, &mut *y, &mut *z] {
        v.resize(BLOCK, 0.0);
    }
    q.resize(3 * BLOCK, 0);
    // Bounds of the quantized integers, per axis.
    let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
    for (bi, recs) in rec.chunks_mut(BLOCK * rl).enumerate() {
        let m = recs.len() / rl;
        let at = bi * BLOCK;
        let (x, y, z) = (&mut x[..m], &mut y[..m], &mut z[..m]);
        let o = old;
        for (((r, x), y), z) in recs.chunks_exact(rl).zip(&mut *x).zip(&mut *y).zip(&mut *z) {
            let i = |k: usize| f64::from(i32::from_le_bytes([r[k], r[k + 1], r[k + 2], r[k + 3]]));
            *x = i(0) * o[0].scale + o[0].offset;
            *y = i(4) * o[1].scale + o[1].offset;
            *z = i(8) * o[2].scale + o[2].offset;
        }
        // Decoded integers are finite by construction, and the encoder below rejects
        // whatever is not (inf/NaN fail its range test), so the seam is called without the
        // finite scans. A timed transform gets each record's gps_time beside its
        // coordinates.
        let base = first + at as u64;
        match times {
            None => job.t.apply_f64(x, y, z).map_err(|e| renumber(e, base))?,
            Some(t) => apply_timed_finite_input(job.t, false, base, &t[at..at + m], x, y, z)?,
        }
        let (qx, rest) = q.split_at_mut(BLOCK);
        let (qy, qz) = rest.split_at_mut(BLOCK);
        for (k, (axis, q)) in [&*x, &*y, &*z].into_iter().zip([qx, qy, qz]).enumerate() {
            let (sc, off) = (new[k].scale, new[k].offset);
            if !quantize(axis, off, sc, &mut q[..m], &mut lo[k], &mut hi[k]) {
                let i = axis.iter().position(|&v| !fits((v - off) / sc)).unwrap_or(0);
                return Err(Error::new(
                    ErrorKind::OutOfRange,
                    format!(
                        "point {}: transformed {} = {} {NO_FIT} at scale {sc} and offset {off}",
                        base + i as u64,
                        ['x', 'y', 'z'][k],
                        axis[i],
                    ),
                ));
            }
        }
        let (qx, rest) = q.split_at(BLOCK);
        let (qy, qz) = rest.split_at(BLOCK);
        for (((r, a), b), c) in recs.chunks_exact_mut(rl).zip(qx).zip(qy).zip(qz) {
            r[0..4].copy_from_slice(&a.to_le_bytes());
            r[4..8].copy_from_slice(&b.to_le_bytes());
            r[8..12].copy_from_slice(&c.to_le_bytes());
        }
    }
    let mut b = Bounds::empty();
    if !rec.is_empty() {
        for k in 0..3 {
            let (sc, off) = (new[k].scale, new[k].offset);
            let (a, c) = (f64::from(lo[k]) * sc + off, f64::from(hi[k]) * sc + off);
            b.min[k] = a.min(c);
            b.max[k] = a.max(c);
        }
    }
    Ok(b)
}

/// Whether `s` rounds (half away from zero) to a value of the i32 range; false for NaN.
#[inline(always)]
fn fits(s: f64) -> bool {
    (s > -2_147_483_648.5) & (s < 2_147_483_647.5)
}

/// 1.5·2⁵²: for |s| < 2⁵¹, `s + MAGIC` is a double whose low mantissa bits hold `s`
/// rounded to nearest-even as a two's-complement integer (IEEE 754's default rounding,
/// the only mode Rust code runs in), and `(s + MAGIC) - MAGIC` is that integer as a double.
const MAGIC: f64 = 6_755_399_441_055_744.0;

/// Rounds `(v - off) / sc` half away from zero (as the `las` crate does, `f64::round`)
/// into `q`, widening the integer bounds `lo`/`hi`; returns false when some value is
/// outside the i32 range or NaN (then `q` and the bounds are unspecified, and the caller
/// finds the culprit).
///
/// Branch-free, with no libm call and no float-to-int cast, so it vectorizes on every
/// target (a compare-and-select float min/max and a saturating cast each kept the earlier
/// loop scalar, ~40 instructions a value): the magic-number addition rounds to
/// nearest-even and yields the integer's bits, a tie that went toward zero is moved one
/// step away, the range is a flag ANDed without short-circuit, and the bounds are integer
/// min/max.
#[inline(always)]
fn quantize(v: &[f64], off: f64, sc: f64, q: &mut [i32], lo: &mut i32, hi: &mut i32) -> bool {
    let (mut l, mut h, mut ok) = (*lo, *hi, true);
    for (q, &v) in q.iter_mut().zip(v) {
        let s = (v - off) / sc;
        ok &= fits(s);
        let y = s + MAGIC;
        let d = s - (y - MAGIC);
        let tie = i32::from((d == 0.5) & (s > 0.0)) - i32::from((d == -0.5) & (s < 0.0));
        let i = (y.to_bits() as u32 as i32).wrapping_add(tie);
        l = l.min(i);
        h = h.max(i);
        *q = i;
    }
    (*lo, *hi) = (l, h);
    ok
}

/// The transformed bounds of the actual points (for files whose header bounds are stale):
/// a read-only pass over the records.
pub(crate) fn measure(job: &Job<'_>, input: Input) -> Result<([f64; 3], [f64; 3])> {
    let Input { layout: l, file: mut fin, points } = input;
    let time_at = time_at(job, l.format)?;
    let rl = u64::from(l.record_len);
    let old = [0, 1, 2].map(|k| Axis { scale: l.scale[k], offset: l.offset[k] });
    let mut b = Bounds::empty();
    let mut t = Vec::new();
    let mut part = |rec: Vec<u8>, first: u64| -> Result<()> {
        let n = rec.len() / rl as usize;
        let mut xyz: [Vec<f64>; 3] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        for (i, r) in rec.chunks_exact(rl as usize).enumerate() {
            for k in 0..3 {
                let q = i32::from_le_bytes([r[4 * k], r[4 * k + 1], r[4 * k + 2], r[4 * k + 3]]);
                xyz[k][i] = f64::from(q) * old[k].scale + old[k].offset;
            }
        }
        let [x, y, z] = &mut xyz;
        match time_at {
            None => apply_checked(job.t, false, first, x, y, z)?,
            Some(at) => {
                decode_times(&rec, rl as usize, at, &mut t);
                apply_checked_timed(job.t, false, first, &t, x, y, z)?;
            }
        }
        for (k, axis) in xyz.iter().enumerate() {
            for &v in axis {
                b.min[k] = b.min[k].min(v);
                b.max[k] = b.max[k].max(v);
            }
        }
        job.check_interrupted()
    };
    match &points {
        Points::Las => {
            let chunk = job.chunk.max(1) as u64;
            let mut first = 0;
            while first < l.points {
                let n = chunk.min(l.points - first);
                let mut rec = vec![0u8; (n * rl) as usize];
                read_at(&mut fin, l.offset_to_points + first * rl, &mut rec)?;
                part(rec, first)?;
                first += n;
            }
        }
        Points::LazStream { vlr } => {
            let mut dec = stream_decoder(job.input, &l, vlr)?;
            let chunk = job.chunk.max(1) as u64;
            let mut first = 0;
            while first < l.points {
                let n = chunk.min(l.points - first);
                let mut rec = Vec::new();
                stream_into(&mut dec, n, rl, first, &mut rec)?;
                part(rec, first)?;
                first += n;
            }
        }
        Points::Laz { vlr, chunks } => {
            let mut first = 0;
            for (pos, e) in chunks {
                let mut c = vec![0u8; e.byte_count as usize];
                fin.seek(SeekFrom::Start(*pos))
                    .and_then(|_| fin.read_exact(&mut c))
                    .map_err(|e| Error::io("reading LAZ chunk", e))?;
                part(decompress(&c, e.point_count, vlr, rl, first)?, first)?;
                first += e.point_count;
            }
        }
    }
    Ok((b.min, b.max))
}

#[cfg(test)]
mod tests {
    use super::quantize;

    /// `quantize` of one value at scale 1, offset 0: the integer, or `None` when it does
    /// not fit.
    fn q1(s: f64) -> Option<i32> {
        let (mut q, mut lo, mut hi) = ([0], i32::MAX, i32::MIN);
        let ok = quantize(&[s], 0.0, 1.0, &mut q, &mut lo, &mut hi);
        ok.then(|| {
            assert_eq!((lo, hi), (q[0], q[0]), "{s}: bounds");
            q[0]
        })
    }

    #[test]
    fn rounding_is_half_away_from_zero_like_f64_round() {
        let cases = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            2.4999999999999996,
            -2.4999999999999996,
            0.49999999999999994,
            -0.49999999999999994,
            -3.2,
            1e-300,
            2_147_483_647.0,
            2_147_483_647.4999998,
            -2_147_483_648.0,
            -2_147_483_648.4999995,
        ];
        for s in cases {
            assert_eq!(q1(s).map(f64::from), Some(s.round()), "{s}");
        }
        for i in -100_000..100_000 {
            let s = f64::from(i) * 0.173 + 0.5 * f64::from(i % 3);
            assert_eq!(q1(s).map(f64::from), Some(s.round()), "{s}");
            let s = f64::from(i) * 21_474.836_47 + 0.5;
            assert_eq!(q1(s).map(f64::from), Some(s.round()), "{s}");
        }
    }

    #[test]
    fn values_outside_i32_or_nan_are_refused() {
        for s in [
            2_147_483_647.5,
            -2_147_483_648.5,
            7.5e9,
            -7.5e9,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            assert_eq!(q1(s), None, "{s}");
        }
        // One bad value among good ones fails the whole slice; scale and offset apply first.
        let v = [1.0, 2.0, 1e12, 3.0];
        let (mut q, mut lo, mut hi) = ([0; 4], i32::MAX, i32::MIN);
        assert!(!quantize(&v, 0.0, 0.01, &mut q, &mut lo, &mut hi));
        let v = [1.0, 2.0, 3.0];
        let (mut q, mut lo, mut hi) = ([0; 3], i32::MAX, i32::MIN);
        assert!(quantize(&v, 1.0, 0.01, &mut q, &mut lo, &mut hi));
        assert_eq!((q, lo, hi), ([0, 100, 200], 0, 200));
    }
}
