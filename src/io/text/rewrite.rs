//! The XYZ/CSV rewrite: blocks of lines, parsed and formatted in parallel.
//!
//! A reader thread cuts the file into blocks that end at a line break; each worker takes
//! the next block and parses, transforms and formats it in pieces (again cut at line
//! breaks); a writer thread writes the blocks in file order. Nothing is allocated per line:
//! a piece keeps its coordinates in six arrays and, per point, the byte ranges of the
//! fields it replaces, and the output is the piece's own bytes with those ranges
//! substituted. The common line is read in place from its first byte to its line break
//! ([`LineParser::parse_fast`]); anything else goes through the general per-line path.

use super::parse_err;
use crate::io::job::Job;
use crate::io::output;
use crate::io::transform::{apply_checked, apply_finite_input};
use crate::{Error, ErrorKind, Result};
use std::fs::File;
use std::io::{BufReader, Read, Write};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};

/// How the fields of a data line are found.
pub(crate) trait LineParser: Sync {
    /// Number of fields replaced per point (3, or 6 with normals).
    fn slots(&self) -> usize;
    /// For a data line (`body` without its terminator), pushes `(start, end, slot)` for
    /// each replaced field, in increasing `start` order, and its value into `v`; returns
    /// false for a comment or blank line. `wide` is set when an XYZ line has more than
    /// five columns. `tail` is the rest of the piece from the start of the line (`body`
    /// is its prefix): number parsing may read ahead into it a word at a time.
    fn parse(
        &self,
        line: u64,
        body: &str,
        tail: &[u8],
        reps: &mut Vec<(u32, u32, u8)>,
        v: &mut [f64; 6],
        wide: &mut bool,
    ) -> Result<bool>;
    /// The common data line, read in place: when the line starting at `at` in `text` is
    /// plain enough, pushes its `(start, end, slot)` replacements (offsets within `text`)
    /// and values as [`Self::parse`] would and returns where the next line starts. `None`
    /// (anything else: comments, odd spacing, numbers beyond the fast path, errors, the
    /// piece's last line without its line break) sends the line to [`Self::parse`];
    /// what was pushed is then dropped.
    fn parse_fast(
        &self,
        text: &PieceText<'_>,
        at: usize,
        reps: &mut Vec<(u32, u32, u8)>,
        v: &mut [f64; 6],
        wide: &mut bool,
    ) -> Option<usize>;
}

/// A piece's bytes, UTF-8 (checked before parsing), and the same as `&str` made on first
/// use: std's float parser, which reads the numbers beyond the fast path, takes a `&str`,
/// and a piece of f32 data never needs it. One check of the whole piece costs less than
/// `str::from_utf8` on each token (≈ 40 instructions a 20-byte token: callgrind).
pub(crate) struct PieceText<'a> {
    pub(crate) bytes: &'a [u8],
    text: std::cell::OnceCell<Option<&'a str>>,
}

impl<'a> PieceText<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, text: std::cell::OnceCell::new() }
    }

    /// The piece as text (`None` only if it were not UTF-8).
    pub(crate) fn str(&self) -> Option<&'a str> {
        *self.text.get_or_init(|| std::str::from_utf8(self.bytes).ok())
    }
}

/// One piece of a block, parsed.
#[derive(Default)]
struct Piece {
    v: [Vec<f64>; 6],
    /// Per point, `slots` replacements (byte ranges within the piece).
    reps: Vec<(u32, u32, u8)>,
    /// Line of each point, relative to the piece's first line (for error messages).
    lines: Vec<u32>,
    wide: bool,
    /// Whether the general path read a NaN or an infinity (the fast path reads only
    /// finite numbers): only then is the input scanned before the transform.
    nonfinite: bool,
    /// Numbers formatted outside the output first (std's, for `{:e}` and `{:.N}`).
    scratch: Vec<u8>,
}

