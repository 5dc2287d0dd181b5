//! PLY, streamed.
//!
//! Written here rather than taken from a crate: the Rust PLY readers available (ply-rs and
//! its forks) load the whole file into memory, are no longer maintained, and drop
//! information this tool must carry through (comments, `obj_info`, exact header bytes).
//! This one reads the header, then walks the body element by element in bounded chunks.
//! Elements other than `vertex`, and every vertex property other than the positions and
//! normals, are copied byte for byte (binary) or token for token (ascii).

pub(crate) mod body;
pub(crate) mod header;
mod source;

pub(crate) use source::{PlySink, PlySource};

use super::job::{FixedRecords, Job, POSITIONAL};
use super::output;
use super::transform::{
    ChunkTransform, Coord, apply_checked, apply_checked_timed, apply_finite_input,
};
use crate::{Error, ErrorKind, Result};
use body::{Body, Records};
use header::{Element, Encoding, Header, Scalar};
use std::fmt::Display;
use std::fs::File;
use std::io::{BufReader, BufWriter, Seek, SeekFrom, Write};

/// Which vertex properties are transformed.
#[derive(Debug, Clone, Copy)]
pub(crate) struct VertexPlan {
    pub(crate) pos: [usize; 3],
    pub(crate) ty: Scalar,
    pub(crate) normals: Option<([usize; 3], Scalar)>,
}

/// Finds x y z (and nx ny nz) and checks they are floating-point, of one type per triple.
pub(crate) fn plan(el: &Element) -> Result<VertexPlan> {
    let triple = |names: [&str; 3]| -> Result<Option<([usize; 3], Scalar)>> {
        let found = names.map(|n| el.find(n));
        if found.iter().all(Option::is_none) {
            return Ok(None);
        }
        let mut idx = [0; 3];
        for (k, f) in found.iter().enumerate() {
            idx[k] = f.ok_or_else(|| {
                Error::new(
                    ErrorKind::Unsupported,
                    format!(
                        "element `vertex` has {} but no `{}`; expected all of {}",
                        names
                            .iter()
                            .zip(&found)
                            .filter(|(_, f)| f.is_some())
                            .map(|(n, _)| *n)
                            .collect::<Vec<_>>()
                            .join(", "),
                        names[k],
                        names.join(", ")
                    ),
                )
            })?;
        }
        let props = idx.map(|i| &el.props[i]);
        let ty = props[0].ty;
        for p in props {
            if p.count.is_some() || !p.ty.is_float() || p.ty != ty {
                return Err(Error::new(
                    ErrorKind::Unsupported,
                    format!(
                        "vertex properties {} are {}; expected all float or all double",
                        names.join(", "),
                        props.map(|p| p.type_name()).join(", ")
                    ),
                ));
            }
        }
        Ok(Some((idx, ty)))
    };
    let (pos, ty) = triple(["x", "y", "z"])?.ok_or_else(|| {
        Error::new(ErrorKind::Unsupported, "element `vertex` has no x, y, z properties")
    })?;
    Ok(VertexPlan { pos, ty, normals: triple(["nx", "ny", "nz"])? })
}

/// The `vertex` element, which every point cloud has.
pub(crate) fn vertex_element(h: &Header) -> Result<&Element> {
    h.elements.iter().find(|e| e.name == "vertex").ok_or_else(|| {
        Error::new(ErrorKind::Unsupported, "no `vertex` element in the header; not a point cloud")
    })
}

/// Reads one coordinate value from a record and writes it back.
pub(crate) trait PlyCoord: Coord + Display {
    fn get(recs: &Records, enc: Encoding, i: usize, j: usize) -> Self;
    fn put(self, buf: &mut [u8], big: bool);
    /// Decodes the value at the start of `b` (at least the type's size long).
    fn read(b: &[u8], big: bool) -> Self;
    /// 1 when the value is infinite or NaN, else 0, in three integer operations that an
    /// OR-reduction carries branch-free: the exponent field plus its lowest bit carries
    /// into the sign bit exactly when the field is all ones.
    fn non_finite(self) -> u32;
}

