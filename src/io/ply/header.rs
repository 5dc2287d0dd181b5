//! PLY header: the element and property declarations that say how to read the body.

use crate::{Error, ErrorKind, Result};
use std::io::BufRead;

/// Longest header accepted: real headers are a few hundred bytes, and a missing
/// `end_header` in a binary file must not make us read gigabytes looking for it.
const MAX_HEADER: usize = 1 << 20;

/// How the body is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Encoding {
    Ascii,
    BinaryLe,
    BinaryBe,
}

impl Encoding {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Encoding::Ascii => "ascii",
            Encoding::BinaryLe => "binary_little_endian",
            Encoding::BinaryBe => "binary_big_endian",
        }
    }
}

/// The eight PLY scalar types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    /// Size in bytes in a binary body.
    pub(crate) fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    /// The canonical header spelling.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Self::I8 => "char",
            Self::U8 => "uchar",
            Self::I16 => "short",
            Self::U16 => "ushort",
            Self::I32 => "int",
            Self::U32 => "uint",
            Self::F32 => "float",
            Self::F64 => "double",
        }
    }

    pub(crate) fn is_float(self) -> bool {
        matches!(self, Self::F32 | Self::F64)
    }

    /// Decodes one value (exactly: every PLY scalar fits in f64).
    pub(crate) fn decode(self, b: &[u8], big: bool) -> f64 {
        macro_rules! get {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                (if big { <$t>::from_be_bytes(a) } else { <$t>::from_le_bytes(a) }) as f64
            }};
        }
        match self {
            Self::I8 => b[0] as i8 as f64,
            Self::U8 => b[0] as f64,
            Self::I16 => get!(i16, 2),
            Self::U16 => get!(u16, 2),
            Self::I32 => get!(i32, 4),
            Self::U32 => get!(u32, 4),
            Self::F32 => get!(f32, 4),
            Self::F64 => get!(f64, 8),
        }
    }

    /// Encodes `v` (already known to be representable) into `out`.
    pub(crate) fn encode(self, v: f64, big: bool, out: &mut Vec<u8>) {
        macro_rules! put {
            ($t:ty) => {{
                let v = v as $t;
                out.extend_from_slice(&if big { v.to_be_bytes() } else { v.to_le_bytes() });
            }};
        }
        match self {
            Self::I8 => put!(i8),
            Self::U8 => put!(u8),
            Self::I16 => put!(i16),
            Self::U16 => put!(u16),
            Self::I32 => put!(i32),
            Self::U32 => put!(u32),
            Self::F32 => put!(f32),
            Self::F64 => put!(f64),
        }
    }

    /// Checks that a text token is a valid value of this type.
    pub(crate) fn parse_text(self, tok: &str) -> Option<f64> {
        match self {
            // Parse f32 directly: going through f64 could round twice.
            Self::F32 => return tok.parse::<f32>().ok().map(f64::from),
            Self::F64 => return tok.parse::<f64>().ok(),
            _ => {}
        }
        let v: i64 = tok.parse().ok()?;
        let (lo, hi) = match self {
            Self::I8 => (i8::MIN as i64, i8::MAX as i64),
            Self::U8 => (0, u8::MAX as i64),
            Self::I16 => (i16::MIN as i64, i16::MAX as i64),
            Self::U16 => (0, u16::MAX as i64),
            Self::I32 => (i32::MIN as i64, i32::MAX as i64),
            _ => (0, u32::MAX as i64),
        };
        (lo..=hi).contains(&v).then_some(v as f64)
    }
}

/// A property: a scalar or a list (count type, item type).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Property {
    pub(crate) name: String,
    pub(crate) count: Option<Scalar>,
    pub(crate) ty: Scalar,
}

impl Property {
    /// `float`, or `list uchar int`.
    pub(crate) fn type_name(&self) -> String {
        match self.count {
            Some(c) => format!("list {} {}", c.name(), self.ty.name()),
            None => self.ty.name().to_string(),
        }
    }
}

/// An element declaration with its properties.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Element {
    pub(crate) name: String,
    pub(crate) count: u64,
    pub(crate) props: Vec<Property>,
}

impl Element {
    /// Record size in bytes when the element has no list property.
    pub(crate) fn fixed_size(&self) -> Option<usize> {
        self.props.iter().try_fold(0, |s, p| p.count.is_none().then_some(s + p.ty.size()))
    }

    pub(crate) fn find(&self, name: &str) -> Option<usize> {
        self.props.iter().position(|p| p.name == name)
    }
}

/// A parsed header, with its bytes kept so a same-format output reproduces it exactly.
#[derive(Debug, Clone)]
pub(crate) struct Header {
    pub(crate) encoding: Encoding,
    pub(crate) elements: Vec<Element>,
    pub(crate) comments: Vec<String>,
    pub(crate) obj_info: Vec<String>,
    pub(crate) raw: Vec<u8>,
    /// Number of header lines (the body's first line is `lines + 1`).
    pub(crate) lines: u64,
}

fn perr(line: u64, msg: impl std::fmt::Display) -> Error {
    Error::new(ErrorKind::Parse, format!("line {line}: {msg}"))
}