/// Splits `b` into ranges of about `step` bytes, each ending just after a line break (the
/// last at the end of `b`).
fn split_lines(b: &[u8], step: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
    let step = step.max(1);
    let mut start = 0;
    std::iter::from_fn(move || {
        if start >= b.len() {
            return None;
        }
        let mut end = (start + step).min(b.len());
        if end < b.len() {
            end = memchr::memchr(b'\n', &b[end..]).map_or(b.len(), |p| end + p + 1);
        }
        let r = (start, end);
        start = end;
        Some(r)
    })
}

fn count_lines(b: &[u8]) -> u64 {
    // Byte-wide partial sums (at most 192 per lane, no overflow) vectorize to a compare and
    // a subtract per 16 bytes, and a chunk of a multiple of 64 bytes leaves no scalar tail
    // per chunk (with 255-byte chunks, 15 bytes of each went a byte at a time: callgrind,
    // 0.59 instructions a byte against 0.18). A plain `filter().count()` widens every byte
    // to 64 bits first.
    b.chunks(192)
        .map(|c| u64::from(c.iter().map(|&x| u8::from(x == b'\n')).fold(0u8, u8::wrapping_add)))
        .sum()
}

/// Whether every byte of `b` is ASCII: an OR over 16-byte columns (a load and an OR per 16
/// bytes), then one test. Most text files are ASCII, and checking that costs a tenth of
/// what `str::from_utf8` spends on them (callgrind: 0.04 against 0.44 instructions a byte).
fn is_ascii(b: &[u8]) -> bool {
    const LANES: usize = 16;
    let mut cols = b.chunks_exact(LANES);
    let mut acc = [0u8; LANES];
    for c in &mut cols {
        for (a, &x) in acc.iter_mut().zip(c) {
            *a |= x;
        }
    }
    let tail = cols.remainder().iter().fold(0, |a, &x| a | x);
    acc.iter().fold(tail, |a, &x| a | x) < 0x80
}

/// Parses one piece whose first line is `first_line` (1-based) into `out` (cleared
/// first); returns the number of lines.
fn parse_piece<P: LineParser + ?Sized>(
    p: &P,
    text: &[u8],
    first_line: u64,
    out: &mut Piece,
) -> Result<u64> {
    // Pure ASCII is UTF-8; anything else is checked in full, so that every line either
    // path reads below is valid UTF-8.
    if !is_ascii(text) {
        std::str::from_utf8(text).map_err(|e| {
            parse_err(first_line + count_lines(&text[..e.valid_up_to()]), "not UTF-8 text")
        })?;
    }
    let bytes = text;
    let piece = PieceText::new(bytes);
    out.v.iter_mut().for_each(Vec::clear);
    out.reps.clear();
    out.lines.clear();
    out.wide = false;
    out.nonfinite = false;
    let slots = p.slots();
    let mut vals = [0.0; 6];
    let mut at = 0usize;
    let mut local = 0u32;
    while at < bytes.len() {
        let before = out.reps.len();
        // The common line, read in place up to its end: no search for the line end first.
        let next = match p.parse_fast(&piece, at, &mut out.reps, &mut vals, &mut out.wide) {
            Some(next) => next,
            None => {
                out.reps.truncate(before);
                // The memchr crate's SIMD search: std's line splitting went a word at a time.
                let end = memchr::memchr(b'\n', &bytes[at..]).map_or(bytes.len(), |i| at + i + 1);
                // Valid UTF-8 (checked above), cut at line breaks: this cannot fail.
                let Ok(raw) = std::str::from_utf8(&bytes[at..end]) else {
                    return Err(parse_err(first_line + u64::from(local), "not UTF-8 text"));
                };
                // The terminator, without a per-character pattern: "\n", "\r\n" (and any
                // "\r"s).
                let mut blen = raw.len();
                while blen > 0 && matches!(raw.as_bytes()[blen - 1], b'\n' | b'\r') {
                    blen -= 1;
                }
                let ln = first_line + u64::from(local);
                if !p.parse(
                    ln,
                    &raw[..blen],
                    &bytes[at..],
                    &mut out.reps,
                    &mut vals,
                    &mut out.wide,
                )? {
                    local += 1;
                    at = end;
                    continue;
                }
                for r in &mut out.reps[before..] {
                    r.0 += at as u32;
                    r.1 += at as u32;
                }
                out.nonfinite |= !vals[..slots].iter().all(|x| x.is_finite());
                end
            }
        };
        for (v, &x) in out.v.iter_mut().zip(&vals).take(slots) {
            v.push(x);
        }
        out.lines.push(local);
        local += 1;
        at = next;
    }
    Ok(u64::from(local))
}

