//! The XYZ/CSV rewrite: blocks of lines, parsed and formatted in parallel.
//!
//! A reader thread cuts the file into blocks that end at a line break; each block is split
//! into pieces (again at line breaks) that rayon workers parse, transform and format; a
//! writer thread writes the pieces in order. Nothing is allocated per line: a piece keeps
//! its coordinates in six arrays and, per point, the byte ranges of the fields it replaces,
//! and the output is the piece's own bytes with those ranges substituted.

use super::parse_err;
use crate::io::job::Job;
use crate::io::output;
use crate::io::transform::apply_checked;
use crate::{Error, ErrorKind, Result};
use rayon::prelude::*;
use std::fs::File;
use std::io::{BufReader, Read, Write};
use std::sync::mpsc::sync_channel;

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
}

/// Splits `b` into about `n` ranges, each ending just after a line break (the last at the
/// end of `b`).
fn split_lines(b: &[u8], n: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::with_capacity(n);
    let mut start = 0;
    let step = b.len().div_ceil(n.max(1)).max(1);
    while start < b.len() {
        let mut end = (start + step).min(b.len());
        if end < b.len() {
            end = b[end..].iter().position(|&c| c == b'\n').map_or(b.len(), |p| end + p + 1);
        }
        out.push((start, end));
        start = end;
    }
    out
}

fn count_lines(b: &[u8]) -> u64 {
    // Byte-wide partial sums (at most 255 per lane) vectorize to a few instructions per
    // 64 bytes; a plain `filter().count()` widens every byte to 64 bits first.
    b.chunks(255)
        .map(|c| u64::from(c.iter().map(|&x| u8::from(x == b'\n')).fold(0u8, u8::wrapping_add)))
        .sum()
}

/// Parses one piece whose first line is `first_line` (1-based).
fn parse_piece(p: &dyn LineParser, text: &[u8], first_line: u64) -> Result<Piece> {
    let text = std::str::from_utf8(text).map_err(|e| {
        parse_err(first_line + count_lines(&text[..e.valid_up_to()]), "not UTF-8 text")
    })?;
    let mut out = Piece::default();
    let mut vals = [0.0; 6];
    let mut at = 0usize;
    // The memchr crate's SIMD search: std's line splitting went a word at a time.
    let mut start = 0usize;
    let ends = memchr::memchr_iter(b'\n', text.as_bytes())
        .map(|i| i + 1)
        .chain((!text.is_empty() && !text.ends_with('\n')).then_some(text.len()));
    for (local, end) in ends.enumerate() {
        let raw = &text[start..end];
        start = end;
        let local = local as u32;
        // The terminator, without a per-character pattern: "\n", "\r\n" (and any "\r"s).
        let mut blen = raw.len();
        while blen > 0 && matches!(raw.as_bytes()[blen - 1], b'\n' | b'\r') {
            blen -= 1;
        }
        let body = &raw[..blen];
        let before = out.reps.len();
        let ln = first_line + u64::from(local);
        let tail = &text.as_bytes()[at..];
        if p.parse(ln, body, tail, &mut out.reps, &mut vals, &mut out.wide)? {
            for r in &mut out.reps[before..] {
                r.0 += at as u32;
                r.1 += at as u32;
            }
            for (k, v) in out.v.iter_mut().enumerate().take(p.slots()) {
                v.push(vals[k]);
            }
            out.lines.push(local);
        }
        at += raw.len();
    }
    Ok(out)
}

/// Writes `v` as the shortest digits that read back to `v` (std's `{}` in the everyday
/// range, `{:e}` outside it, as [`super::push_f64`]) or with `precision` decimals.
fn put(out: &mut Vec<u8>, v: f64, precision: Option<u8>, buf: &mut zmij::Buffer) {
    if let Some(p) = precision {
        let _ = write!(out, "{v:.*}", usize::from(p));
        return;
    }
    let a = v.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        // zmij writes fixed notation exactly when the first digit's decimal exponent is in
        // -5..=15 (its `FIXED_DEC_EXP` for f64), which for shortest digits is this range of
        // values: no scan for an 'e' is needed.
        let s = buf.format_finite(v).as_bytes();
        debug_assert!(!s.contains(&b'e'), "{v}");
        // zmij writes "11.0" where std writes "11".
        out.extend_from_slice(s.strip_suffix(b".0").unwrap_or(s));
        return;
    }
    let mut s = String::new();
    super::push_f64(&mut s, v);
    out.extend_from_slice(s.as_bytes());
}

