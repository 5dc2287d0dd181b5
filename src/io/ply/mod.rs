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

use super::job::Job;
use super::output;
use super::transform::{
    ChunkTransform, Coord, apply_checked, apply_checked_timed, apply_finite_input,
};
use crate::{Error, ErrorKind, Result};
use body::{Body, Records};
use header::{Element, Encoding, Header, Scalar};
use rayon::prelude::*;
use std::fmt::Display;
use std::fs::File;
use std::io::{BufReader, Write};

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
    /// The magnitude bits, compared against [`Self::INF_BITS`]: a max-reduction of these
    /// while decoding says whether every value was finite.
    fn mag_bits(self) -> u64;
    /// The magnitude bits of infinity; anything at or above is inf or NaN.
    const INF_BITS: u64;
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
            fn mag_bits(self) -> u64 {
                u64::from(self.to_bits()) & (u64::MAX >> (65 - 8 * size_of::<$t>()))
            }
            const INF_BITS: u64 = <$t>::INFINITY.to_bits() as u64;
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
            // The hot path: fixed-size binary records, one pass over the buffer.
            let big = enc == Encoding::BinaryBe;
            let o = idx.map(|j| rel[j]);
            let [x, y, z] = &mut self.0;
            let n = recs.buf.len() / stride;
            for v in [&mut *x, &mut *y, &mut *z] {
                v.clear();
                v.resize(n, T::ZERO);
            }
            // Zipped iterators: no capacity or bounds checks in the loop.
            let recs_iter = recs.buf.chunks_exact(stride);
            for (((r, x), y), z) in recs_iter.zip(x.iter_mut()).zip(y.iter_mut()).zip(z.iter_mut())
            {
                *x = T::read(&r[o[0]..], big);
                *y = T::read(&r[o[1]..], big);
                *z = T::read(&r[o[2]..], big);
            }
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
            let o = idx.map(|j| rel[j]);
            let [x, y, z] = &self.0;
            let recs_iter = recs.buf.chunks_exact_mut(stride);
            for (((r, x), y), z) in recs_iter.zip(x).zip(y).zip(z) {
                x.put(&mut r[o[0]..], big);
                y.put(&mut r[o[1]..], big);
                z.put(&mut r[o[2]..], big);
            }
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

/// Rewrites a PLY file with positions and normals transformed; returns the vertex count.
pub(crate) fn transform(job: &Job<'_>, file: File) -> Result<u64> {
    let (input, temp, t, chunk, progress) = (job.input, job.temp, job.t, job.chunk, job.progress);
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
                vertices::<f32, f32>(&mut body, el, &plan, time, &mut w, t, chunk, progress)
            }
            (Scalar::F32, _) => {
                vertices::<f32, f64>(&mut body, el, &plan, time, &mut w, t, chunk, progress)
            }
            (_, None | Some(Scalar::F64)) => {
                vertices::<f64, f64>(&mut body, el, &plan, time, &mut w, t, chunk, progress)
            }
            _ => vertices::<f64, f32>(&mut body, el, &plan, time, &mut w, t, chunk, progress),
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
    // Per-worker arrays of the split path, kept across chunks (no fresh pages per chunk).
    let mut scratch: Vec<(Soa<T>, Soa<U>)> = Vec::new();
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
            let threads = rayon::current_num_threads();
            // Timed transforms take the serial path, which gathers the times too.
            let split = recs.fixed().filter(|_| {
                time.is_none() && enc != Encoding::Ascii && threads > 1 && recs.n >= 1 << 14
            });
            if let Some((stride, rel)) = split {
                // Fixed-size binary records, split between the workers: each gathers,
                // transforms and scatters its own slice of the buffer in place.
                let rel = rel.to_vec();
                let per = recs.n.div_ceil(threads);
                scratch.resize_with(threads, || (Soa::new(), Soa::new()));
                let r: Result<()> = recs
                    .buf
                    .par_chunks_mut(per * stride)
                    .zip(scratch.par_iter_mut())
                    .enumerate()
                    .try_for_each(|(k, (part, (sp, sn)))| {
                        let base = done + (k * per) as u64;
                        fixed_part::<T, U>(t, part, stride, &rel, plan, big, base, sp, sn)
                    });
                if let Err(e) = r {
                    result = Err(locate(e, &recs, done));
                    break;
                }
                let n = recs.n as u64;
                if out_tx.send(recs).is_err() {
                    break;
                }
                progress(done + n);
                continue;
            }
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
        let mut mag = 0u64;
        for (((r, x), y), z) in buf.chunks_exact(stride).zip(&mut *x).zip(&mut *y).zip(&mut *z) {
            *x = V::read(&r[o[0]..], big);
            *y = V::read(&r[o[1]..], big);
            *z = V::read(&r[o[2]..], big);
            mag = mag.max(x.mag_bits()).max(y.mag_bits()).max(z.mag_bits());
        }
        let (x, y, z) = (&mut x[..n], &mut y[..n], &mut z[..n]);
        if mag < V::INF_BITS {
            // Checked while decoding: only the output needs scanning.
            apply_finite_input(t, normals, base, x, y, z)?;
        } else {
            // The full check names the first non-finite point.
            apply_checked(t, normals, base, x, y, z)?;
        }
        for (((r, x), y), z) in buf.chunks_exact_mut(stride).zip(&*x).zip(&*y).zip(&*z) {
            x.put(&mut r[o[0]..], big);
            y.put(&mut r[o[1]..], big);
            z.put(&mut r[o[2]..], big);
        }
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