macro_rules! ply_coord {
    ($t:ty) => {
        impl PlyCoord for $t {
            #[inline]
            fn get(recs: &Records, enc: Encoding, i: usize, j: usize) -> Self {
                match enc {
                    // Validated when read.
                    Encoding::Ascii => recs.tok(i, j).parse().unwrap_or(<$t>::NAN),
                    _ => {
                        let p = recs.pos(i, j);
                        let a = recs.buf[p..p + size_of::<$t>()].try_into().unwrap_or_default();
                        if enc == Encoding::BinaryBe {
                            <$t>::from_be_bytes(a)
                        } else {
                            <$t>::from_le_bytes(a)
                        }
                    }
                }
            }
            #[inline(always)]
            fn read(b: &[u8], big: bool) -> Self {
                let a = b[..size_of::<$t>()].try_into().unwrap_or_default();
                if big { <$t>::from_be_bytes(a) } else { <$t>::from_le_bytes(a) }
            }
            #[inline(always)]
            fn non_finite(self) -> u32 {
                const BITS: u32 = 8 * size_of::<$t>() as u32;
                const EXP: u64 = (<$t>::INFINITY.to_bits() as u64);
                let lsb = EXP & EXP.wrapping_neg();
                let e = (self.to_bits() as u64 & EXP).wrapping_add(lsb);
                (e >> (BITS - 1)) as u32 & 1
            }
            #[inline(always)]
            fn put(self, buf: &mut [u8], big: bool) {
                let b = if big { self.to_be_bytes() } else { self.to_le_bytes() };
                buf[..size_of::<$t>()].copy_from_slice(&b);
            }
        }
    };
}
ply_coord!(f32);
ply_coord!(f64);

/// SoA scratch arrays for one triple.
struct Soa<T>([Vec<T>; 3]);

impl<T: PlyCoord> Soa<T> {
    fn new() -> Self {
        Self([Vec::new(), Vec::new(), Vec::new()])
    }

    fn gather(&mut self, recs: &Records, enc: Encoding, idx: [usize; 3]) {
        if let Some((stride, rel)) = recs.fixed().filter(|_| enc != Encoding::Ascii) {
            // Fixed-size binary records, one pass over the buffer. The finite test is
            // made again by `apply_checked`, which names the point.
            let [x, y, z] = &mut self.0;
            let n = recs.buf.len() / stride;
            for v in [&mut *x, &mut *y, &mut *z] {
                v.resize(n, T::ZERO);
            }
            let o = idx.map(|j| rel[j]);
            let big = enc == Encoding::BinaryBe;
            decode_fixed(&recs.buf, stride, o, big, [x, y, z].map(|v| &mut v[..n]));
            return;
        }
        for (k, v) in self.0.iter_mut().enumerate() {
            v.clear();
            v.extend((0..recs.n).map(|i| T::get(recs, enc, i, idx[k])));
        }
    }

    fn apply(&mut self, t: &dyn ChunkTransform, normals: bool, base: u64) -> Result<()> {
        let [x, y, z] = &mut self.0;
        apply_checked(t, normals, base, x, y, z)
    }

    /// [`Self::apply`] for a timed transform: the seam takes times in f64 only, so f32
    /// values are widened for the call (through `wide`) and narrowed after, where a value
    /// that overflows f32 is an error naming the point.
    fn apply_timed(
        &mut self,
        t: &dyn ChunkTransform,
        normals: bool,
        base: u64,
        times: &[f64],
        wide: &mut [Vec<f64>; 3],
    ) -> Result<()> {
        for (w, v) in wide.iter_mut().zip(&self.0) {
            w.clear();
            w.extend(v.iter().map(|c| c.to_f64()));
        }
        let [x, y, z] = wide;
        apply_checked_timed(t, normals, base, times, x, y, z)?;
        for (v, w) in self.0.iter_mut().zip(wide.iter()) {
            v.clear();
            v.extend(w.iter().map(|&c| T::from_f64(c)));
        }
        let [x, y, z] = &self.0;
        if let Some(i) =
            (0..x.len()).find(|&i| !(x[i].is_finite() && y[i].is_finite() && z[i].is_finite()))
        {
            let what = if normals { "normal" } else { "coordinate" };
            return Err(Error::new(
                ErrorKind::OutOfRange,
                format!(
                    "point {}: transformed {what} overflows the {} type of the file",
                    base + i as u64,
                    T::NAME
                ),
            ));
        }
        Ok(())
    }

    fn scatter(&self, recs: &mut Records, big: bool, idx: [usize; 3]) {
        if let Some((stride, rel)) = recs.fixed() {
            let (o, [x, y, z]) = (idx.map(|j| rel[j]), &self.0);
            encode_fixed(&mut recs.buf, stride, o, big, [x, y, z]);
            return;
        }
        for (k, v) in self.0.iter().enumerate() {
            for (i, &c) in v.iter().enumerate() {
                let p = recs.pos(i, idx[k]);
                c.put(&mut recs.buf[p..], big);
            }
        }
    }
}

