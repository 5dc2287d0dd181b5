//! PLY in the neutral model (for conversions and `info`).

use super::body::{Body, Records, value};
use super::header::{Element, Encoding, Header, Property, Scalar, write_header};
use super::{VertexPlan, plan, vertex_element};
use crate::io::model::{Chunk, Column, Field, Kind, Sink, Source};
use crate::io::output;
use crate::{Error, ErrorKind, Result};
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Reads the vertex element's scalar properties.
pub(crate) struct PlySource {
    header: Header,
    vertex: Element,
    plan: VertexPlan,
    /// (property index, field) for every carried scalar property.
    carried: Vec<usize>,
    fields: Vec<Field>,
    body: Body<BufReader<File>>,
    recs: Records,
    done: u64,
    skipped_before: bool,
}

impl PlySource {
    pub(crate) fn open(path: &Path) -> Result<Self> {
        let f = File::open(path).map_err(|e| Error::io("opening", e))?;
        let mut r = BufReader::with_capacity(1 << 16, f);
        let header = Header::read(&mut r)?;
        let vertex = vertex_element(&header)?.clone();
        let plan = plan(&vertex)?;
        let mut carried = Vec::new();
        let mut fields = Vec::new();
        for (j, p) in vertex.props.iter().enumerate() {
            if p.count.is_none() && !plan.pos.contains(&j) {
                carried.push(j);
                fields.push(Field { name: p.name.clone(), kind: Kind::Num(p.ty) });
            }
        }
        let body = Body::new(r, header.encoding, header.raw.len() as u64, header.lines);
        Ok(Self {
            header,
            vertex,
            plan,
            carried,
            fields,
            body,
            recs: Records::default(),
            done: 0,
            skipped_before: false,
        })
    }
}

impl Source for PlySource {
    fn fields(&self) -> &[Field] {
        &self.fields
    }

    fn coord_type(&self) -> Scalar {
        self.plan.ty
    }

    fn count(&self) -> Option<u64> {
        Some(self.vertex.count)
    }

    fn next_chunk(&mut self, max: usize, c: &mut Chunk) -> Result<usize> {
        if !self.skipped_before {
            // Elements declared before `vertex` have to be read past.
            for el in self.header.elements.iter().take_while(|e| e.name != "vertex") {
                self.body.copy(el, &mut std::io::sink(), &mut self.recs, max)?;
            }
            self.skipped_before = true;
        }
        c.clear();
        let n = (self.vertex.count - self.done).min(max as u64) as usize;
        if n == 0 {
            return Ok(0);
        }
        self.body.read(&self.vertex, self.done, n, &mut self.recs)?;
        let enc = self.body.encoding;
        let props = &self.vertex.props;
        for (k, v) in [&mut c.x, &mut c.y, &mut c.z].into_iter().enumerate() {
            let j = self.plan.pos[k];
            v.extend((0..n).map(|i| value(&self.recs, enc, props[j].ty, i, j)));
        }
        for (col, &j) in c.cols.iter_mut().zip(&self.carried) {
            if let Column::Num(v) = col {
                v.extend((0..n).map(|i| value(&self.recs, enc, props[j].ty, i, j)));
            }
        }
        if enc == Encoding::Ascii {
            c.lines.extend_from_slice(&self.recs.line_no);
        }
        self.done += n as u64;
        Ok(n)
    }

    fn not_carried(&self) -> Vec<String> {
        let mut w = Vec::new();
        for p in self.vertex.props.iter().filter(|p| p.count.is_some()) {
            w.push(format!("dropped vertex list property `{}` ({})", p.name, p.type_name()));
        }
        for e in self.header.elements.iter().filter(|e| e.name != "vertex") {
            w.push(format!("dropped element `{}` ({} records)", e.name, e.count));
        }
        if !self.header.comments.is_empty() || !self.header.obj_info.is_empty() {
            w.push(format!(
                "dropped {} header comment/obj_info line(s)",
                self.header.comments.len() + self.header.obj_info.len()
            ));
        }
        w
    }

    fn describe(&self) -> String {
        format!("PLY {} 1.0", self.header.encoding.name())
    }