/// `out[at..]`, at least `n` bytes long: `out` only ever grows (its length is its
/// high-water mark, not its content), so a recycled buffer is written in place, with no
/// capacity check, zeroing or page fault per value.
#[inline(always)]
fn room(out: &mut Vec<u8>, at: usize, n: usize) -> &mut [u8] {
    if out.len() < at + n {
        out.resize((at + n).max(2 * out.len()), 0);
    }
    &mut out[at..]
}

/// The most bytes [`put`] writes in place for one number: the length of zmij's buffer,
/// which the text it returns lies in ("-0.000012345678901234567" is that long).
const NUM_MAX: usize = 24;

/// Copies `s` to the front of `o` (at least `s.len()` bytes) with fixed-size moves, where
/// `copy_from_slice` of a variable length calls `memcpy`: two overlapping copies of the
/// first and the last 16 (or 32, 8, 4) bytes, three bytes for the shortest; `memcpy` only
/// above 64 bytes (a long carried field).
#[inline(always)]
fn copy_short(o: &mut [u8], s: &[u8]) {
    let n = s.len();
    match n {
        // First the length of most shortest f64 digits (16 to 19 bytes).
        16..=32 => copy_ends::<16>(o, s),
        33..=64 => copy_ends::<32>(o, s),
        8..=15 => copy_ends::<8>(o, s),
        4..=7 => copy_ends::<4>(o, s),
        1..=3 => {
            o[0] = s[0];
            o[n / 2] = s[n / 2];
            o[n - 1] = s[n - 1];
        }
        0 => {}
        _ => o[..n].copy_from_slice(s),
    }
}

/// The first and the last `K` bytes of `s` (`K ≤ s.len() ≤ 2K`) to the same places of `o`:
/// two fixed-size moves that overlap in the middle and cover all of `s`.
#[inline(always)]
fn copy_ends<const K: usize>(o: &mut [u8], s: &[u8]) {
    let n = s.len();
    o[..K].copy_from_slice(&s[..K]);
    o[n - K..n].copy_from_slice(&s[n - K..]);
}

/// Writes `v` at `out[at..]` and returns its length: the shortest digits that read back to
/// `v` (std's `{}` in the everyday range, `{:e}` outside it, as [`super::push_f64`]) or
/// `precision` decimals. The caller has made room for [`NUM_MAX`] bytes at `at` and for
/// `rest` bytes after them: the number written outside the everyday range (into
/// `scratch` first) makes room for its own length and `rest` again.
#[inline(always)]
fn put(
    out: &mut Vec<u8>,
    at: usize,
    v: f64,
    precision: Option<u8>,
    buf: &mut zmij::Buffer,
    scratch: &mut Vec<u8>,
    rest: usize,
) -> usize {
    // `|v| == 0 || 1e-5 <= |v| < 1e16` on the bits (the order of non-negative doubles is
    // that of their bits; NaN lies above infinity): one subtraction and compare.
    const LO: u64 = 1e-5f64.to_bits();
    const HI: u64 = 1e16f64.to_bits();
    let a = v.abs().to_bits();
    if precision.is_none() && (a == 0 || a.wrapping_sub(LO) < HI - LO) {
        // zmij writes fixed notation exactly when the first digit's decimal exponent is in
        // -5..=15 (its `FIXED_DEC_EXP` for f64), which for shortest digits is this range of
        // values: no scan for an 'e' is needed.
        let s = buf.format_finite(v).as_bytes();
        debug_assert!(!s.contains(&b'e'), "{v}");
        // zmij writes "11.0" where std writes "11".
        let s = s.strip_suffix(b".0").unwrap_or(s);
        copy_short(&mut out[at..at + s.len()], s);
        return s.len();
    }
    put_other(out, at, v, precision, scratch, rest)
}