/// Whether a triple's offsets are consecutive (x y z, nx ny nz side by side, as in
/// nearly every file): then a record's three values are one slice of constant length, one
/// bounds check instead of six.
fn consecutive<V>(o: [usize; 3]) -> bool {
    o[1] == o[0] + size_of::<V>() && o[2] == o[1] + size_of::<V>()
}

/// The bytes of value `k` of the triple at offsets `o` in record `r`; with `SEQ`
/// ([`consecutive`]) a slice of constant length whose indexing the compiler checks once.
#[inline(always)]
fn field<V, const SEQ: bool>(r: &[u8], o: [usize; 3], k: usize) -> &[u8] {
    let s = size_of::<V>();
    if SEQ { &r[o[0]..][..3 * s][k * s..][..s] } else { &r[o[k]..][..s] }
}

/// [`field`], writable.
#[inline(always)]
fn field_mut<V, const SEQ: bool>(r: &mut [u8], o: [usize; 3], k: usize) -> &mut [u8] {
    let s = size_of::<V>();
    if SEQ { &mut r[o[0]..][..3 * s][k * s..][..s] } else { &mut r[o[k]..][..s] }
}

/// Decodes the triple at offsets `o` of every fixed-size record in `buf` into `x`, `y`,
/// `z`; whether all were finite.
fn decode_fixed<V: PlyCoord>(
    buf: &[u8],
    stride: usize,
    o: [usize; 3],
    big: bool,
    v: [&mut [V]; 3],
) -> bool {
    /// The byte order and the layout are constants here and the finite test an OR of
    /// integer bits, so the loop has no branch but its own and one bounds check (a
    /// byte-order flag read in the loop and a max-reduction of magnitudes, compiled to
    /// branches, took 34 instructions a record against 21 with six checks; callgrind).
    #[inline(always)]
    fn run<V: PlyCoord, const BIG: bool, const SEQ: bool>(
        buf: &[u8],
        stride: usize,
        o: [usize; 3],
        [x, y, z]: [&mut [V]; 3],
    ) -> bool {
        let mut bad = 0;
        for (((r, x), y), z) in buf.chunks_exact(stride).zip(x).zip(y).zip(z) {
            let a = V::read(field::<V, SEQ>(r, o, 0), BIG);
            let b = V::read(field::<V, SEQ>(r, o, 1), BIG);
            let c = V::read(field::<V, SEQ>(r, o, 2), BIG);
            bad |= a.non_finite() | b.non_finite() | c.non_finite();
            (*x, *y, *z) = (a, b, c);
        }
        bad == 0
    }
    match (big, consecutive::<V>(o)) {
        (false, true) => run::<V, false, true>(buf, stride, o, v),
        (false, false) => run::<V, false, false>(buf, stride, o, v),
        (true, true) => run::<V, true, true>(buf, stride, o, v),
        (true, false) => run::<V, true, false>(buf, stride, o, v),
    }
}

/// Encodes `x`, `y`, `z` back at offsets `o` of every fixed-size record in `buf`.
fn encode_fixed<V: PlyCoord>(
    buf: &mut [u8],
    stride: usize,
    o: [usize; 3],
    big: bool,
    v: [&[V]; 3],
) {
    #[inline(always)]
    fn run<V: PlyCoord, const BIG: bool, const SEQ: bool>(
        buf: &mut [u8],
        stride: usize,
        o: [usize; 3],
        [x, y, z]: [&[V]; 3],
    ) {
        for (((r, x), y), z) in buf.chunks_exact_mut(stride).zip(x).zip(y).zip(z) {
            x.put(field_mut::<V, SEQ>(r, o, 0), BIG);
            y.put(field_mut::<V, SEQ>(r, o, 1), BIG);
            z.put(field_mut::<V, SEQ>(r, o, 2), BIG);
        }
    }
    match (big, consecutive::<V>(o)) {
        (false, true) => run::<V, false, true>(buf, stride, o, v),
        (false, false) => run::<V, false, false>(buf, stride, o, v),
        (true, true) => run::<V, true, true>(buf, stride, o, v),
        (true, false) => run::<V, true, false>(buf, stride, o, v),
    }
}

