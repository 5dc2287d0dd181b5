//! What every format implements: the neutral model (f64 positions plus named columns) and
//! the reader and writer traits over it.
//!
//! This file names no format. The formats implement [`Source`] and [`Sink`]; the registry
//! in `convert.rs` picks one by [`Format`](super::Format) and drives it, so the arrows run
//! one way: formats → model ← convert.

use super::ply::header::Scalar;
use super::transform::{ChunkTransform, apply_checked, apply_checked_timed};
use crate::{Error, Result};

/// The type of a carried column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// A number of this PLY scalar type (LAS fields map onto the same set).
    Num(Scalar),
    /// Text carried verbatim (extra columns of XYZ/CSV files).
    Text,
}

/// A named column besides x, y, z.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Field {
    pub(crate) name: String,
    pub(crate) kind: Kind,
}

/// The values of one column for the points of a chunk.
#[derive(Debug, Clone)]
pub(crate) enum Column {
    Num(Vec<f64>),
    Text(Vec<String>),
}

impl Column {
    pub(crate) fn clear(&mut self) {
        match self {
            Column::Num(v) => v.clear(),
            Column::Text(v) => v.clear(),
        }
    }
}

/// A chunk of points in the neutral model.
#[derive(Debug, Default)]
pub(crate) struct Chunk {
    pub(crate) x: Vec<f64>,
    pub(crate) y: Vec<f64>,
    pub(crate) z: Vec<f64>,
    /// One per [`Source::fields`] entry.
    pub(crate) cols: Vec<Column>,
    /// Text sources: the file line of each point (for error messages).
    pub(crate) lines: Vec<u64>,
}

impl Chunk {
    pub(crate) fn for_fields(fields: &[Field]) -> Self {
        let cols = fields
            .iter()
            .map(|f| match f.kind {
                Kind::Num(_) => Column::Num(Vec::new()),
                Kind::Text => Column::Text(Vec::new()),
            })
            .collect();
        Self { cols, ..Self::default() }
    }

    pub(crate) fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.lines.clear();
        self.cols.iter_mut().for_each(Column::clear);
    }

    pub(crate) fn len(&self) -> usize {
        self.x.len()
    }
}

/// A reader in the neutral model.
pub(crate) trait Source {
    /// The columns besides x, y, z.
    fn fields(&self) -> &[Field];
    /// The type positions are stored in (f32 or f64).
    fn coord_type(&self) -> Scalar;
    /// The point count, when the header states it.
    fn count(&self) -> Option<u64>;
    /// Replaces `c`'s contents with up to `max` points; returns how many (0 at the end).
    fn next_chunk(&mut self, max: usize, c: &mut Chunk) -> Result<usize>;
    /// What the file holds that the neutral model does not (call after the last chunk).
    fn not_carried(&self) -> Vec<String>;
    /// The format, for `info`: e.g. `PLY binary_little_endian 1.0`.
    fn describe(&self) -> String;
    /// Every declared property with its type, for `info` (x, y, z included).
    fn properties(&self) -> Vec<(String, String)>;
}

/// A writer in the neutral model.
pub(crate) trait Sink {
    fn write(&mut self, c: &Chunk) -> Result<()>;
    fn finish(self: Box<Self>) -> Result<()>;
}

/// Normals columns (nx, ny, nz), when all three are numeric.
pub(crate) fn normal_columns(fields: &[Field]) -> Option<[usize; 3]> {
    let find = |n: &str| {
        fields.iter().position(|f| f.name.eq_ignore_ascii_case(n) && matches!(f.kind, Kind::Num(_)))
    };
    Some([find("nx")?, find("ny")?, find("nz")?])
}