/// [`put`] for `--precision` and for numbers outside the everyday range: std's `{:e}` or
/// [`super::number::push_fixed`], through `scratch`.
#[inline(never)]
fn put_other(
    out: &mut Vec<u8>,
    at: usize,
    v: f64,
    precision: Option<u8>,
    scratch: &mut Vec<u8>,
    rest: usize,
) -> usize {
    scratch.clear();
    match precision {
        Some(p) => super::number::push_fixed(scratch, v, p),
        None => {
            let _ = write!(scratch, "{v:e}");
        }
    }
    let n = scratch.len();
    copy_short(room(out, at, n + rest), scratch);
    n
}

/// A piece's error: the error (its point numbered within the piece) and the line of that
/// point, made file-wide by [`file_error`] once the points before the piece are counted.
type PieceError = (Error, Option<u64>);

/// Transforms a parsed piece and formats it into `out` from `*pos` on (see [`room`]),
/// moving `*pos` to the end.
fn finish_piece(
    job: &Job<'_>,
    p: &mut Piece,
    text: &[u8],
    slots: usize,
    first_line: u64,
    out: &mut Vec<u8>,
    pos: &mut usize,
) -> std::result::Result<(), PieceError> {
    {
        let [x, y, z, nx, ny, nz] = &mut p.v;
        let apply = if p.nonfinite { apply_checked } else { apply_finite_input };
        let r = apply(job.t, false, 0, x, y, z)
            .and_then(|()| if slots == 6 { apply(job.t, true, 0, nx, ny, nz) } else { Ok(()) });
        if let Err(e) = r {
            let line = point_of(&e)
                .and_then(|i| p.lines.get(i as usize))
                .map(|&l| first_line + u64::from(l));
            return Err((e, line));
        }
    }
    let mut buf = zmij::Buffer::new();
    let mut at = *pos;
    // Room for the whole piece at once: its own bytes, each replaced field grown to at
    // most NUM_MAX bytes (numbers beyond that make their own room, `put_other`).
    let bound = text.len() + p.reps.len() * NUM_MAX;
    room(out, at, bound);
    let mut last = 0usize;
    for (i, reps) in p.reps.chunks_exact(slots).enumerate() {
        for &(a, b, slot) in reps {
            // Mostly one separator byte: a store, not a call to memcpy.
            match &text[last..a as usize] {
                &[c] => out[at] = c,
                gap => copy_short(&mut out[at..], gap),
            }
            at += a as usize - last;
            let v = p.v[usize::from(slot)][i];
            // `--precision` is of x y z (slots 0–2); rotated normals keep every digit.
            let prec = if slot < 3 { job.precision } else { None };
            at += put(out, at, v, prec, &mut buf, &mut p.scratch, bound);
            last = b as usize;
        }
    }
    let rest = &text[last..];
    copy_short(&mut out[at..], rest);
    *pos = at + rest.len();
    Ok(())
}

/// The point number an error of the seam starts with ("point 12: ...").
fn point_of(e: &Error) -> Option<u64> {
    e.message().strip_prefix("point ")?.split(':').next()?.parse().ok()
}

/// A seam error with its point renumbered: `base` points came before the numbered ones.
fn renumber(e: Error, base: u64) -> Error {
    match point_of(&e) {
        Some(i) if base > 0 => {
            let rest = &e.message()[format!("point {i}").len()..];
            Error::new(e.kind(), format!("point {}{rest}", base + i))
        }
        _ => e,
    }
}

/// A block's error as the user sees it: the point numbered in the file (`base` points came
/// before the block), prefixed with its line.
fn file_error((e, line): PieceError, base: u64) -> Error {
    let e = renumber(e, base);
    match line {
        Some(l) => e.context(format_args!("line {l}")),
        None => e,
    }
}

/// Block size: about `chunk` short lines, between 256 KiB and 16 MiB, and no more than
/// keeps the `slots` blocks in flight (each its raw bytes and about twice that formatted)
/// within 24 MiB, whatever the number of threads: 1.5 MiB each by default on two threads.
fn block_bytes(chunk: usize, slots: usize) -> usize {
    chunk.saturating_mul(24).min((24 << 20) / (3 * slots.max(1))).clamp(1 << 18, 16 << 20)
}

