//! `info`: what a file holds, read in one streaming pass.

use super::Format;
use super::convert::open_source;
use super::model::Chunk;
use crate::Result;
use std::fmt;
use std::path::Path;

/// One property (column, field) of a point-cloud file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PropertyInfo {
    /// Its name; for PLY elements other than `vertex`, `element.property`.
    pub name: String,
    /// Its type as the file declares it (e.g. `float`, `list uchar int`, `u16`, `text`).
    pub ty: String,
}

/// Summary of a point-cloud file, as printed by `rotbatch info`.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudInfo {
    /// The format chosen by extension.
    pub format: Format,
    /// The format in detail, e.g. `PLY binary_little_endian 1.0` or `LAS 1.4, point format 6`.
    pub detail: String,
    /// Number of points.
    pub points: u64,
    /// Declared properties with their types.
    pub properties: Vec<PropertyInfo>,
    /// Smallest and largest x, y, z; None for an empty file.
    pub bounds: Option<([f64; 3], [f64; 3])>,
    /// Mean of the points; None for an empty file.
    pub centroid: Option<[f64; 3]>,
}

/// Reads `path` once and summarizes it.
///
/// The centroid is accumulated relative to the first point, so files with large absolute
/// coordinates (UTM, ECEF) do not lose digits to the running sum.
pub fn read_info(path: &Path) -> Result<CloudInfo> {
    let format = Format::from_path(path)?;
    let name = path.display();
    let mut src = open_source(path, format).map_err(|e| e.context(&name))?;
    let mut c = Chunk::for_fields(src.fields());
    let mut n = 0u64;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut origin: Option<[f64; 3]> = None;
    let mut sum = [0.0f64; 3];
    loop {
        let k =
            src.next_chunk(super::DEFAULT_CHUNK_POINTS, &mut c).map_err(|e| e.context(&name))?;
        if k == 0 {
            break;
        }
        let o = *origin.get_or_insert([c.x[0], c.y[0], c.z[0]]);
        for (a, v) in [&c.x, &c.y, &c.z].into_iter().enumerate() {
            let mut s = 0.0;
            for &p in v.iter() {
                lo[a] = lo[a].min(p);
                hi[a] = hi[a].max(p);
                s += p - o[a];
            }
            sum[a] += s;
        }
        n += k as u64;
    }
    let centroid = origin.map(|o| [0, 1, 2].map(|a| o[a] + sum[a] / n as f64));
    Ok(CloudInfo {
        format,
        detail: src.describe(),
        points: n,
        properties: src
            .properties()
            .into_iter()
            .map(|(name, ty)| PropertyInfo { name, ty })
            .collect(),
        bounds: (n > 0).then_some((lo, hi)),
        centroid,
    })
}

impl fmt::Display for CloudInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "format:     {}", self.detail)?;
        writeln!(f, "points:     {}", self.points)?;
        writeln!(f, "properties:")?;
        let w = self.properties.iter().map(|p| p.name.len()).max().unwrap_or(0);
        for p in &self.properties {
            writeln!(f, "  {:w$}  {}", p.name, p.ty)?;
        }
        match (self.bounds, self.centroid) {
            (Some((lo, hi)), Some(c)) => {
                writeln!(f, "bounds:     min {} {} {}", lo[0], lo[1], lo[2])?;
                writeln!(f, "            max {} {} {}", hi[0], hi[1], hi[2])?;
                writeln!(f, "centroid:   {} {} {}", c[0], c[1], c[2])
            }
            _ => writeln!(f, "bounds:     (no points)"),
        }
    }
}