/// Rewrites a PLY file with positions and normals transformed; returns the vertex count.
pub(crate) fn transform(job: &Job<'_>, file: File) -> Result<u64> {
    let (input, temp, t, chunk) = (job.input, job.temp, job.t, job.chunk);
    let f = File::open(input).map_err(|e| Error::io("opening", e))?;
    let mut r = BufReader::with_capacity(1 << 16, f);
    let h = Header::read(&mut r)?;
    let vertex = vertex_element(&h)?;
    let plan = plan(vertex)?;
    let time = match t.time_field() {
        None => None,
        Some(name) => Some(time_property(vertex, name)?),
    };
    let mut w = output::buffered(file);
    let werr = |e| Error::io(format!("writing {}", temp.display()), e);
    w.write_all(&h.raw).map_err(werr)?;
    let mut body = Body::new(r, h.encoding, h.raw.len() as u64, h.lines);
    let mut recs = Records::default();
    for el in &h.elements {
        if el.name != "vertex" {
            body.copy(el, &mut w, &mut recs, chunk)?;
            continue;
        }
        let normal_ty = plan.normals.map(|n| n.1);
        match (plan.ty, normal_ty) {
            (Scalar::F32, None | Some(Scalar::F32)) => {
                rewrite_vertices::<f32, f32>(job, &mut body, el, &plan, time, &mut w)
            }
            (Scalar::F32, _) => {
                rewrite_vertices::<f32, f64>(job, &mut body, el, &plan, time, &mut w)
            }
            (_, None | Some(Scalar::F64)) => {
                rewrite_vertices::<f64, f64>(job, &mut body, el, &plan, time, &mut w)
            }
            _ => rewrite_vertices::<f64, f32>(job, &mut body, el, &plan, time, &mut w),
        }?;
    }
    body.expect_end()?;
    output::finish(w, temp)?;
    Ok(vertex.count)
}

/// The vertex property a timed transform takes its times from (any scalar type, matched
/// case-insensitively): its index and type.
fn time_property(vertex: &Element, name: &str) -> Result<(usize, Scalar)> {
    let found =
        vertex.props.iter().position(|p| p.count.is_none() && p.name.eq_ignore_ascii_case(name));
    found.map(|j| (j, vertex.props[j].ty)).ok_or_else(|| {
        let names: Vec<&str> = vertex.props.iter().map(|p| p.name.as_str()).collect();
        Error::new(
            ErrorKind::InvalidArgument,
            format!(
                "no vertex property `{name}` to take times from; the vertex properties are {} \
                 (choose one with --time-field)",
                names.join(", ")
            ),
        )
    })
}

/// Rewrites the vertex element: fixed-size binary records the file holds in full go
/// through the positional pass ([`fixed_vertices`]); lists, ascii, timed transforms and
/// short files (whose error the pipeline words) through the pipeline ([`vertices`]).
fn rewrite_vertices<T: PlyCoord, U: PlyCoord>(
    job: &Job<'_>,
    body: &mut Body<BufReader<File>>,
    el: &Element,
    plan: &VertexPlan,
    time: Option<(usize, Scalar)>,
    w: &mut BufWriter<File>,
) -> Result<()> {
    let stride = el.fixed_size().filter(|&s| {
        let len = el.count.checked_mul(s as u64);
        let held = body.file().metadata().ok().map(|m| m.len().saturating_sub(body.pos));
        s > 0
            && POSITIONAL
            && time.is_none()
            && body.encoding != Encoding::Ascii
            && matches!((len, held), (Some(len), Some(held)) if len <= held)
    });
    match stride {
        Some(stride) => fixed_vertices::<T, U>(job, body, el, plan, w, stride),
        None => vertices::<T, U>(body, el, plan, time, w, job.t, job.chunk, job.progress),
    }
}