/// Bytes a worker parses and formats in one go within its block: the piece's coordinate
/// arrays and replacement list stay in the core's own caches.
const PIECE_BYTES: usize = 64 << 10;

/// One block on its way from the reader through a worker to the writer, recycled: its
/// buffers keep their pages (no faults, no zeroing) from one block to the next.
#[derive(Default)]
struct Slot {
    /// The raw block in `input[..len]` (`input` stays at full size: no re-zeroing).
    input: Vec<u8>,
    len: usize,
    /// File line number of the block's first line.
    first_line: u64,
    /// The formatted block in `out[..out_len]` (`out` keeps its high-water length).
    out: Vec<u8>,
    out_len: usize,
    /// What the worker (or the reader) made of it: points and whether any XYZ line was
    /// wide, or the error (its point numbered within the block).
    result: Option<std::result::Result<(u64, bool), PieceError>>,
}

/// Parses, transforms and formats one block into `slot.out`, a piece at a time.
fn work_block<P: LineParser + ?Sized>(
    job: &Job<'_>,
    p: &P,
    slot: &mut Slot,
    pc: &mut Piece,
) -> std::result::Result<(u64, bool), PieceError> {
    job.check_interrupted().map_err(|e| (e, None))?;
    let b = &slot.input[..slot.len];
    let slots = p.slots();
    slot.out_len = 0;
    // Room for the usual output at once (shortest f64 digits of f32 input are about twice
    // as long as the input's), so that `room` seldom grows the buffer.
    if slot.out.len() < 2 * slot.len + 64 {
        slot.out.resize(2 * slot.len + 64, 0);
    }
    let (mut points, mut wide, mut line) = (0u64, false, slot.first_line);
    for (a, e) in split_lines(b, PIECE_BYTES) {
        let text = &b[a..e];
        let lines = parse_piece(p, text, line, pc).map_err(|e| (e, None))?;
        finish_piece(job, pc, text, slots, line, &mut slot.out, &mut slot.out_len)
            .map_err(|(e, l)| (renumber(e, points), l))?;
        points += pc.lines.len() as u64;
        wide |= pc.wide;
        line += lines;
    }
    Ok((points, wide))
}