    fn properties(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        for e in &self.header.elements {
            for p in &e.props {
                let name = if e.name == "vertex" {
                    p.name.clone()
                } else {
                    format!("{}.{}", e.name, p.name)
                };
                out.push((name, p.type_name()));
            }
        }
        out
    }
}

/// Writes a binary little-endian PLY with one vertex element.
pub(crate) struct PlySink {
    w: BufWriter<File>,
    temp: PathBuf,
    coord: Scalar,
    /// Output type of each field (numbers keep theirs; text becomes double).
    types: Vec<Scalar>,
    names: Vec<String>,
    expected: u64,
    written: u64,
    buf: Vec<u8>,
}

impl PlySink {
    pub(crate) fn new(
        file: File,
        temp: &Path,
        fields: &[Field],
        coord: Scalar,
        count: u64,
        warnings: &mut Vec<String>,
    ) -> Result<Self> {
        let mut props = Vec::new();
        let coord = if coord.is_float() { coord } else { Scalar::F64 };
        for n in ["x", "y", "z"] {
            props.push(Property { name: n.into(), count: None, ty: coord });
        }
        let mut types = Vec::new();
        let mut names = Vec::new();
        for f in fields {
            // PLY names are single words.
            let name: String =
                f.name.chars().map(|ch| if ch.is_whitespace() { '_' } else { ch }).collect();
            let ty = match f.kind {
                Kind::Num(t) => t,
                Kind::Text => {
                    warnings.push(format!(
                        "text column `{}` written as PLY double (values must be numbers)",
                        f.name
                    ));
                    Scalar::F64
                }
            };
            props.push(Property { name: name.clone(), count: None, ty });
            types.push(ty);
            names.push(name);
        }
        // A PLY reader (this one included) takes nx ny nz as a normal only all together: a
        // file with some of them would not read back.
        let normal: Vec<&str> =
            ["nx", "ny", "nz"].into_iter().filter(|n| names.iter().any(|m| m == n)).collect();
        if !normal.is_empty() && normal.len() < 3 {
            return Err(Error::new(
                ErrorKind::Unsupported,
                format!(
                    "PLY output: the columns have {} but not all of nx, ny, nz; a PLY normal \
                     needs all three (rename the column or add the others)",
                    normal.join(", ")
                ),
            ));
        }
        let mut w = output::buffered(file);
        let mut head = Vec::new();
        let el = Element { name: "vertex".into(), count, props };
        write_header(&mut head, Encoding::BinaryLe, &[], std::slice::from_ref(&el));
        w.write_all(&head).map_err(|e| Error::io(format!("writing {}", temp.display()), e))?;
        Ok(Self {
            w,
            temp: temp.to_path_buf(),
            coord,
            types,
            names,
            expected: count,
            written: 0,
            buf: Vec::new(),
        })
    }
}

impl Sink for PlySink {
    fn write(&mut self, c: &Chunk) -> Result<()> {
        self.buf.clear();
        for i in 0..c.len() {
            for v in [c.x[i], c.y[i], c.z[i]] {
                self.coord.encode(v, false, &mut self.buf);
            }
            for (k, col) in c.cols.iter().enumerate() {
                let v = match col {
                    Column::Num(v) => v[i],
                    Column::Text(t) => t[i].parse::<f64>().map_err(|_| {
                        let at = c.lines.get(i).map(|l| format!("line {l}: ")).unwrap_or_default();
                        Error::new(
                            ErrorKind::Unsupported,
                            format!(
                                "{at}column `{}` value {:?} is not a number, and PLY holds only numbers",
                                self.names[k], t[i]
                            ),
                        )
                    })?,
                };
                self.types[k].encode(v, false, &mut self.buf);
            }
        }
        self.written += c.len() as u64;
        self.w
            .write_all(&self.buf)
            .map_err(|e| Error::io(format!("writing {}", self.temp.display()), e))
    }

    fn finish(self: Box<Self>) -> Result<()> {
        if self.written != self.expected {
            return Err(Error::new(
                ErrorKind::Io,
                format!("wrote {} vertices where the header says {}", self.written, self.expected),
            ));
        }
        output::finish(self.w, &self.temp)
    }
}