impl Header {
    /// Reads the header, leaving `r` at the first byte of the body.
    pub(crate) fn read<R: BufRead>(r: &mut R) -> Result<Self> {
        let mut raw = Vec::new();
        let mut line = Vec::new();
        let mut n = 0u64;
        let mut encoding = None;
        let mut elements: Vec<Element> = Vec::new();
        let (mut comments, mut obj_info) = (Vec::new(), Vec::new());
        loop {
            line.clear();
            let got =
                std::io::Read::take(&mut *r, (MAX_HEADER - raw.len().min(MAX_HEADER)) as u64 + 1)
                    .read_until(b'\n', &mut line)
                    .map_err(|e| Error::io("reading the PLY header", e))?;
            n += 1;
            if got == 0 {
                return Err(perr(n, "file ends inside the header; expected `end_header`"));
            }
            raw.extend_from_slice(&line);
            if raw.len() > MAX_HEADER {
                return Err(perr(n, format!("no `end_header` in the first {MAX_HEADER} bytes")));
            }
            let text = std::str::from_utf8(&line)
                .map_err(|_| perr(n, "header line is not ASCII text"))?
                .trim_end_matches(['\n', '\r']);
            if n == 1 {
                if text.trim_end() != "ply" {
                    return Err(perr(1, "not a PLY file: expected the magic line `ply`"));
                }
                continue;
            }
            let mut words = text.split_whitespace();
            let keyword = words.next().unwrap_or("");
            match keyword {
                "" => {}
                "comment" => comments.push(rest_after(text, "comment")),
                "obj_info" => obj_info.push(rest_after(text, "obj_info")),
                "format" => {
                    let enc = match words.next() {
                        Some("ascii") => Encoding::Ascii,
                        Some("binary_little_endian") => Encoding::BinaryLe,
                        Some("binary_big_endian") => Encoding::BinaryBe,
                        other => {
                            return Err(Error::new(
                                ErrorKind::Unsupported,
                                format!(
                                    "line {n}: unknown format {:?}; expected ascii, \
                                     binary_little_endian or binary_big_endian",
                                    other.unwrap_or("")
                                ),
                            ));
                        }
                    };
                    match words.next() {
                        Some("1.0") | Some("1") => {}
                        v => {
                            return Err(Error::new(
                                ErrorKind::Unsupported,
                                format!(
                                    "line {n}: PLY version {:?}; expected 1.0",
                                    v.unwrap_or("")
                                ),
                            ));
                        }
                    }
                    if encoding.replace(enc).is_some() {
                        return Err(perr(n, "second `format` line"));
                    }
                }
                "element" => {
                    let (Some(name), Some(count), None) =
                        (words.next(), words.next(), words.next())
                    else {
                        return Err(perr(n, "expected `element NAME COUNT`"));
                    };
                    let count = count.parse::<u64>().map_err(|_| {
                        perr(n, format!("element count {count:?} is not a non-negative integer"))
                    })?;
                    if elements.iter().any(|e| e.name == name) {
                        return Err(perr(n, format!("element `{name}` declared twice")));
                    }
                    elements.push(Element { name: name.to_string(), count, props: Vec::new() });
                }
                "property" => {
                    let Some(el) = elements.last_mut() else {
                        return Err(perr(n, "`property` before any `element`"));
                    };
                    let words: Vec<&str> = words.collect();
                    let ty = |s: &str| {
                        Scalar::parse(s).ok_or_else(|| {
                            Error::new(
                                ErrorKind::Unsupported,
                                format!(
                                    "line {n}: unknown property type {s:?}; expected one of char \
                                     uchar short ushort int uint float double (or int8 … float64)"
                                ),
                            )
                        })
                    };
                    let prop = match words.as_slice() {
                        ["list", c, t, name] => {
                            let c = ty(c)?;
                            if c.is_float() {
                                return Err(perr(n, "list count type must be an integer type"));
                            }
                            Property { name: name.to_string(), count: Some(c), ty: ty(t)? }
                        }
                        [t, name] if *t != "list" => {
                            Property { name: name.to_string(), count: None, ty: ty(t)? }
                        }
                        _ => {
                            return Err(perr(
                                n,
                                "expected `property TYPE NAME` or `property list COUNT TYPE NAME`",
                            ));
                        }
                    };
                    if el.find(&prop.name).is_some() {
                        return Err(perr(n, format!("property `{}` declared twice", prop.name)));
                    }
                    el.props.push(prop);
                }
                "end_header" => break,
                other => return Err(perr(n, format!("unknown header keyword `{other}`"))),
            }
        }
        let encoding = encoding.ok_or_else(|| perr(2, "missing `format` line"))?;
        Ok(Self { encoding, elements, comments, obj_info, raw, lines: n })
    }
}

fn rest_after(text: &str, keyword: &str) -> String {
    let rest = text.trim_start().strip_prefix(keyword).unwrap_or("");
    rest.strip_prefix([' ', '\t']).unwrap_or(rest).to_string()
}

/// Writes a header with the given declarations (for converted outputs).
pub(crate) fn write_header(
    out: &mut Vec<u8>,
    encoding: Encoding,
    comments: &[String],
    elements: &[Element],
) {
    use std::fmt::Write;
    let mut s = String::from("ply\n");
    let _ = writeln!(s, "format {} 1.0", encoding.name());
    for c in comments {
        let _ = writeln!(s, "comment {c}");
    }
    for e in elements {
        let _ = writeln!(s, "element {} {}", e.name, e.count);
        for p in &e.props {
            let _ = writeln!(s, "property {} {}", p.type_name(), p.name);
        }
    }
    s.push_str("end_header\n");
    out.extend_from_slice(s.as_bytes());
}