/// The column a timed transform takes its times from (matched case-insensitively; text
/// columns of CSV files are parsed as numbers);
/// an error listing the columns there are when there is none.
pub(crate) fn time_column(fields: &[Field], name: &str) -> Result<usize> {
    if let Some(i) = fields.iter().position(|f| f.name.eq_ignore_ascii_case(name)) {
        return Ok(i);
    }
    let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
    Err(Error::new(
        crate::ErrorKind::InvalidArgument,
        format!(
            "no point field `{name}` to take times from; the points have x, y, z{}{} \
             (choose one with --time-field)",
            if names.is_empty() { "" } else { ", " },
            names.join(", ")
        ),
    ))
}

/// Transforms a chunk in place (positions, and normals when present). With `times` (the
/// index of the time column, for a timed transform), each point goes through the transform
/// at its own time and normals through its rotation alone.
pub(crate) fn transform_chunk(
    t: &dyn ChunkTransform,
    c: &mut Chunk,
    normals: Option<[usize; 3]>,
    times: Option<usize>,
    base: u64,
) -> Result<()> {
    let line_of = |e: Error, c: &Chunk| -> Error {
        let idx = e
            .message()
            .strip_prefix("point ")
            .and_then(|m| m.split(':').next())
            .and_then(|n| n.parse::<u64>().ok());
        match idx.and_then(|i| c.lines.get((i - base) as usize)) {
            Some(l) => e.context(format_args!("line {l}")),
            None => e,
        }
    };
    // Taken out for the call and put back after, so the coordinates can be borrowed
    // mutably beside it.
    let tcol = match times.map(|k| (k, &mut c.cols[k])) {
        None => None,
        Some((k, Column::Num(v))) => Some((k, std::mem::take(v), true)),
        Some((k, Column::Text(v))) => {
            let parsed: std::result::Result<Vec<f64>, usize> =
                v.iter().enumerate().map(|(i, s)| s.trim().parse::<f64>().map_err(|_| i)).collect();
            match parsed {
                Ok(tv) => Some((k, tv, false)),
                Err(i) => {
                    let e = Error::new(
                        crate::ErrorKind::Parse,
                        format!("point {}: time {:?} is not a number", base + i as u64, v[i]),
                    );
                    return Err(line_of(e, c));
                }
            }
        }
    };
    let r = {
        let Chunk { x, y, z, .. } = c;
        match &tcol {
            None => apply_checked(t, false, base, x, y, z),
            Some((_, tv, _)) => apply_checked_timed(t, false, base, tv, x, y, z),
        }
    };
    let r = r.and_then(|()| match (normals, &tcol) {
        (Some([a, b, d]), _) => {
            let mut take = |k: usize| match &mut c.cols[k] {
                Column::Num(v) => std::mem::take(v),
                Column::Text(_) => Vec::new(),
            };
            let (mut nx, mut ny, mut nz) = (take(a), take(b), take(d));
            let r = match &tcol {
                None => apply_checked(t, true, base, &mut nx, &mut ny, &mut nz),
                Some((_, tv, _)) => {
                    apply_checked_timed(t, true, base, tv, &mut nx, &mut ny, &mut nz)
                }
            };
            c.cols[a] = Column::Num(nx);
            c.cols[b] = Column::Num(ny);
            c.cols[d] = Column::Num(nz);
            r
        }
        (None, _) => Ok(()),
    });
    // Numeric times go back where they came from; text ones were only copied.
    if let Some((k, tv, true)) = tcol {
        c.cols[k] = Column::Num(tv);
    }
    r.map_err(|e| line_of(e, c))
}

/// Positions' count and bounds after the transform: what writers with a header need first.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stats {
    pub(crate) count: u64,
    pub(crate) min: [f64; 3],
    pub(crate) max: [f64; 3],
}

impl Stats {
    pub(crate) fn new() -> Self {
        Self { count: 0, min: [f64::INFINITY; 3], max: [f64::NEG_INFINITY; 3] }
    }

    pub(crate) fn add(&mut self, c: &Chunk) {
        self.count += c.len() as u64;
        for (k, v) in [&c.x, &c.y, &c.z].into_iter().enumerate() {
            for &p in v.iter() {
                self.min[k] = self.min[k].min(p);
                self.max[k] = self.max[k].max(p);
            }
        }
    }
}
