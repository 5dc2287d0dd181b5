//! XYZ and CSV text point clouds.
//!
//! A rewrite changes only the coordinate fields of each data line: separators, extra
//! columns, comment lines and line endings are copied verbatim. Coordinates are read as f64
//! and printed in the shortest form that reads back to the same f64.

mod number;
mod rewrite;
mod tokens;

use super::job::Job;
use super::model::{Chunk, Column, Field, Kind, Sink, Source};
use super::output;
use super::ply::header::Scalar;
use crate::{Error, ErrorKind, Result};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use tokens::tokens;

/// Writes `v` so that it parses back to exactly `v`: `{}` (shortest round-trip digits) in
/// the everyday range, scientific notation outside it so 1e300 is not 301 characters.
pub(crate) fn push_f64(s: &mut String, v: f64) {
    let a = v.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        let _ = write!(s, "{v}");
    } else {
        let _ = write!(s, "{v:e}");
    }
}

/// [`push_f64`] for f32 values: the shortest digits that read back as the same f32.
fn push_f32(s: &mut String, v: f32) {
    let a = v.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        let _ = write!(s, "{v}");
    } else {
        let _ = write!(s, "{v:e}");
    }
}

fn parse_err(line: u64, msg: impl std::fmt::Display) -> Error {
    Error::new(ErrorKind::Parse, format!("line {line}: {msg}"))
}

/// Reads lines, counting them, with their terminators kept.
struct Lines {
    r: BufReader<File>,
    line: u64,
    raw: Vec<u8>,
}

impl Lines {
    fn open(path: &Path) -> Result<Self> {
        let f = File::open(path).map_err(|e| Error::io("opening", e))?;
        Ok(Self { r: BufReader::with_capacity(1 << 20, f), line: 0, raw: Vec::new() })
    }

    /// The next line with its terminator, or None at the end.
    fn next(&mut self, out: &mut String) -> Result<bool> {
        self.raw.clear();
        let n = self
            .r
            .read_until(b'\n', &mut self.raw)
            .map_err(|e| Error::io(format!("reading line {}", self.line + 1), e))?;
        if n == 0 {
            return Ok(false);
        }
        self.line += 1;
        out.clear();
        out.push_str(
            std::str::from_utf8(&self.raw).map_err(|_| parse_err(self.line, "not UTF-8 text"))?,
        );
        Ok(true)
    }
}

fn body(line: &str) -> &str {
    line.trim_end_matches(['\n', '\r'])
}

/// Comment and blank lines are carried through and hold no point.
fn is_comment(line: &str) -> bool {
    // A line starting with a digit, sign or point (most data lines) is no comment.
    if line.as_bytes().first().is_some_and(|c| c.is_ascii_digit() || b"+-.".contains(c)) {
        return false;
    }
    let t = line.trim_start();
    t.is_empty() || t.starts_with('#') || t.starts_with("//")
}

/// Byte ranges of the fields of a CSV row (double quotes may enclose delimiters; `""`
/// inside quotes is a quote). None for an unterminated quote.
fn csv_fields(line: &str, delim: u8) -> Option<Vec<(usize, usize)>> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut start = 0;
    let mut i = 0;
    let mut quoted = false;
    while i < b.len() {
        let c = b[i];
        if quoted {
            if c == b'"' {
                if b.get(i + 1) == Some(&b'"') {
                    i += 1;
                } else {
                    quoted = false;
                }
            }
        } else if c == b'"' {
            quoted = true;
        } else if c == delim {
            out.push((start, i));
            start = i + 1;
        }
        i += 1;
    }
    if quoted {
        return None;
    }
    out.push((start, b.len()));
    Some(out)
}

/// A CSV field's value: trimmed and unquoted.
fn unquote(f: &str) -> String {
    let t = f.trim();
    match t.strip_prefix('"').and_then(|t| t.strip_suffix('"')) {
        Some(inner) => inner.replace("\"\"", "\""),
        None => t.to_string(),
    }
}

