//! Reading PLY element records in bounded chunks, in all three encodings.

use super::header::{Element, Encoding, Scalar};
use crate::{Error, ErrorKind, Result};
use std::io::{BufRead, Read, Seek};

/// A byte- and line-counting reader over the body, so every error can say where it is.
pub(crate) struct Body<R> {
    r: R,
    pub(crate) encoding: Encoding,
    /// File offset of the next unread byte (binary bodies).
    pub(crate) pos: u64,
    /// Number of the last line read (ascii bodies).
    pub(crate) line: u64,
}

/// A run of records of one element, as read from the file.
#[derive(Default)]
pub(crate) struct Records {
    pub(crate) n: usize,
    /// Binary: the records' bytes back to back.
    pub(crate) buf: Vec<u8>,
    /// Binary fixed-size records: the record size (positions are then computed, not stored).
    stride: Option<usize>,
    /// Byte offset in `buf` of property j of record i at `i * nprops + j` (binary with lists),
    /// or token index in `lines[i]`'s tokens (ascii).
    pos: Vec<usize>,
    /// Fixed-size records: offset of each property within a record.
    rel: Vec<usize>,
    nprops: usize,
    /// Ascii: the record lines and their token byte ranges.
    pub(crate) lines: Vec<String>,
    pub(crate) toks: Vec<Vec<(usize, usize)>>,
    /// Ascii: file line number of each record.
    pub(crate) line_no: Vec<u64>,
    /// Binary: file offset of the first record.
    pub(crate) offset: u64,
}

impl Records {
    /// Position of property `j` of record `i`: a byte offset into `buf` (binary) or a token
    /// index into `toks[i]` (ascii).
    #[inline]
    pub(crate) fn pos(&self, i: usize, j: usize) -> usize {
        match self.stride {
            Some(s) => i * s + self.rel[j],
            None => self.pos[i * self.nprops + j],
        }
    }

    /// Binary fixed-size records: the record size and each property's offset in a record.
    pub(crate) fn fixed(&self) -> Option<(usize, &[usize])> {
        self.stride.filter(|&s| s > 0).map(|s| (s, &self.rel[..]))
    }

    /// Ascii: the token of property `j` of record `i`.
    pub(crate) fn tok(&self, i: usize, j: usize) -> &str {
        let (a, b) = self.toks[i][self.pos(i, j)];
        &self.lines[i][a..b]
    }
}

fn truncated(pos: u64, el: &Element, rec: u64, expected: &str) -> Error {
    Error::new(
        ErrorKind::Parse,
        format!(
            "byte {pos}: file ends inside record {rec} of element `{}` (declared {}); expected {expected}",
            el.name, el.count
        ),
    )
}

impl<R: BufRead> Body<R> {
    pub(crate) fn new(r: R, encoding: Encoding, pos: u64, line: u64) -> Self {
        Self { r, encoding, pos, line }
    }