/// The vertex element as fixed-size binary records, through the positional pass shared
/// with LAS ([`Job::rewrite_fixed`]): every worker reads, transforms and writes parts of
/// its own, in place in the output (whose earlier bytes are the input's, so the records sit
/// at the same offset); the reader and the writer are then moved past the element.
fn fixed_vertices<T: PlyCoord, U: PlyCoord>(
    job: &Job<'_>,
    body: &mut Body<BufReader<File>>,
    el: &Element,
    plan: &VertexPlan,
    w: &mut BufWriter<File>,
    stride: usize,
) -> Result<()> {
    let werr = |e| Error::io(format!("writing {}", job.temp.display()), e);
    w.flush().map_err(werr)?;
    let to = w.stream_position().map_err(werr)?;
    let from = body.pos;
    let len = el.count * stride as u64;
    let rel: Vec<usize> = el
        .props
        .iter()
        .scan(0, |o, p| {
            let at = *o;
            *o += p.ty.size();
            Some(at)
        })
        .collect();
    let big = body.encoding == Encoding::BinaryBe;
    let recs = FixedRecords {
        input: body.file(),
        from,
        output: w.get_ref(),
        to,
        len: stride as u64,
        count: el.count,
    };
    let part = |(sp, sn): &mut (Soa<T>, Soa<U>), first: u64, buf: &mut [u8]| {
        fixed_part::<T, U>(job.t, buf, stride, &rel, plan, big, first, sp, sn).map_err(|e| {
            match point_index(&e) {
                Some(p) => e.context(format_args!("byte {}", from + p * stride as u64)),
                None => e,
            }
        })
    };
    job.rewrite_fixed(&recs, || (Soa::new(), Soa::new()), part)?;
    body.skip(len)?;
    w.seek(SeekFrom::Start(to + len)).map_err(werr)?;
    Ok(())
}