/// Rewrites the rest of `r` (whose next line is `line + 1`) after `head` was written;
/// returns the point count and whether any XYZ line had more than five columns.
///
/// A reader thread fills blocks (each ending after a line break) and numbers their lines;
/// `threads` workers each take the next block and parse, transform and format all of it;
/// a writer thread writes the blocks in file order and hands their buffers back to the
/// reader. There is no barrier between blocks: a worker that finishes takes the next
/// block at once, whatever the other is doing.
pub(crate) fn rewrite<P: LineParser>(
    job: &Job<'_>,
    r: BufReader<File>,
    line: u64,
    head: &[u8],
    file: File,
    p: &P,
) -> Result<(u64, bool)> {
    let mut w = output::buffered(file);
    let werr = |e| Error::io(format!("writing {}", job.temp.display()), e);
    w.write_all(head).map_err(werr)?;
    let threads = rayon::current_num_threads().max(1);
    let nslots = threads + 3;
    let block = block_bytes(job.chunk, nslots);
    let (free_tx, free_rx) = sync_channel::<Slot>(nslots);
    for _ in 0..nslots {
        let _ = free_tx.send(Slot::default());
    }
    let (work_tx, work_rx) = sync_channel::<(u64, Slot)>(nslots);
    let (done_tx, done_rx) = sync_channel::<(u64, Slot)>(nslots);
    let work_rx = std::sync::Mutex::new(work_rx);
    std::thread::scope(|s| {
        let read_done = done_tx.clone();
        let reader = s.spawn(move || read_blocks(r, line, block, &free_rx, &work_tx, &read_done));
        let writer = s.spawn(move || -> Result<(BufWriter, u64, bool)> {
            // Blocks come back in any order; `held[k]` is block `next + k`.
            let mut held: std::collections::VecDeque<Option<Slot>> = Default::default();
            let (mut next, mut done, mut wide) = (0u64, 0u64, false);
            for (seq, slot) in done_rx {
                let k = (seq - next) as usize;
                if held.len() <= k {
                    held.resize_with(k + 1, || None);
                }
                held[k] = Some(slot);
                while let Some(Some(_)) = held.front() {
                    let Some(Some(slot)) = held.pop_front() else { unreachable!() };
                    next += 1;
                    match slot.result {
                        Some(Ok((n, wd))) => {
                            w.write_all(&slot.out[..slot.out_len]).map_err(werr)?;
                            done += n;
                            wide |= wd;
                            (job.progress)(done);
                        }
                        Some(Err(e)) => return Err(file_error(e, done)),
                        None => return Err(Error::new(ErrorKind::Io, "a block was lost")),
                    }
                    let _ = free_tx.send(Slot { result: None, ..slot });
                }
            }
            Ok((w, done, wide))
        });
        // The workers: rayon tasks on the caller's pool (the caller runs one of them while
        // it waits), so `--threads` sets their number and nested parallel calls stay in it.
        rayon::scope(|sc| {
            for _ in 0..threads {
                let (work_rx, done_tx) = (&work_rx, done_tx.clone());
                sc.spawn(move |_| {
                    let mut pc = Piece::default();
                    loop {
                        let next =
                            work_rx.lock().map_err(|_| ()).and_then(|rx| rx.recv().map_err(|_| ()));
                        let Ok((seq, mut slot)) = next else { return };
                        slot.result = Some(work_block(job, p, &mut slot, &mut pc));
                        if done_tx.send((seq, slot)).is_err() {
                            return;
                        }
                    }
                });
            }
        });
        drop(done_tx);
        let w = writer.join().map_err(|_| Error::new(ErrorKind::Io, "writer thread failed"));
        // Joined by hand, not by the scope's end: the scope waits only for the closure,
        // while `join` waits for the thread itself to exit, thread-local destructors
        // included, so no per-thread allocation outlives the call (LeakSanitizer saw
        // 32-byte thread-exit records of a reader still exiting).
        let _ = reader.join();
        let (w, done, wide) = w??;
        output::finish(w, job.temp)?;
        Ok((done, wide))
    })
}

/// The reader: fills free slots with blocks that end after a line break (the rest of a
/// line waits for the next block), numbers them, and sends them to the workers; a read
/// error goes straight to the writer, in its place in the order.
fn read_blocks(
    r: BufReader<File>,
    line: u64,
    block: usize,
    free: &Receiver<Slot>,
    work: &SyncSender<(u64, Slot)>,
    done: &SyncSender<(u64, Slot)>,
) {
    // What the header reader had buffered, then the file itself: reading through the
    // BufReader would copy every byte once more.
    let mut carry: Vec<u8> = r.buffer().to_vec();
    let mut r = r.into_inner();
    let mut next_line = line + 1;
    let mut seq = 0u64;
    let mut eof = false;
    while !eof {
        let Ok(mut slot) = free.recv() else { return };
        // The start of a line left from the last block, then reads for the rest.
        let keep = carry.len();
        let size = (keep + block.max(1 << 16)).max(slot.input.len());
        slot.input.resize(size, 0);
        slot.input[..keep].copy_from_slice(&carry);
        carry.clear();
        let mut got = keep;
        loop {
            if got == slot.input.len() {
                // One line longer than the block: keep reading it.
                match memchr::memrchr(b'\n', &slot.input[..got]) {
                    Some(_) => break,
                    None => slot.input.resize(2 * got, 0),
                }
            }
            match r.read(&mut slot.input[got..]) {
                Ok(0) => {
                    eof = true;
                    break;
                }
                Ok(k) => got += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    slot.result = Some(Err((Error::io("reading", e), None)));
                    let _ = done.send((seq, slot));
                    return;
                }
            }
        }
        let len = if eof {
            got
        } else {
            let cut = memchr::memrchr(b'\n', &slot.input[..got]).map_or(got, |c| c + 1);
            carry.extend_from_slice(&slot.input[cut..got]);
            cut
        };
        if len == 0 {
            return;
        }
        slot.len = len;
        slot.first_line = next_line;
        next_line += count_lines(&slot.input[..len]);
        if work.send((seq, slot)).is_err() {
            return;
        }
        seq += 1;
    }
}