fn quote(s: &str, delim: char) -> String {
    if s.contains([delim, '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn parse_coord(line: u64, name: &str, tok: &str) -> Result<f64> {
    let t = unquote(tok);
    t.parse::<f64>().map_err(|_| parse_err(line, format!("{name} value {t:?} is not a number")))
}

/// Rewrites an XYZ file; returns the point count and any warning.
pub(crate) fn transform_xyz(job: &Job<'_>, file: File) -> Result<(u64, Vec<String>)> {
    let lines = Lines::open(job.input)?;
    let (n, wide) = rewrite::rewrite(job, lines.r, 0, b"", file, &XyzParser)?;
    let mut warnings = Vec::new();
    if wide {
        // XYZ columns have no names, so normals cannot be told from colors or scalars.
        warnings.push(
            "columns after x y z were copied unchanged; if some are normals, they were not \
             rotated (name them nx, ny, nz in a .csv header, or use PLY, to rotate them)"
                .to_string(),
        );
    }
    Ok((n, warnings))
}

/// XYZ data lines: the first three whitespace-separated columns.
struct XyzParser;

impl rewrite::LineParser for XyzParser {
    fn slots(&self) -> usize {
        3
    }
    fn parse(
        &self,
        ln: u64,
        b: &str,
        tail: &[u8],
        reps: &mut Vec<(u32, u32, u8)>,
        v: &mut [f64; 6],
        wide: &mut bool,
    ) -> Result<bool> {
        if is_comment(b) {
            return Ok(false);
        }
        let bb = b.as_bytes();
        let mut i = 0;
        for (k, slot) in v.iter_mut().enumerate().take(3) {
            while bb.get(i).is_some_and(u8::is_ascii_whitespace) {
                i += 1;
            }
            if i == bb.len() {
                return Err(parse_err(
                    ln,
                    format!("{k} column(s); expected at least three (x y z)"),
                ));
            }
            let a = i;
            // The number read in place, the line after it in reach; it must end the token.
            // Otherwise the token as `tokens` finds it, and std's parser on it.
            let fast = number::parse_prefix(&tail[a..]).filter(|&(_, n)| {
                a + n == bb.len() || bb.get(a + n).is_some_and(u8::is_ascii_whitespace)
            });
            let (x, e) = match fast {
                Some((x, n)) => (x, a + n),
                None => {
                    let e = tokens(&b[a..]).next().map_or(bb.len(), |(_, e)| a + e);
                    let tok = &b[a..e];
                    // The fast path declined this number: std decides, once.
                    let x = tok.parse::<f64>().map_err(|_| not_xyz(ln, k, tok))?;
                    (x, e)
                }
            };
            *slot = x;
            reps.push((a as u32, e as u32, k as u8));
            i = e;
        }
        if !*wide && tokens(&b[i..]).nth(2).is_some() {
            *wide = true;
        }
        Ok(true)
    }
    fn parse_fast(
        &self,
        text: &rewrite::PieceText<'_>,
        at: usize,
        reps: &mut Vec<(u32, u32, u8)>,
        v: &mut [f64; 6],
        wide: &mut bool,
    ) -> Option<usize> {
        let t = text.bytes;
        // Three numbers from the first byte on (a comment or leading blank declines here),
        // spaces or tabs between them, then the line's end or more columns. The three
        // replacements go to `reps` in one append (one capacity check, not three).
        let mut i = at;
        let mut r = [(0u32, 0u32, 0u8); 3];
        for (k, (slot, r)) in v.iter_mut().zip(&mut r).enumerate() {
            if k > 0 {
                // At least one blank; mostly exactly one.
                if !matches!(t.get(i), Some(b' ' | b'\t')) {
                    return None;
                }
                i += 1;
                while matches!(t.get(i), Some(b' ' | b'\t')) {
                    i += 1;
                }
            }
            let (x, n) = number::parse_prefix(&t[i..])
                .or_else(|| std_token(text, i, |c| c.is_ascii_whitespace()))?;
            *slot = x;
            *r = (i as u32, (i + n) as u32, k as u8);
            i += n;
        }
        reps.extend_from_slice(&r);
        match t.get(i) {
            Some(b'\n') => Some(i + 1),
            Some(b'\r') if t.get(i + 1) == Some(&b'\n') => Some(i + 2),
            Some(b' ' | b'\t') => {
                let nl = i + memchr::memchr(b'\n', &t[i..])?;
                // As `parse` tests the rest of the body ("\r" is ASCII whitespace too).
                if !*wide && tokens(&t[i..nl]).nth(2).is_some() {
                    *wide = true;
                }
                Some(nl + 1)
            }
            _ => None,
        }
    }
}

/// A number beyond the fast path (17 or more digits, a large exponent) read by std's
/// parser, once, on the token from `t[i]` to the first byte that `ends` it: its value and
/// length, or `None` (std refuses it, it is not finite, or the piece ends first), which
/// sends the line to the general path.
fn std_token(
    t: &rewrite::PieceText<'_>,
    i: usize,
    ends: impl Fn(u8) -> bool,
) -> Option<(f64, usize)> {
    let n = t.bytes[i..].iter().position(|&c| ends(c))?;
    // `None` too when the token starts inside a multi-byte character.
    let x: f64 = t.str()?.get(i..i + n)?.parse().ok()?;
    x.is_finite().then_some((x, n))
}

/// The error for an XYZ line whose column `k` (0-based) is not a number.
fn not_xyz(ln: u64, k: usize, tok: &str) -> Error {
    parse_err(
        ln,
        format!(
            "column {} value {tok:?} is not a number; expected x y z as the first three columns",
            k + 1
        ),
    )
}

fn parse_xyz_line(
    ln: u64,
    text: &str,
    tgt: &mut Vec<(usize, usize, usize)>,
    v: &mut [f64; 6],
) -> Result<bool> {
    if is_comment(text) {
        return Ok(false);
    }
    let b = body(text);
    for (k, (a, e)) in tokens(b).take(3).enumerate() {
        let tok = &b[a..e];
        v[k] = tok.parse::<f64>().map_err(|_| not_xyz(ln, k, tok))?;
        tgt.push((a, e, k));
    }
    if tgt.len() < 3 {
        return Err(parse_err(
            ln,
            format!("{} column(s); expected at least three (x y z)", tgt.len()),
        ));
    }
    Ok(true)
}

/// The header row of a CSV file: delimiter, column names, where x y z (and normals) are.
struct CsvHeader {
    delim: u8,
    names: Vec<String>,
    xyz: [usize; 3],
    normals: Option<[usize; 3]>,
}

impl CsvHeader {
    fn read(lines: &mut Lines, text: &mut String) -> Result<Self> {
        loop {
            if !lines.next(text)? {
                return Err(parse_err(
                    lines.line + 1,
                    "no header row; expected a row naming the x, y, z columns",
                ));
            }
            if !body(text).trim().is_empty() {
                break;
            }
        }
        let b = body(text);
        let delim = if b.contains(',') {
            b','
        } else if b.contains(';') {
            b';'
        } else if b.contains('\t') {
            b'\t'
        } else {
            b','
        };
        let ln = lines.line;
        let names: Vec<String> = csv_fields(b, delim)
            .ok_or_else(|| parse_err(ln, "unterminated quote in the header row"))?
            .into_iter()
            .map(|(a, e)| unquote(&b[a..e]))
            .collect();
        let find = |n: &str| names.iter().position(|c| c.eq_ignore_ascii_case(n));
        let col = |n: &str| {
            find(n).ok_or_else(|| {
                parse_err(
                    ln,
                    format!(
                        "header row has no `{n}` column; expected columns named x, y, z (found {})",
                        names.join(", ")
                    ),
                )
            })
        };
        let xyz = [col("x")?, col("y")?, col("z")?];
        let normals = match (find("nx"), find("ny"), find("nz")) {
            (Some(a), Some(b), Some(c)) => Some([a, b, c]),
            (None, None, None) => None,
            _ => {
                return Err(Error::new(
                    ErrorKind::Unsupported,
                    format!("line {ln}: only some of the normal columns nx, ny, nz are present"),
                ));
            }
        };
        Ok(Self { delim, names, xyz, normals })
    }

    fn targets(&self) -> Vec<(usize, usize)> {
        let mut t: Vec<(usize, usize)> =
            self.xyz.iter().enumerate().map(|(s, &c)| (c, s)).collect();
        if let Some(n) = self.normals {
            t.extend(n.iter().enumerate().map(|(s, &c)| (c, 3 + s)));
        }
        t
    }

    /// Splits a data row, checking the field count.
    fn split(&self, ln: u64, b: &str) -> Result<Vec<(usize, usize)>> {
        let f = csv_fields(b, self.delim).ok_or_else(|| parse_err(ln, "unterminated quote"))?;
        if f.len() != self.names.len() {
            return Err(parse_err(
                ln,
                format!("{} fields; expected {} as in the header row", f.len(), self.names.len()),
            ));
        }
        Ok(f)
    }
}

/// Rewrites a CSV file.
pub(crate) fn transform_csv(job: &Job<'_>, file: File) -> Result<u64> {
    let mut lines = Lines::open(job.input)?;
    let mut head = String::new();
    let h = CsvHeader::read(&mut lines, &mut head)?;
    let mut slot_of = vec![u8::MAX; h.names.len()];
    for (c, slot) in h.targets() {
        slot_of[c] = slot as u8;
    }
    let p = CsvParser { slots: if h.normals.is_some() { 6 } else { 3 }, h, slot_of };
    let line = lines.line;
    Ok(rewrite::rewrite(job, lines.r, line, head.as_bytes(), file, &p)?.0)
}

/// CSV data lines: the columns the header names x, y, z (and nx, ny, nz).
struct CsvParser {
    h: CsvHeader,
    /// For each column, its target slot (`u8::MAX` for a carried column).
    slot_of: Vec<u8>,
    slots: usize,
}

impl rewrite::LineParser for CsvParser {
    fn slots(&self) -> usize {
        self.slots
    }
    fn parse(
        &self,
        ln: u64,
        b: &str,
        tail: &[u8],
        reps: &mut Vec<(u32, u32, u8)>,
        v: &mut [f64; 6],
        _wide: &mut bool,
    ) -> Result<bool> {
        if is_comment(b) {
            return Ok(false);
        }
        let start = reps.len();
        if self.parse_plain(b, tail, reps, v) {
            return Ok(true);
        }
        reps.truncate(start);
        self.parse_general(ln, b, reps, v)?;
        debug_assert_eq!(reps.len() - start, self.slots);
        Ok(true)
    }
    fn parse_fast(
        &self,
        text: &rewrite::PieceText<'_>,
        at: usize,
        reps: &mut Vec<(u32, u32, u8)>,
        v: &mut [f64; 6],
        _wide: &mut bool,
    ) -> Option<usize> {
        let t = text.bytes;
        // A first byte that could start a comment or a blank line declines; so does a quote
        // anywhere, a field count other than the header's, or a coordinate that is not a
        // plain number ending at its delimiter.
        if t.get(at).is_none_or(|&c| c == b'#' || c == b'/' || c.is_ascii_whitespace()) {
            return None;
        }
        let d = self.h.delim;
        let last = self.slot_of.len() - 1;
        let mut i = at;
        // The row's replacements (at most six, one per slot) go to `reps` in one append.
        let (mut r, mut m) = ([(0u32, 0u32, 0u8); 6], 0);
        for (c, &slot) in self.slot_of.iter().enumerate() {
            let e = if slot != u8::MAX {
                let (x, n) = number::parse_prefix(&t[i..])
                    .or_else(|| std_token(text, i, |c| c == d || c == b'\n'))?;
                v[usize::from(slot)] = x;
                *r.get_mut(m)? = (i as u32, (i + n) as u32, slot);
                m += 1;
                i + n
            } else {
                // A carried field, copied as it is (a "\r" before the line break included).
                i + memchr::memchr3(d, b'"', b'\n', &t[i..])?
            };
            if c == last {
                let next = match t.get(e) {
                    Some(b'\n') => e + 1,
                    Some(b'\r') if t.get(e + 1) == Some(&b'\n') => e + 2,
                    _ => return None,
                };
                reps.extend_from_slice(&r[..m]);
                return Some(next);
            }
            if t.get(e) != Some(&d) {
                return None;
            }
            i = e + 1;
        }
        None
    }
}

impl CsvParser {
    /// Any data row: quoted fields, spaces around numbers, and the errors.
    fn parse_general(
        &self,
        ln: u64,
        b: &str,
        reps: &mut Vec<(u32, u32, u8)>,
        v: &mut [f64; 6],
    ) -> Result<()> {
        let mut bad: Option<Error> = None;
        let n = csv_scan(b, self.h.delim, |c, a, e| {
            let Some(&slot) = self.slot_of.get(c).filter(|&&s| s != u8::MAX) else { return };
            if bad.is_none() {
                match parse_coord_fast(&b[a..e]) {
                    Some(x) => {
                        v[usize::from(slot)] = x;
                        reps.push((a as u32, e as u32, slot));
                    }
                    None => bad = Some(coord_err(ln, &self.h.names[c], &b[a..e])),
                }
            }
        })
        .ok_or_else(|| parse_err(ln, "unterminated quote"))?;
        if n != self.h.names.len() {
            return Err(parse_err(
                ln,
                format!("{n} fields; expected {} as in the header row", self.h.names.len()),
            ));
        }
        match bad {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The common row: no quotes, the right number of fields, each coordinate a plain
    /// number read in place (the row after it in reach). False for anything else, which
    /// the general path then parses (with its errors) from the start.
    #[inline]
    fn parse_plain(
        &self,
        b: &str,
        tail: &[u8],
        reps: &mut Vec<(u32, u32, u8)>,
        v: &mut [f64; 6],
    ) -> bool {
        let bb = b.as_bytes();
        let d = self.h.delim;
        let last = self.slot_of.len() - 1;
        let mut i = 0;
        for (c, &slot) in self.slot_of.iter().enumerate() {
            let field_end = || memchr::memchr2(d, b'"', &bb[i..]).map_or(bb.len(), |p| i + p);
            let e = if slot != u8::MAX {
                if let Some((x, n)) = number::parse_prefix(&tail[i..]) {
                    v[usize::from(slot)] = x;
                    i + n
                } else {
                    // Beyond the fast path (17+ digits, a large exponent): std's parser on
                    // the field, once; a field it refuses goes to the general path.
                    let e = field_end();
                    match b.get(i..e).and_then(|t| t.parse().ok()) {
                        Some(x) if bb.get(i).is_some_and(|c| !c.is_ascii_whitespace()) => {
                            v[usize::from(slot)] = x;
                            e
                        }
                        _ => return false,
                    }
                }
            } else {
                field_end()
            };
            let ok = if c == last { e == bb.len() } else { bb.get(e) == Some(&d) };
            if !ok {
                return false;
            }
            if slot != u8::MAX {
                reps.push((i as u32, e as u32, slot));
            }
            i = e + 1;
        }
        true
    }
}

/// Calls `f(column, start, end)` for each field of a CSV row (double quotes may enclose
/// delimiters; `""` inside quotes is a quote); returns the field count, or None for an
/// unterminated quote. Fields come in increasing order, so the replacements are sorted.
fn csv_scan(line: &str, delim: u8, mut f: impl FnMut(usize, usize, usize)) -> Option<usize> {
    let b = line.as_bytes();
    let (mut start, mut col, mut i) = (0, 0, 0);
    // Jump from delimiter to delimiter (and quote) with memchr instead of byte by byte.
    while let Some(p) = memchr::memchr2(delim, b'"', &b[i..]) {
        let p = i + p;
        if b[p] == b'"' {
            // A quoted run ends at a lone quote; `""` inside it is a quote.
            let mut j = p + 1;
            loop {
                let q = j + memchr::memchr(b'"', &b[j..])?;
                if b.get(q + 1) == Some(&b'"') {
                    j = q + 2;
                } else {
                    i = q + 1;
                    break;
                }
            }
        } else {
            f(col, start, p);
            col += 1;
            start = p + 1;
            i = p + 1;
        }
    }
    f(col, start, b.len());
    Some(col + 1)
}

/// A coordinate field's value without allocating: trimmed, and unquoted when quoted.
fn parse_coord_fast(tok: &str) -> Option<f64> {
    // Most fields need neither trimming nor unquoting: a first and last byte that are ASCII
    // and neither space nor quote say so without a Unicode-aware trim.
    let plain = |c: &u8| c.is_ascii() && !c.is_ascii_whitespace() && *c != b'"';
    let b = tok.as_bytes();
    if b.first().is_some_and(plain) && b.last().is_some_and(plain) {
        return number::parse(tok);
    }
    let t = tok.trim();
    let t = t.strip_prefix('"').and_then(|t| t.strip_suffix('"')).unwrap_or(t);
    t.trim().parse().ok()
}

fn coord_err(line: u64, name: &str, tok: &str) -> Error {
    let t = unquote(tok);
    parse_err(line, format!("{name} value {t:?} is not a number"))
}

/// XYZ in the neutral model: extra columns as text, named `col4`, `col5`, ….
pub(crate) struct XyzSource {
    lines: Lines,
    fields: Vec<Field>,
    pending: Option<String>,
    comments: u64,
    text: String,
}

impl XyzSource {
    pub(crate) fn open(path: &Path) -> Result<Self> {
        let mut lines = Lines::open(path)?;
        let mut text = String::new();
        let mut comments = 0;
        let mut pending = None;
        let mut extra = 0;
        while lines.next(&mut text)? {
            if is_comment(&text) {
                comments += u64::from(!body(&text).trim().is_empty());
                continue;
            }
            extra = tokens(body(&text)).count().saturating_sub(3);
            pending = Some(std::mem::take(&mut text));
            break;
        }
        let fields =
            (0..extra).map(|k| Field { name: format!("col{}", k + 4), kind: Kind::Text }).collect();
        Ok(Self { lines, fields, pending, comments, text })
    }
}

impl Source for XyzSource {
    fn fields(&self) -> &[Field] {
        &self.fields
    }
    fn coord_type(&self) -> Scalar {
        Scalar::F64
    }
    fn count(&self) -> Option<u64> {
        None
    }
    fn next_chunk(&mut self, max: usize, c: &mut Chunk) -> Result<usize> {
        c.clear();
        let mut tgt = Vec::new();
        while c.len() < max {
            let ln;
            if let Some(p) = self.pending.take() {
                self.text = p;
                ln = self.lines.line;
            } else {
                if !self.lines.next(&mut self.text)? {
                    break;
                }
                ln = self.lines.line;
            }
            tgt.clear();
            let mut v = [0.0; 6];
            if !parse_xyz_line(ln, &self.text, &mut tgt, &mut v)? {
                self.comments += u64::from(!body(&self.text).trim().is_empty());
                continue;
            }
            let b = body(&self.text);
            let extra: Vec<(usize, usize)> = tokens(b).skip(3).collect();
            if extra.len() != self.fields.len() {
                return Err(parse_err(
                    ln,
                    format!(
                        "{} columns; expected {} like the first data line (columns must be \
                         consistent to convert to another format)",
                        extra.len() + 3,
                        self.fields.len() + 3
                    ),
                ));
            }
            c.x.push(v[0]);
            c.y.push(v[1]);
            c.z.push(v[2]);
            c.lines.push(ln);
            for (col, (a, e)) in c.cols.iter_mut().zip(extra) {
                if let Column::Text(t) = col {
                    t.push(b[a..e].to_string());
                }
            }
        }
        Ok(c.len())
    }
    fn not_carried(&self) -> Vec<String> {
        if self.comments > 0 {
            vec![format!("dropped {} comment line(s)", self.comments)]
        } else {
            Vec::new()
        }
    }
    fn describe(&self) -> String {
        "XYZ text".into()
    }
    fn properties(&self) -> Vec<(String, String)> {
        let mut p: Vec<(String, String)> =
            ["x", "y", "z"].iter().map(|n| (n.to_string(), "f64 text".to_string())).collect();
        p.extend(self.fields.iter().map(|f| (f.name.clone(), "text".to_string())));
        p
    }
}

/// CSV in the neutral model: normals as numbers, other columns as text.
pub(crate) struct CsvSource {
    lines: Lines,
    h: CsvHeader,
    /// Column index of each field.
    cols: Vec<usize>,
    fields: Vec<Field>,
    text: String,
    comments: u64,
}

impl CsvSource {
    pub(crate) fn open(path: &Path) -> Result<Self> {
        let mut lines = Lines::open(path)?;
        let mut text = String::new();
        let h = CsvHeader::read(&mut lines, &mut text)?;
        let mut cols = Vec::new();
        let mut fields = Vec::new();
        for (c, name) in h.names.iter().enumerate() {
            if h.xyz.contains(&c) {
                continue;
            }
            let normal = h.normals.is_some_and(|n| n.contains(&c));
            cols.push(c);
            fields.push(Field {
                name: name.clone(),
                kind: if normal { Kind::Num(Scalar::F64) } else { Kind::Text },
            });
        }
        Ok(Self { lines, h, cols, fields, text, comments: 0 })
    }
}

impl Source for CsvSource {
    fn fields(&self) -> &[Field] {
        &self.fields
    }
    fn coord_type(&self) -> Scalar {
        Scalar::F64
    }
    fn count(&self) -> Option<u64> {
        None
    }
    fn next_chunk(&mut self, max: usize, c: &mut Chunk) -> Result<usize> {
        c.clear();
        while c.len() < max {
            if !self.lines.next(&mut self.text)? {
                break;
            }
            let ln = self.lines.line;
            if is_comment(&self.text) {
                self.comments += u64::from(!body(&self.text).trim().is_empty());
                continue;
            }
            let b = body(&self.text);
            let f = self.h.split(ln, b)?;
            for (k, v) in [&mut c.x, &mut c.y, &mut c.z].into_iter().enumerate() {
                let col = self.h.xyz[k];
                let (a, e) = f[col];
                v.push(parse_coord(ln, &self.h.names[col], &b[a..e])?);
            }
            c.lines.push(ln);
            for (dst, &col) in c.cols.iter_mut().zip(&self.cols) {
                let (a, e) = f[col];
                match dst {
                    Column::Num(v) => v.push(parse_coord(ln, &self.h.names[col], &b[a..e])?),
                    Column::Text(v) => v.push(unquote(&b[a..e])),
                }
            }
        }
        Ok(c.len())
    }
    fn not_carried(&self) -> Vec<String> {
        if self.comments > 0 {
            vec![format!("dropped {} comment line(s)", self.comments)]
        } else {
            Vec::new()
        }
    }
    fn describe(&self) -> String {
        format!("CSV text (delimiter {:?})", self.h.delim as char)
    }
    fn properties(&self) -> Vec<(String, String)> {
        self.h
            .names
            .iter()
            .enumerate()
            .map(|(c, n)| {
                let numeric =
                    self.h.xyz.contains(&c) || self.h.normals.is_some_and(|v| v.contains(&c));
                (n.clone(), if numeric { "f64 text" } else { "text" }.to_string())
            })
            .collect()
    }
}

/// Writes text rows: XYZ (space-separated, a `#` comment naming the columns first) or CSV.
pub(crate) struct TextSink {
    w: BufWriter<File>,
    temp: PathBuf,
    delim: char,
    line: String,
    /// Positions, then each field: printed as f32 (values that came from `float`
    /// properties read back as the same f32 and print short) or as f64.
    single: Vec<bool>,
    /// Decimal places of x y z (`--precision`); other columns are written as they are.
    precision: Option<u8>,
}

impl TextSink {
    /// XYZ output (`csv` false: space-separated, a `#` comment line naming the columns
    /// first) or CSV (a header row); x y z with `precision` decimals if given, else the
    /// shortest digits that read back.
    pub(crate) fn new(
        file: File,
        temp: &Path,
        fields: &[Field],
        coord: Scalar,
        csv: bool,
        precision: Option<u8>,
    ) -> Result<Self> {
        let delim = if csv { ',' } else { ' ' };
        let mut single = vec![coord == Scalar::F32];
        single.extend(fields.iter().map(|f| f.kind == Kind::Num(Scalar::F32)));
        let mut w = output::buffered(file);
        let mut head = String::new();
        if delim == ' ' {
            head.push_str("# x y z");
            for f in fields {
                head.push(' ');
                head.push_str(&f.name.replace(char::is_whitespace, "_"));
            }
        } else {
            head.push_str("x,y,z");
            for f in fields {
                head.push(',');
                head.push_str(&quote(&f.name, delim));
            }
        }
        head.push('\n');
        w.write_all(head.as_bytes())
            .map_err(|e| Error::io(format!("writing {}", temp.display()), e))?;
        Ok(Self { w, temp: temp.to_path_buf(), delim, line: String::new(), single, precision })
    }
}

impl Sink for TextSink {
    fn write(&mut self, c: &Chunk) -> Result<()> {
        for i in 0..c.len() {
            let s = &mut self.line;
            s.clear();
            let num = |s: &mut String, v: f64, single: bool| {
                if single { push_f32(s, v as f32) } else { push_f64(s, v) }
            };
            // Positions are finite here (the transform refuses others), so std's fixed
            // notation is what the same-format rewrite writes for them too.
            let pos = |s: &mut String, v: f64| match self.precision {
                Some(p) => {
                    let _ = write!(s, "{v:.*}", usize::from(p));
                }
                None => num(s, v, self.single[0]),
            };
            pos(s, c.x[i]);
            s.push(self.delim);
            pos(s, c.y[i]);
            s.push(self.delim);
            pos(s, c.z[i]);
            for (k, col) in c.cols.iter().enumerate() {
                s.push(self.delim);
                match col {
                    Column::Num(v) => num(s, v[i], self.single[k + 1]),
                    Column::Text(v) if self.delim == ' ' => s.push_str(&v[i]),
                    Column::Text(v) => s.push_str(&quote(&v[i], self.delim)),
                }
            }
            s.push('\n');
            self.w
                .write_all(s.as_bytes())
                .map_err(|e| Error::io(format!("writing {}", self.temp.display()), e))?;
        }
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<()> {
        output::finish(self.w, &self.temp)
    }
}

#[cfg(test)]
mod csv_tests {
    use super::{CsvHeader, CsvParser, XyzParser, csv_fields, csv_scan};
    use crate::io::text::rewrite::LineParser;

    #[test]
    fn plain_rows_read_in_place_as_the_general_path_reads_them() {
        let h = CsvHeader {
            delim: b',',
            names: ["id", "x", "y", "z", "nx", "ny", "nz", "c"].map(String::from).to_vec(),
            xyz: [1, 2, 3],
            normals: Some([4, 5, 6]),
        };
        let slot_of = vec![u8::MAX, 0, 1, 2, 3, 4, 5, u8::MAX];
        let p = CsvParser { h, slot_of, slots: 6 };
        let mut plain = 0;
        for row in [
            "7,1,2,3,0,0,1,red",
            "a,-0.026014637,0.11257821,0.036387075,0.087873206,0.5684227,0.8180305,",
            ",1e3,2.5E-2,+3,-0.,.5,5.,q",
            "7,1,2,3,0,0,1,\"a,b\"",
            "7,\"1\",2,3,0,0,1,c",
            "7, 1,2,3,0,0,1,c",
            "7,1 ,2,3,0,0,1,c",
            "7,1,2,3,0,0,1",
            "7,1,2,3,0,0,1,c,d",
            "7,1x,2,3,0,0,1,c",
            "7,,2,3,0,0,1,c",
            "7,1,2,3,0,0,inf,c",
            "7,123456789012345678901,2,3,0,0,1,c",
            "7,1,2,3,0,0,1e400,c",
        ] {
            for end in ["", "\n", "\r\n"] {
                let tail = format!("{row}{end}9,9,9");
                let (mut r1, mut v1) = (Vec::new(), [0.0; 6]);
                let (mut r2, mut v2) = (Vec::new(), [0.0; 6]);
                let general = p.parse_general(1, row, &mut r2, &mut v2);
                if p.parse_plain(row, tail.as_bytes(), &mut r1, &mut v1) {
                    plain += 1;
                    assert!(general.is_ok(), "{row:?}");
                    assert_eq!(r1, r2, "{row:?}");
                    assert_eq!(v1.map(f64::to_bits), v2.map(f64::to_bits), "{row:?}");
                }
                // Whichever path reads it, the whole parse agrees with the general one.
                let (mut r3, mut v3) = (Vec::new(), [0.0; 6]);
                let all = p.parse(1, row, tail.as_bytes(), &mut r3, &mut v3, &mut false);
                assert_eq!(all.is_ok(), general.is_ok(), "{row:?}");
                if general.is_ok() {
                    assert_eq!((r3, v3.map(f64::to_bits)), (r2, v2.map(f64::to_bits)), "{row:?}");
                }
            }
        }
        // Three plain rows, and three whose numbers only std reads (inf, 21 digits, 1e400),
        // three line ends each.
        assert_eq!(plain, 18);
    }

    #[test]
    fn xyz_fields_read_in_place_match_the_tokens() {
        for (row, want) in [
            ("1 2 3", Some([1.0, 2.0, 3.0])),
            ("  -0.5\t2e2   +3. 4 5 6", Some([-0.5, 200.0, 3.0])),
            ("1,2 3 4", None),
            ("1 2x 3", None),
            ("1 2", None),
            ("1 2 inf", Some([1.0, 2.0, f64::INFINITY])),
            ("12345678901234567890123 2 3", Some([1.2345678901234568e22, 2.0, 3.0])),
            ("0.12345678912345678 1 1", Some([0.12345678912345678, 1.0, 1.0])),
        ] {
            let tail = format!("{row}\r\n7 8 9");
            let (mut r, mut v) = (Vec::new(), [0.0; 6]);
            let got = XyzParser.parse(1, row, tail.as_bytes(), &mut r, &mut v, &mut false);
            assert_eq!(got.is_ok(), want.is_some(), "{row:?}");
            if let Some(w) = want {
                assert_eq!(v[..3], w, "{row:?}");
                let toks: Vec<(u32, u32, u8)> = super::tokens(row)
                    .take(3)
                    .enumerate()
                    .map(|(k, (a, e))| (a as u32, e as u32, k as u8))
                    .collect();
                assert_eq!(r, toks, "{row:?}");
            }
        }
    }

    /// `parse_fast` on a line followed by more text either declines or reads what `parse`
    /// reads on the line's body, and says where the next line starts.
    fn fast_agrees<P: LineParser>(p: &P, rows: &[&str]) -> usize {
        let mut fast = 0;
        for row in rows {
            for end in ["\n", "\r\n", "\r\r\n", "", " \n", "\t# c\n"] {
                let line = format!("{row}{end}");
                // A line without its break ends the piece: nothing follows it.
                let text = if end.is_empty() { line.clone() } else { format!("{line}7 8 9,1\n") };
                let (mut r1, mut v1, mut w1) = (Vec::new(), [0.0; 6], false);
                let piece = super::rewrite::PieceText::new(text.as_bytes());
                let Some(next) = p.parse_fast(&piece, 0, &mut r1, &mut v1, &mut w1) else {
                    continue;
                };
                fast += 1;
                assert_eq!(next, line.len(), "{line:?}");
                let body = line.trim_end_matches(['\n', '\r']);
                let (mut r2, mut v2, mut w2) = (Vec::new(), [0.0; 6], false);
                let got = p.parse(1, body, text.as_bytes(), &mut r2, &mut v2, &mut w2);
                assert!(matches!(got, Ok(true)), "{line:?}: {got:?}");
                assert_eq!(r1, r2, "{line:?}");
                assert_eq!(v1.map(f64::to_bits), v2.map(f64::to_bits), "{line:?}");
                assert_eq!(w1, w2, "{line:?}");
            }
        }
        fast
    }

    #[test]
    fn fast_lines_read_as_the_line_parsers_read_them() {
        let xyz = [
            "1 2 3",
            "-0.026014637 0.11257821 0.036387075",
            "1\t2  3",
            "1 2 3 4",
            "1 2 3 4 5 6",
            "1 2 3 a b c d",
            " 1 2 3",
            "1 2",
            "1 2 3x",
            "1,2 3",
            "# 1 2 3",
            "",
            "1 2 inf",
            "1 2 12345678901234567890123",
            ".5 -.5 +5.",
            "1e5 2E-3 -0",
            "1 2 3\x0c4 5 6",
            "-0.05704090113854632 0.08779060505886462 1e400",
            "-0.05704090113854632 0.08779060505886462 0.06094078431397591",
            "1 2 nan",
        ];
        // The plain forms are read fast with "\n" and "\r\n" ends; XYZ also with more columns.
        let n = fast_agrees(&XyzParser, &xyz);
        assert!(n >= 9 * 4, "xyz {n}");
        let h = CsvHeader {
            delim: b',',
            names: ["id", "x", "y", "z", "nx", "ny", "nz", "c"].map(String::from).to_vec(),
            xyz: [1, 2, 3],
            normals: Some([4, 5, 6]),
        };
        let slot_of = vec![u8::MAX, 0, 1, 2, 3, 4, 5, u8::MAX];
        let p = CsvParser { h, slot_of, slots: 6 };
        let csv = [
            "7,1,2,3,0,0,1,red",
            "a,-0.026014637,0.11257821,0.036387075,0.087873206,0.5684227,0.8180305,",
            ",1e3,2.5E-2,+3,-0.,.5,5.,q",
            "7,1,2,3,0,0,1,\"a,b\"",
            "7,\"1\",2,3,0,0,1,c",
            "7, 1,2,3,0,0,1,c",
            "7,1,2,3,0,0,1",
            "7,1,2,3,0,0,1,c,d",
            "7,1x,2,3,0,0,1,c",
            "#7,1,2,3,0,0,1,c",
            " 7,1,2,3,0,0,1,c",
            "7,1,2,3,0,0,1e400,c",
            "7,-0.05704090113854632,0.08779060505886462,1,2,3,0.06094078431397591,c",
            "7,1,2,3,0,0,nan,c",
        ];
        let n = fast_agrees(&p, &csv);
        assert!(n >= 4 * 2, "csv {n}");
        let h = CsvHeader {
            delim: b';',
            names: ["x", "y", "z"].map(String::from).to_vec(),
            xyz: [0, 1, 2],
            normals: None,
        };
        let p = CsvParser { h, slot_of: vec![0, 1, 2], slots: 3 };
        let n = fast_agrees(&p, &["1;2;3", "1;2;3;", "1;2", "-1.5;2e2;.3"]);
        assert!(n >= 2 * 2, "csv ; {n}");
    }

    #[test]
    fn csv_scan_splits_like_csv_fields() {
        for line in [
            "a,b,c",
            "",
            ",",
            "1,\"2,3\",4",
            "\"a\"\"b\",c",
            "x,\"\"\"\",y",
            "\"unterminated,1",
            "a;b;c",
            "\"\"",
            "1,2,\"",
        ] {
            let mut got = Vec::new();
            let n = csv_scan(line, b',', |c, a, e| got.push((c, a, e)));
            let want = csv_fields(line, b',');
            assert_eq!(n, want.as_ref().map(Vec::len), "{line:?}");
            if let Some(w) = want {
                let w: Vec<_> = w.into_iter().enumerate().map(|(c, (a, e))| (c, a, e)).collect();
                assert_eq!(got, w, "{line:?}");
            }
        }
    }
}