/// A piece's error: the error (its point numbered within the piece) and the line of that
/// point, made file-wide by [`file_error`] once the points before the piece are counted.
type PieceError = (Error, Option<u64>);

/// Transforms a parsed piece and formats it into `out` (cleared first).
fn finish_piece(
    job: &Job<'_>,
    p: &mut Piece,
    text: &[u8],
    slots: usize,
    first_line: u64,
    out: &mut Vec<u8>,
) -> std::result::Result<(), PieceError> {
    {
        let [x, y, z, nx, ny, nz] = &mut p.v;
        let r = apply_checked(job.t, false, 0, x, y, z).and_then(|()| {
            if slots == 6 { apply_checked(job.t, true, 0, nx, ny, nz) } else { Ok(()) }
        });
        if let Err(e) = r {
            let line = point_of(&e)
                .and_then(|i| p.lines.get(i as usize))
                .map(|&l| first_line + u64::from(l));
            return Err((e, line));
        }
    }
    out.clear();
    // Shortest f64 digits of rotated f32 input are about twice as long as the input's.
    out.reserve(2 * text.len() + 64);
    let mut buf = zmij::Buffer::new();
    let mut last = 0usize;
    for (i, reps) in p.reps.chunks_exact(slots).enumerate() {
        for &(a, b, slot) in reps {
            // Mostly one separator byte: a push, not a call to memcpy.
            match &text[last..a as usize] {
                [c] => out.push(*c),
                gap => out.extend_from_slice(gap),
            }
            put(out, p.v[usize::from(slot)][i], job.precision, &mut buf);
            last = b as usize;
        }
    }
    out.extend_from_slice(&text[last..]);
    Ok(())
}

/// The point number an error of the seam starts with ("point 12: ...").
fn point_of(e: &Error) -> Option<u64> {
    e.message().strip_prefix("point ")?.split(':').next()?.parse().ok()
}

/// A piece's error as the user sees it: the point numbered in the file (`base` points came
/// before the piece), prefixed with its line.
fn file_error((e, line): PieceError, base: u64) -> Error {
    let e = match point_of(&e) {
        Some(i) if base > 0 => {
            let rest = &e.message()[format!("point {i}").len()..];
            Error::new(e.kind(), format!("point {}{rest}", base + i))
        }
        _ => e,
    };
    match line {
        Some(l) => e.context(format_args!("line {l}")),
        None => e,
    }
}

/// Block size: about `chunk` short lines, between 256 KiB and 16 MiB. About eight blocks
/// (raw, parsed, formatted) are alive at once, so the default stays near 12 MB.
fn block_bytes(chunk: usize) -> usize {
    (chunk.saturating_mul(24)).clamp(1 << 18, 16 << 20)
}