type BufWriter = std::io::BufWriter<File>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_scans_agree_with_the_plain_loops() {
        // Lengths around the 16-byte columns and 192-byte chunks, a line break or a
        // non-ASCII byte at every position.
        for n in [0, 1, 15, 16, 17, 191, 192, 193, 400, 1000] {
            for at in 0..n {
                let mut b: Vec<u8> = (0..n).map(|i| b"0123456789 \n"[i % 12]).collect();
                let lines = b.iter().filter(|&&c| c == b'\n').count() as u64;
                assert_eq!(count_lines(&b), lines, "{n} {at}");
                assert!(is_ascii(&b));
                b[at] = 0x80 | (at as u8);
                assert!(!is_ascii(&b), "{n} {at}");
                b[at] = b'\n';
                assert_eq!(count_lines(&b), b.iter().filter(|&&c| c == b'\n').count() as u64);
            }
        }
        let all_breaks = vec![b'\n'; 1000];
        assert_eq!(count_lines(&all_breaks), 1000);
    }

    #[test]
    fn pieces_that_are_not_ascii_are_checked_as_utf8() {
        let p = super::super::XyzParser;
        let mut pc = Piece::default();
        // UTF-8 beyond ASCII in a carried column goes through as it is.
        let ok = "1 2 3 é\n4 5 6 ü\n".as_bytes();
        assert_eq!(parse_piece(&p, ok, 10, &mut pc).unwrap(), 2);
        assert_eq!(pc.v[2], [3.0, 6.0]);
        // A byte that is not UTF-8 is refused with its line, whichever path would read it.
        for bad in [&b"1 2 3\n4 5 6 \xff\n"[..], b"1 2 3\n4 \xe9 6\n", b"1 2 3\n\xc3"] {
            let e = parse_piece(&p, bad, 10, &mut pc).unwrap_err();
            assert_eq!(e.message(), "line 11: not UTF-8 text", "{bad:?}");
        }
    }

    #[test]
    fn numbers_are_written_in_place_as_std_writes_them() {
        let mut buf = zmij::Buffer::new();
        let mut scratch = Vec::new();
        // A buffer that grows on demand, written at an offset after earlier output.
        let mut out = b"abc".to_vec();
        let mut at = 3;
        let mut want = String::from("abc");
        let vals = [
            0.0,
            -0.0,
            1.0,
            -11.0,
            0.5,
            -0.05704090113854632,
            1e-5,
            9.99e-6,
            1e-7,
            123456.789,
            1e15,
            9.999999999999998e15,
            1e16,
            1e300,
            -5e-324,
            0.1,
            1.0 / 3.0,
            12.5,
            1e21,
        ];
        for &v in &vals {
            for precision in [None, Some(0), Some(3), Some(17), Some(30)] {
                // As `finish_piece` does: room for one number in place, none after it.
                room(&mut out, at, NUM_MAX);
                let n = put(&mut out, at, v, precision, &mut buf, &mut scratch, 0);
                at += n;
                match precision {
                    None => super::super::push_f64(&mut want, v),
                    Some(p) => want.push_str(&format!("{v:.*}", usize::from(p))),
                }
            }
        }
        // 1e300 with 30 decimals is 331 bytes: the buffer grew to take it.
        assert_eq!(std::str::from_utf8(&out[..at]).unwrap(), want);
        // Short numbers and gaps of every length: the overlapping copies (memcpy above 64).
        let digits = "1234567890".repeat(8);
        for k in 0..=80 {
            let s = &digits.as_bytes()[..k];
            let mut o = [b'.'; 96];
            copy_short(&mut o, s);
            assert_eq!(&o[..k], s);
            assert!(o[k..].iter().all(|&c| c == b'.'), "{k}");
        }
    }
}