/// Rewrites the vertex element in a three-stage pipeline, so reading the next chunk and
/// writing the previous one overlap the transform of the current one: a reader thread fills
/// record buffers, this thread transforms them in place, a writer thread drains them and
/// hands them back. Three buffers circulate, so memory stays at three chunks.
#[allow(clippy::too_many_arguments)]
fn vertices<T: PlyCoord, U: PlyCoord>(
    body: &mut Body<BufReader<File>>,
    el: &Element,
    plan: &VertexPlan,
    time: Option<(usize, Scalar)>,
    w: &mut (impl Write + Send),
    t: &dyn ChunkTransform,
    chunk: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<()> {
    use std::sync::mpsc::sync_channel;
    let enc = body.encoding;
    let big = enc == Encoding::BinaryBe;
    let (mut pos, mut nrm) = (Soa::<T>::new(), Soa::<U>::new());
    // A timed transform's times and the f64 arrays it is called with.
    let (mut times, mut wide) = (Vec::new(), [Vec::new(), Vec::new(), Vec::new()]);
    let lost = || Error::new(ErrorKind::Io, "a reader or writer thread stopped unexpectedly");
    std::thread::scope(|sc| {
        let (full_tx, full_rx) = sync_channel::<Result<(u64, Records)>>(1);
        let (free_tx, free_rx) = sync_channel::<Records>(3);
        let (out_tx, out_rx) = sync_channel::<Records>(1);
        for _ in 0..3 {
            let _ = free_tx.send(Records::default());
        }
        let reader = sc.spawn(move || {
            let mut done = 0u64;
            while done < el.count {
                let Ok(mut recs) = free_rx.recv() else { return };
                let n = (el.count - done).min(chunk as u64) as usize;
                let r = body.read(el, done, n, &mut recs);
                let failed = r.is_err();
                if full_tx.send(r.map(|()| (done, recs))).is_err() || failed {
                    return;
                }
                done += n as u64;
            }
        });
        let writer = sc.spawn(move || -> Result<()> {
            for recs in out_rx {
                w.write_all(&recs.buf).map_err(|e| Error::io("writing the output", e))?;
                let _ = free_tx.send(recs);
            }
            Ok(())
        });
        let mut result = Ok(());
        for item in full_rx.iter() {
            let (done, mut recs) = match item {
                Ok(v) => v,
                Err(e) => {
                    result = Err(e);
                    break;
                }
            };
            let mut step = || -> Result<()> {
                pos.gather(&recs, enc, plan.pos);
                if let Some((j, ty)) = time {
                    times.clear();
                    times.extend((0..recs.n).map(|i| body::value(&recs, enc, ty, i, j)));
                }
                let r = match time {
                    None => pos.apply(t, false, done),
                    Some(_) => pos.apply_timed(t, false, done, &times, &mut wide),
                };
                r.map_err(|e| locate(e, &recs, done))?;
                if let Some((idx, _)) = plan.normals {
                    nrm.gather(&recs, enc, idx);
                    let r = match time {
                        None => nrm.apply(t, true, done),
                        Some(_) => nrm.apply_timed(t, true, done, &times, &mut wide),
                    };
                    r.map_err(|e| locate(e, &recs, done))?;
                }
                Ok(())
            };
            if let Err(e) = step() {
                result = Err(e);
                break;
            }
            if enc == Encoding::Ascii {
                let mut out = std::mem::take(&mut recs.buf);
                out.clear();
                write_ascii(&recs, &mut out, plan, &pos, &nrm);
                recs.buf = out;
            } else {
                pos.scatter(&mut recs, big, plan.pos);
                if let Some((idx, _)) = plan.normals {
                    nrm.scatter(&mut recs, big, idx);
                }
            }
            let n = recs.n as u64;
            if out_tx.send(recs).is_err() {
                break;
            }
            progress(done + n);
        }
        // Closing the channels lets both threads finish.
        drop(out_tx);
        drop(full_rx);
        let written = writer.join().map_err(|_| lost())?;
        reader.join().map_err(|_| lost())?;
        result.and(written)
    })
}

/// Gathers, transforms and scatters positions (and normals) of the fixed-size records in
/// `buf`, the first being point `base`, through the worker's own arrays.
#[allow(clippy::too_many_arguments)]
fn fixed_part<T: PlyCoord, U: PlyCoord>(
    t: &dyn ChunkTransform,
    buf: &mut [u8],
    stride: usize,
    rel: &[usize],
    plan: &VertexPlan,
    big: bool,
    base: u64,
    sp: &mut Soa<T>,
    sn: &mut Soa<U>,
) -> Result<()> {
    fn triple<V: PlyCoord>(
        t: &dyn ChunkTransform,
        buf: &mut [u8],
        stride: usize,
        o: [usize; 3],
        (normals, big, base): (bool, bool, u64),
        s: &mut Soa<V>,
    ) -> Result<()> {
        let n = buf.len() / stride;
        let [x, y, z] = &mut s.0;
        for v in [&mut *x, &mut *y, &mut *z] {
            v.resize(n, V::ZERO);
        }
        let (x, y, z) = (&mut x[..n], &mut y[..n], &mut z[..n]);
        let finite = decode_fixed(buf, stride, o, big, [x, y, z]);
        if finite {
            // Checked while decoding: only the output needs scanning.
            apply_finite_input(t, normals, base, x, y, z)?;
        } else {
            // The full check names the first non-finite point.
            apply_checked(t, normals, base, x, y, z)?;
        }
        encode_fixed(buf, stride, o, big, [x, y, z].map(|v| &*v));
        Ok(())
    }
    triple::<T>(t, buf, stride, plan.pos.map(|j| rel[j]), (false, big, base), sp)?;
    if let Some((idx, _)) = plan.normals {
        triple::<U>(t, buf, stride, idx.map(|j| rel[j]), (true, big, base), sn)?;
    }
    Ok(())
}

/// Adds the line (ascii) or the byte offset (binary) of the point an error names.
fn locate(e: Error, recs: &Records, base: u64) -> Error {
    let Some(i) = point_index(&e).and_then(|p| p.checked_sub(base)).map(|i| i as usize) else {
        return e;
    };
    if i >= recs.n {
        return e;
    }
    if let Some(l) = recs.line_no.get(i).filter(|_| !recs.lines.is_empty()) {
        e.context(format_args!("line {l}"))
    } else {
        e.context(format_args!("byte {}", recs.offset + recs.pos(i, 0) as u64))
    }
}

/// The point index in a "point N: …" message.
fn point_index(e: &Error) -> Option<u64> {
    e.message().strip_prefix("point ")?.split(':').next()?.parse().ok()
}

fn write_ascii<T: PlyCoord, U: PlyCoord>(
    recs: &Records,
    out: &mut Vec<u8>,
    plan: &VertexPlan,
    pos: &Soa<T>,
    nrm: &Soa<U>,
) {
    // (token index, which array, which component) for the replaced tokens of a record.
    let mut line = String::new();
    for i in 0..recs.n {
        let mut subst: [(usize, u8, usize); 6] = [(usize::MAX, 0, 0); 6];
        for k in 0..3 {
            subst[k] = (recs.pos(i, plan.pos[k]), 0, k);
            if let Some((idx, _)) = plan.normals {
                subst[3 + k] = (recs.pos(i, idx[k]), 1, k);
            }
        }
        line.clear();
        for (ti, &(a, b)) in recs.toks[i].iter().enumerate() {
            if ti > 0 {
                line.push(' ');
            }
            use std::fmt::Write as _;
            match subst.iter().find(|s| s.0 == ti) {
                Some(&(_, 0, k)) => {
                    let _ = write!(line, "{}", pos.0[k][i]);
                }
                Some(&(_, _, k)) => {
                    let _ = write!(line, "{}", nrm.0[k][i]);
                }
                None => line.push_str(&recs.lines[i][a..b]),
            }
        }
        line.push('\n');
        out.extend_from_slice(line.as_bytes());
    }
}