/// Rewrites the rest of `r` (whose next line is `line + 1`) after `head` was written;
/// returns the point count and whether any XYZ line had more than five columns.
pub(crate) fn rewrite(
    job: &Job<'_>,
    r: BufReader<File>,
    line: u64,
    head: &[u8],
    file: File,
    p: &dyn LineParser,
) -> Result<(u64, bool)> {
    let mut w = output::buffered(file);
    let werr = |e| Error::io(format!("writing {}", job.temp.display()), e);
    w.write_all(head).map_err(werr)?;
    let slots = p.slots();
    let threads = rayon::current_num_threads().max(1);
    let block = block_bytes(job.chunk);
    let mut done = 0u64;
    let mut wide = false;
    let (w, result) = std::thread::scope(|s| {
        let (to_work, from_read) = sync_channel::<Result<Vec<u8>>>(1);
        let (blocks_tx, blocks_rx) = sync_channel::<Vec<u8>>(2);
        let (to_write, from_work) = sync_channel::<Vec<Vec<u8>>>(1);
        // Written buffers go back to the workers: no fresh pages (faults, zeroing) per block.
        let (free_tx, free_rx) = sync_channel::<Vec<u8>>(8 * threads);
        let reader = s.spawn(move || {
            // Each block ends after a line break; the rest of a line waits for the next.
            // What the header reader had buffered, then the file itself: reading through
            // the BufReader would copy every byte once more.
            let mut carry: Vec<u8> = r.buffer().to_vec();
            let mut r = r.into_inner();
            loop {
                // A block buffer back from the workers (its pages already faulted in), the
                // start of a line left from the last block, then one read for the rest:
                // `read_to_end` would read in growing steps from 8 KiB.
                let mut b = blocks_rx.try_recv().unwrap_or_default();
                let keep = carry.len();
                let want = block.saturating_sub(keep).max(1 << 16);
                b.resize(keep + want, 0);
                b[..keep].copy_from_slice(&carry);
                carry.clear();
                let mut got = 0;
                while keep + got < b.len() {
                    match r.read(&mut b[keep + got..]) {
                        Ok(0) => break,
                        Ok(k) => got += k,
                        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                        Err(e) => {
                            let _ = to_work.send(Err(Error::io("reading", e)));
                            return;
                        }
                    }
                }
                b.truncate(keep + got);
                if got > 0 {
                    if let Some(cut) = memchr::memrchr(b'\n', &b) {
                        carry.extend_from_slice(&b[cut + 1..]);
                        b.truncate(cut + 1);
                    } else {
                        // One line longer than the block: keep reading it.
                        carry = b;
                        continue;
                    }
                }
                if b.is_empty() {
                    return;
                }
                if to_work.send(Ok(b)).is_err() {
                    return;
                }
            }
        });
        let writer = s.spawn(move || -> Result<BufWriter> {
            for pieces in from_work {
                for b in pieces {
                    w.write_all(&b).map_err(werr)?;
                    let _ = free_tx.try_send(b);
                }
            }
            Ok(w)
        });
        let result = (|| -> Result<()> {
            let mut next_line = line + 1;
            for item in from_read {
                let b = item?;
                let first = next_line;
                job.check_interrupted()?;
                let ranges = if b.len() >= 1 << 18 {
                    split_lines(&b, 4 * threads)
                } else {
                    vec![(0, b.len())]
                };
                let mut firsts = Vec::with_capacity(ranges.len());
                let mut l = first;
                for &(a, e) in &ranges {
                    firsts.push(l);
                    l += count_lines(&b[a..e]);
                }
                next_line = l;
                // Parse, transform and format in one task per piece: no barrier between
                // the steps, so a worker held up by the OS delays one piece, not a phase.
                let mut bufs: Vec<Vec<u8>> =
                    (0..ranges.len()).map(|_| free_rx.try_recv().unwrap_or_default()).collect();
                let res: Vec<std::result::Result<(u64, bool), PieceError>> = ranges
                    .par_iter()
                    .zip(firsts.par_iter())
                    .zip(bufs.par_iter_mut())
                    .map(|((&(a, e), &f), out)| {
                        let mut pc = parse_piece(p, &b[a..e], f).map_err(|e| (e, None))?;
                        finish_piece(job, &mut pc, &b[a..e], slots, f, out)?;
                        Ok((pc.lines.len() as u64, pc.wide))
                    })
                    .collect();
                for r in res {
                    let (n, w) = r.map_err(|e| file_error(e, done))?;
                    done += n;
                    wide |= w;
                }
                let outs = bufs;
                let _ = blocks_tx.try_send(b);
                if to_write.send(outs).is_err() {
                    break;
                }
                (job.progress)(done);
            }
            Ok(())
        })();
        drop(to_write);
        let w = writer.join().map_err(|_| Error::new(ErrorKind::Io, "writer thread failed"));
        // Joined by hand, not by the scope's end: the scope waits only for the closure,
        // while `join` waits for the thread itself to exit, thread-local destructors
        // included, so no per-thread allocation outlives the call (LeakSanitizer saw
        // 32-byte thread-exit records of a reader still exiting).
        let _ = reader.join();
        (w, result)
    });
    result?;
    output::finish(w??, job.temp)?;
    Ok((done, wide))
}

type BufWriter = std::io::BufWriter<File>;