    /// Reads up to `buf.len()` bytes, returning how many arrived before end of file.
    fn fill(&mut self, buf: &mut [u8]) -> Result<usize> {
        let mut got = 0;
        while got < buf.len() {
            match self.r.read(&mut buf[got..]) {
                Ok(0) => break,
                Ok(k) => got += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(Error::io(format!("reading byte {}", self.pos + got as u64), e));
                }
            }
        }
        self.pos += got as u64;
        Ok(got)
    }

    /// Reads records `first .. first + n` of `el` into `out`.
    pub(crate) fn read(
        &mut self,
        el: &Element,
        first: u64,
        n: usize,
        out: &mut Records,
    ) -> Result<()> {
        out.n = n;
        out.nprops = el.props.len();
        out.pos.clear();
        out.offset = self.pos;
        match self.encoding {
            Encoding::Ascii => self.read_ascii(el, first, n, out),
            _ => self.read_binary(el, first, n, out),
        }
    }

    fn read_binary(&mut self, el: &Element, first: u64, n: usize, out: &mut Records) -> Result<()> {
        let big = self.encoding == Encoding::BinaryBe;
        if let Some(stride) = el.fixed_size() {
            out.stride = Some(stride);
            out.rel.clear();
            let mut o = 0;
            for p in &el.props {
                out.rel.push(o);
                o += p.ty.size();
            }
            let want = n.checked_mul(stride).ok_or_else(|| {
                Error::new(ErrorKind::OutOfRange, format!("element `{}` too large", el.name))
            })?;
            out.buf.resize(want, 0);
            let start = self.pos;
            let got = self.fill(&mut out.buf)?;
            if got < want {
                let rec = first + (got / stride.max(1)) as u64;
                return Err(truncated(
                    start + got as u64,
                    el,
                    rec,
                    &format!("{stride} bytes per record"),
                ));
            }
            return Ok(());
        }
        out.stride = None;
        out.buf.clear();
        let mut scratch = [0u8; 8];
        for i in 0..n {
            for p in &el.props {
                out.pos.push(out.buf.len());
                let items = match p.count {
                    None => 1,
                    Some(c) => {
                        let k = c.size();
                        let at = self.pos;
                        if self.fill(&mut scratch[..k])? < k {
                            return Err(truncated(
                                self.pos,
                                el,
                                first + i as u64,
                                &format!("the {} count of list `{}`", c.name(), p.name),
                            ));
                        }
                        out.buf.extend_from_slice(&scratch[..k]);
                        let v = c.decode(&scratch[..k], big);
                        if v < 0.0 {
                            return Err(Error::new(
                                ErrorKind::Parse,
                                format!(
                                    "byte {at}: list `{}` of record {} of element `{}` has negative \
                                     length {v}",
                                    p.name,
                                    first + i as u64,
                                    el.name
                                ),
                            ));
                        }
                        v as usize
                    }
                };
                let k = items * p.ty.size();
                // Grown as bytes arrive, so a corrupt list length (up to 2³² items) cannot
                // make us allocate gigabytes before finding the file too short.
                let got = std::io::Read::take(&mut self.r, k as u64)
                    .read_to_end(&mut out.buf)
                    .map_err(|e| Error::io(format!("reading byte {}", self.pos), e))?;
                self.pos += got as u64;
                if got < k {
                    return Err(truncated(
                        self.pos,
                        el,
                        first + i as u64,
                        &format!("{k} bytes of property `{}`", p.name),
                    ));
                }
            }
        }
        Ok(())
    }

    fn read_ascii(&mut self, el: &Element, first: u64, n: usize, out: &mut Records) -> Result<()> {
        out.stride = None;
        out.lines.resize_with(n, String::new);
        out.toks.resize_with(n, Vec::new);
        out.line_no.clear();
        for i in 0..n {
            let rec = first + i as u64;
            let line = &mut out.lines[i];
            // Blank lines between records carry no data; skip them.
            loop {
                line.clear();
                let mut raw = Vec::new();
                let got = self
                    .r
                    .read_until(b'\n', &mut raw)
                    .map_err(|e| Error::io(format!("reading line {}", self.line + 1), e))?;
                if got == 0 {
                    return Err(Error::new(
                        ErrorKind::Parse,
                        format!(
                            "line {}: file ends before record {rec} of element `{}` (declared {})",
                            self.line + 1,
                            el.name,
                            el.count
                        ),
                    ));
                }
                self.line += 1;
                self.pos += got as u64;
                *line = String::from_utf8(raw).map_err(|_| {
                    Error::new(ErrorKind::Parse, format!("line {}: not ASCII text", self.line))
                })?;
                let trimmed = line.trim_end_matches(['\n', '\r']).len();
                line.truncate(trimmed);
                if !line.trim().is_empty() {
                    break;
                }
            }
            out.line_no.push(self.line);
            let toks = &mut out.toks[i];
            toks.clear();
            let base = line.as_ptr() as usize;
            toks.extend(line.split_ascii_whitespace().map(|t| {
                let a = t.as_ptr() as usize - base;
                (a, a + t.len())
            }));
            // Walk the declared properties over the tokens, checking each value's type.
            let mut k = 0;
            let ln = self.line;
            let bad = |what: String| {
                Error::new(
                    ErrorKind::Parse,
                    format!("line {ln}: record {rec} of element `{}`: {what}", el.name),
                )
            };
            for p in &el.props {
                out.pos.push(k);
                let items = match p.count {
                    None => 1,
                    Some(c) => {
                        let Some(&(a, b)) = toks.get(k) else {
                            return Err(bad(format!("missing the length of list `{}`", p.name)));
                        };
                        let t = &line[a..b];
                        let v = c.parse_text(t).ok_or_else(|| {
                            bad(format!("list length {t:?} of `{}` is not a {}", p.name, c.name()))
                        })?;
                        k += 1;
                        v as usize
                    }
                };
                for _ in 0..items {
                    let Some(&(a, b)) = toks.get(k) else {
                        return Err(bad(format!(
                            "too few values: missing `{}` ({})",
                            p.name,
                            p.ty.name()
                        )));
                    };
                    let t = &line[a..b];
                    if p.ty.parse_text(t).is_none() {
                        return Err(bad(format!(
                            "value {t:?} of `{}` is not a {}",
                            p.name,
                            p.ty.name()
                        )));
                    }
                    k += 1;
                }
            }
            if k != toks.len() {
                return Err(bad(format!("{} values where the header declares {k}", toks.len())));
            }
        }
        Ok(())
    }

    /// After the last element: anything but trailing whitespace means the counts are wrong.
    pub(crate) fn expect_end(&mut self) -> Result<()> {
        let mut rest = Vec::new();
        self.r.by_ref().take(4096).read_to_end(&mut rest).map_err(|e| Error::io("reading", e))?;
        let junk = match self.encoding {
            Encoding::Ascii => rest.iter().any(|b| !b.is_ascii_whitespace()),
            _ => !rest.is_empty(),
        };
        if junk {
            let what = match self.encoding {
                Encoding::Ascii => format!("line {}", self.line + 1),
                _ => format!("byte {}", self.pos),
            };
            return Err(Error::new(
                ErrorKind::Parse,
                format!(
                    "{what}: data after the last declared element; the element counts are wrong"
                ),
            ));
        }
        Ok(())
    }

    /// Copies `n` records of `el` through unchanged (after checking them).
    pub(crate) fn copy(
        &mut self,
        el: &Element,
        out: &mut impl std::io::Write,
        recs: &mut Records,
        chunk: usize,
    ) -> Result<()> {
        let mut done = 0u64;
        while done < el.count {
            let n = (el.count - done).min(chunk as u64) as usize;
            self.read(el, done, n, recs)?;
            let w = |e| Error::io("writing", e);
            match self.encoding {
                Encoding::Ascii => {
                    for l in &recs.lines[..n] {
                        out.write_all(l.as_bytes()).map_err(w)?;
                        out.write_all(b"\n").map_err(w)?;
                    }
                }
                _ => out.write_all(&recs.buf).map_err(w)?,
            }
            done += n as u64;
        }
        Ok(())
    }
}

impl Body<std::io::BufReader<std::fs::File>> {
    /// The file under the reader, for positional reads (which leave the cursor alone).
    pub(crate) fn file(&self) -> &std::fs::File {
        self.r.get_ref()
    }

    /// Moves past the next `len` bytes, which were read elsewhere (positionally).
    pub(crate) fn skip(&mut self, len: u64) -> Result<()> {
        let to = self.pos + len;
        self.r
            .seek(std::io::SeekFrom::Start(to))
            .map_err(|e| Error::io(format!("seeking to byte {to}"), e))?;
        self.pos = to;
        Ok(())
    }
}

/// Reads a value of scalar type `ty` for property `j` of record `i`.
pub(crate) fn value(recs: &Records, enc: Encoding, ty: Scalar, i: usize, j: usize) -> f64 {
    match enc {
        // Tokens were validated on reading.
        Encoding::Ascii => ty.parse_text(recs.tok(i, j)).unwrap_or(f64::NAN),
        _ => ty.decode(&recs.buf[recs.pos(i, j)..], enc == Encoding::BinaryBe),
    }
}
