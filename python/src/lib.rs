//! The compiled half of the `rotbatch` Python package.
//!
//! Rotations cross the boundary as flat float64 arrays of quaternions in SoA order
//! (all x, then all y, z, w), the layout `rotbatch.Rotation` keeps, so a stack of N maps to
//! the library's `QuatBatchRef` without a copy. Points cross as contiguous float32 or
//! float64 buffers, interleaved (AoS, an (N, 3) C array) or as three blocks (SoA, an (N, 3)
//! Fortran or (3, N) C array); the Python side chooses and states the layout. Every
//! function here calls the public API of the `rotbatch` crate; nothing re-implements its
//! math.

use std::borrow::Cow;
use std::sync::OnceLock;

use numpy::{
    PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyReadonlyArrayDyn,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;
use rotbatch::batch::{self, QuatBatchRef};
use rotbatch::{DRotation, Engine, ErrorKind, EulerSeq, SimdReal, SoaMut, SoaRef};

mod align;
mod extra;
mod files;

/// The library's error as the Python exception its kind calls for, with its message.
pub(crate) fn py_err(e: rotbatch::Error) -> PyErr {
    match e.kind() {
        ErrorKind::Io => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The engine every call uses: detected (or taken from `ROTBATCH_TIER`) once, since the
/// environment lookup and CPU detection would otherwise cost more than a small apply.
pub(crate) fn engine() -> PyResult<&'static Engine> {
    static ENGINE: OnceLock<Result<Engine, String>> = OnceLock::new();
    ENGINE
        .get_or_init(|| Engine::new().map_err(|e| e.to_string()))
        .as_ref()
        .map_err(|m| PyValueError::new_err(m.clone()))
}

/// A view of N quaternions stored x-block, y-block, z-block, w-block.
#[derive(Clone, Copy)]
pub(crate) struct Quats<'a> {
    pub(crate) c: [&'a [f64]; 4],
}

impl<'a> Quats<'a> {
    pub(crate) fn new(flat: &'a [f64]) -> PyResult<Self> {
        if !flat.len().is_multiple_of(4) {
            return Err(PyValueError::new_err(format!(
                "quaternion buffer of length {} is not 4·N",
                flat.len()
            )));
        }
        let n = flat.len() / 4;
        let (x, r) = flat.split_at(n);
        let (y, r) = r.split_at(n);
        let (z, w) = r.split_at(n);
        Ok(Self { c: [x, y, z, w] })
    }

    pub(crate) fn len(&self) -> usize {
        self.c[0].len()
    }

    /// Rotations `start..end`.
    pub(crate) fn slice(&self, start: usize, end: usize) -> Self {
        Self { c: self.c.map(|c| &c[start..end]) }
    }

    /// The i-th rotation. The stored quaternions are unit (every constructor normalizes), so
    /// the library's renormalization only removes rounding.
    pub(crate) fn get(&self, i: usize) -> PyResult<DRotation> {
        let [x, y, z, w] = self.c;
        DRotation::try_from_xyzw(x[i], y[i], z[i], w[i]).map_err(|e| py_err(e.at_index(i)))
    }

    /// The first rotation (the one a single-rotation call applies).
    pub(crate) fn get_one(&self) -> rotbatch::Result<DRotation> {
        let [x, y, z, w] = self.c.map(|c| c.first().copied().unwrap_or(0.0));
        DRotation::try_from_xyzw(x, y, z, w)
    }

    pub(crate) fn all(&self) -> PyResult<Vec<DRotation>> {
        (0..self.len()).map(|i| self.get(i)).collect()
    }
}

/// Rotations back to the SoA xyzw layout, as a flat array the Python side reshapes.
pub(crate) fn quats_out<'py>(py: Python<'py>, rs: &[DRotation]) -> Bound<'py, PyArray1<f64>> {
    let n = rs.len();
    let mut v = vec![0.0; 4 * n];
    for (i, r) in rs.iter().enumerate() {
        let q = r.to_quat();
        v[i] = q.x;
        v[n + i] = q.y;
        v[2 * n + i] = q.z;
        v[3 * n + i] = q.w;
    }
    PyArray1::from_vec(py, v)
}

fn slice<'a>(a: &'a PyReadonlyArrayDyn<'_, f64>, what: &str) -> PyResult<&'a [f64]> {
    a.as_slice().map_err(|_| {
        PyValueError::new_err(format!("{what}: expected a C-contiguous float64 array"))
    })
}

/// Quaternions given as flat SoA xyzw (any norm) → unit quaternions, same layout.
#[pyfunction]
fn from_quat<'py>(
    py: Python<'py>,
    q: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = Quats::new(slice(&q, "quat")?)?;
    Ok(quats_out(py, &q.all()?))
}

/// Canonical sign (w ≥ 0, then the first non-zero of x, y, z positive).
#[pyfunction]
fn canonical<'py>(
    py: Python<'py>,
    q: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = Quats::new(slice(&q, "quat")?)?;
    let rs: Vec<DRotation> = q.all()?.into_iter().map(DRotation::canonical).collect();
    Ok(quats_out(py, &rs))
}

/// N row-major 3×3 matrices (flat) → quaternions. Matrices that drifted from orthonormal are
/// replaced by their nearest rotation (as scipy accepts them); reflections are refused.
#[pyfunction]
fn from_matrix<'py>(
    py: Python<'py>,
    m: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let m = slice(&m, "matrix")?;
    let rs = m
        .as_chunks::<9>()
        .0
        .iter()
        .enumerate()
        .map(|(i, &rows)| {
            // A rotation within the library's tolerance converts directly; anything else
            // (a drifted or scaled matrix) goes to its nearest rotation, as scipy accepts it.
            // Reflections and non-finite entries are refused either way.
            DRotation::try_from_matrix_coeffs(rows)
                .or_else(|_| {
                    DRotation::from_matrix_orthonormalized(
                        glam::DMat3::from_cols_array(&rows).transpose(),
                    )
                })
                .map_err(|e| py_err(e.at_index(i)))
        })
        .collect::<PyResult<Vec<_>>>()?;
    Ok(quats_out(py, &rs))
}

/// Quaternions → N row-major 3×3 matrices, flat.
#[pyfunction]
fn as_matrix<'py>(
    py: Python<'py>,
    q: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = Quats::new(slice(&q, "quat")?)?;
    let mut v = Vec::with_capacity(9 * q.len());
    for i in 0..q.len() {
        v.extend_from_slice(&q.get(i)?.to_matrix_coeffs());
    }
    Ok(PyArray1::from_vec(py, v))
}

/// Rotation vectors (flat N×3, radians) → quaternions.
#[pyfunction]
fn from_rotvec<'py>(
    py: Python<'py>,
    v: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let v = slice(&v, "rotvec")?;
    let rs = v
        .chunks_exact(3)
        .enumerate()
        .map(|(i, c)| {
            DRotation::try_from_rotation_vector(glam::DVec3::new(c[0], c[1], c[2]))
                .map_err(|e| py_err(e.at_index(i)))
        })
        .collect::<PyResult<Vec<_>>>()?;
    Ok(quats_out(py, &rs))
}

/// Quaternions → rotation vectors (flat N×3, radians, angle in [0, π]).
#[pyfunction]
fn as_rotvec<'py>(
    py: Python<'py>,
    q: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = Quats::new(slice(&q, "quat")?)?;
    let mut v = Vec::with_capacity(3 * q.len());
    for i in 0..q.len() {
        v.extend_from_slice(&q.get(i)?.to_rotation_vector().to_array());
    }
    Ok(PyArray1::from_vec(py, v))
}

/// Rotation angles in [0, π].
#[pyfunction]
fn magnitude<'py>(
    py: Python<'py>,
    q: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = Quats::new(slice(&q, "quat")?)?;
    let v = q.all()?.into_iter().map(DRotation::angle).collect::<Vec<_>>();
    Ok(PyArray1::from_vec(py, v))
}

fn parse_seq(seq: &str) -> PyResult<EulerSeq> {
    seq.parse::<EulerSeq>().map_err(py_err)
}

/// Euler angles (flat N×3, radians) in a three-axis sequence → quaternions.
#[pyfunction]
fn from_euler<'py>(
    py: Python<'py>,
    seq: &str,
    angles: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let seq = parse_seq(seq)?;
    let a = slice(&angles, "angles")?;
    let rs = a
        .chunks_exact(3)
        .enumerate()
        .map(|(i, c)| {
            DRotation::from_euler(seq, [c[0], c[1], c[2]]).map_err(|e| py_err(e.at_index(i)))
        })
        .collect::<PyResult<Vec<_>>>()?;
    Ok(quats_out(py, &rs))
}

/// Quaternions → Euler angles (flat N×3, radians) in `seq`, and whether any was at a
/// gimbal lock (the third angle then set to 0, as scipy does).
#[pyfunction]
fn as_euler<'py>(
    py: Python<'py>,
    seq: &str,
    q: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, bool)> {
    let seq = parse_seq(seq)?;
    let q = Quats::new(slice(&q, "quat")?)?;
    let mut v = Vec::with_capacity(3 * q.len());
    let mut locked = false;
    for i in 0..q.len() {
        let e = q.get(i)?.to_euler(seq);
        locked |= e.gimbal_lock;
        v.extend_from_slice(&e.angles);
    }
    Ok((PyArray1::from_vec(py, v), locked))
}

/// Compositions `a[i] * b[i]` (`b` applied first); a stack of one broadcasts.
#[pyfunction]
fn mul<'py>(
    py: Python<'py>,
    a: PyReadonlyArrayDyn<'py, f64>,
    b: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let a = Quats::new(slice(&a, "a")?)?;
    let b = Quats::new(slice(&b, "b")?)?;
    let n = match (a.len(), b.len()) {
        (x, y) if x == y => x,
        (1, y) => y,
        (x, 1) => x,
        (x, y) => {
            return Err(PyValueError::new_err(format!(
                "Expected equal number of rotations in both or a single rotation in either \
                 object, got {x} rotations in first and {y} rotations in second object."
            )));
        }
    };
    let pick = |q: &Quats<'_>, i: usize| q.get(if q.len() == 1 { 0 } else { i });
    let rs = (0..n).map(|i| Ok(pick(&a, i)? * pick(&b, i)?)).collect::<PyResult<Vec<_>>>()?;
    Ok(quats_out(py, &rs))
}

/// Inverses.
#[pyfunction]
fn inv<'py>(
    py: Python<'py>,
    q: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let q = Quats::new(slice(&q, "quat")?)?;
    let rs: Vec<DRotation> = q.all()?.into_iter().map(DRotation::inverse).collect();
    Ok(quats_out(py, &rs))
}

/// Angles between `a[i]` and `b[i]` (a stack of one broadcasts), radians.
#[pyfunction]
fn angle_between<'py>(
    py: Python<'py>,
    a: PyReadonlyArrayDyn<'py, f64>,
    b: PyReadonlyArrayDyn<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let a = Quats::new(slice(&a, "a")?)?;
    let b = Quats::new(slice(&b, "b")?)?;
    let n = a.len().max(b.len());
    let pick = |q: &Quats<'_>, i: usize| q.get(if q.len() == 1 { 0 } else { i });
    let v =
        (0..n).map(|i| Ok(pick(&a, i)?.angle_to(pick(&b, i)?))).collect::<PyResult<Vec<_>>>()?;
    Ok(PyArray1::from_vec(py, v))
}

// ---------------------------------------------------------------------------------------
// apply

/// Points per task when a call is split across threads: a multiple of every lane width,
/// small enough that a chunk's source and destination stay in L2 between the copy (or
/// deinterleave) and the kernel.
const CHUNK: usize = 8192;

/// Which rotation each point gets.
enum Rot<'a> {
    /// One rotation for every point: the library's matrix kernel.
    One([f64; 9]),
    /// One rotation per point: the library's per-point sandwich kernel.
    Each(Quats<'a>, bool),
}

/// The precisions points come in, and how each gets the `[w, x, y, z]` blocks of the
/// per-point kernels from the stored float64 SoA quaternions.
trait Prec: SimdReal + numpy::Element {
    /// Whether the stored float64 blocks are this precision (usable without conversion).
    const STORED: bool;
    fn quat_blocks<'a>(q: Quats<'a>, inverse: bool, parallel: bool) -> [Cow<'a, [Self]>; 4];
}

/// `v` times `s`, converted to `T`; split across threads for large batches only, where
/// the pool's start-up cost is repaid.
fn convert<T: SimdReal>(v: &[f64], s: f64, parallel: bool) -> Vec<T> {
    if parallel {
        v.par_iter().map(|&a| T::from_f64(a * s)).collect()
    } else {
        v.iter().map(|&a| T::from_f64(a * s)).collect()
    }
}

impl Prec for f64 {
    const STORED: bool = true;
    fn quat_blocks<'a>(q: Quats<'a>, inverse: bool, parallel: bool) -> [Cow<'a, [f64]>; 4] {
        let [x, y, z, w] = q.c;
        if !inverse {
            // The stored blocks are the kernel's input as they are: no copy.
            return [Cow::Borrowed(w), Cow::Borrowed(x), Cow::Borrowed(y), Cow::Borrowed(z)];
        }
        let neg = |v: &[f64]| Cow::Owned(convert::<f64>(v, -1.0, parallel));
        [Cow::Borrowed(w), neg(x), neg(y), neg(z)]
    }
}

impl Prec for f32 {
    const STORED: bool = false;
    fn quat_blocks<'a>(q: Quats<'a>, inverse: bool, parallel: bool) -> [Cow<'a, [f32]>; 4] {
        let s = if inverse { -1.0 } else { 1.0 };
        let [x, y, z, w] = q.c;
        let c = |v: &[f64], s: f64| Cow::Owned(convert::<f32>(v, s, parallel));
        [c(w, 1.0), c(x, s), c(y, s), c(z, s)]
    }
}

fn split3<T>(v: &[T]) -> [&[T]; 3] {
    let n = v.len() / 3;
    let (x, r) = v.split_at(n);
    let (y, z) = r.split_at(n);
    [x, y, z]
}

fn split3_mut<T>(v: &mut [T]) -> [&mut [T]; 3] {
    let n = v.len() / 3;
    let (x, r) = v.split_at_mut(n);
    let (y, z) = r.split_at_mut(n);
    [x, y, z]
}

/// Rotates `dst` (in place when `src` is `None`, else `dst = R·src`). `aos` says the
/// buffers interleave x, y, z; otherwise they hold an x, a y and a z block.
fn rotate_buffers<T: Prec>(
    e: &Engine,
    rot: &Rot<'_>,
    src: Option<&[T]>,
    dst: &mut [T],
    aos: bool,
) -> rotbatch::Result<()> {
    match rot {
        Rot::One(m64) => {
            let m: [T; 9] = m64.map(T::from_f64);
            if !aos {
                let [dx, dy, dz] = split3_mut(dst);
                let d = SoaMut::new(dx, dy, dz)?;
                return match src {
                    Some(s) => {
                        let [sx, sy, sz] = split3(s);
                        e.par_matrix(&m, SoaRef::new(sx, sy, sz)?, d)
                    }
                    None => e.par_matrix_in_place(&m, d),
                };
            }
            let d3 = dst.as_chunks_mut::<3>().0;
            let Some(s) = src else {
                return e.par_aos_matrix_in_place(&m, d3);
            };
            let s3 = s.as_chunks::<3>().0;
            // The library rotates interleaved points in place; copying chunk by chunk right
            // before the kernel keeps it one pass over memory instead of a copy then a pass.
            if d3.len() < e.par_threshold() {
                d3.copy_from_slice(s3);
                return e.aos_matrix_in_place(&m, d3);
            }
            d3.par_chunks_mut(CHUNK).zip(s3.par_chunks(CHUNK)).try_for_each(|(d, s)| {
                d.copy_from_slice(s);
                e.aos_matrix_in_place(&m, d)
            })
        }
        Rot::Each(q, inverse) => {
            let (q, inverse, n) = (*q, *inverse, dst.len() / 3);
            // Forward float64 rotations read the stored blocks as they are. Anything else
            // (float32 points, the inverse) is converted chunk by chunk, in cache, right
            // before the kernel, rather than written out whole and read back.
            let whole = (T::STORED && !inverse).then(|| T::quat_blocks(q, false, false));
            let blocks = |start: usize, end: usize| -> [Cow<'_, [T]>; 4] {
                match &whole {
                    Some(b) => b.each_ref().map(|c| Cow::Borrowed(&c[start..end])),
                    None => T::quat_blocks(q.slice(start, end), inverse, false),
                }
            };
            if !aos {
                let [dx, dy, dz] = split3_mut(dst);
                if let Some([w, x, y, z]) = &whole {
                    let (qb, d) = (QuatBatchRef::new(w, x, y, z)?, SoaMut::new(dx, dy, dz)?);
                    return match src {
                        Some(s) => {
                            let [sx, sy, sz] = split3(s);
                            batch::par_sandwich_per_point(e, qb, SoaRef::new(sx, sy, sz)?, d)
                        }
                        None => batch::par_sandwich_per_point_in_place(e, qb, d),
                    };
                }
                let srcs = src.map(split3);
                let one = |start: usize, d: SoaMut<'_, T>| -> rotbatch::Result<()> {
                    let end = start + d.len();
                    let [w, x, y, z] = blocks(start, end);
                    let qb = QuatBatchRef::new(&w, &x, &y, &z)?;
                    match srcs {
                        Some([sx, sy, sz]) => {
                            let r = start..end;
                            let s = SoaRef::new(&sx[r.clone()], &sy[r.clone()], &sz[r])?;
                            batch::sandwich_per_point(e, qb, s, d)
                        }
                        None => batch::sandwich_per_point_in_place(e, qb, d),
                    }
                };
                if n < e.par_threshold() {
                    return one(0, SoaMut::new(dx, dy, dz)?);
                }
                return dx
                    .par_chunks_mut(CHUNK)
                    .zip(dy.par_chunks_mut(CHUNK))
                    .zip(dz.par_chunks_mut(CHUNK))
                    .enumerate()
                    .try_for_each(|(k, ((cx, cy), cz))| one(k * CHUNK, SoaMut::new(cx, cy, cz)?));
            }
            // Interleaved points: the per-point kernels take SoA, so each chunk is split
            // into three small buffers (in cache), rotated and interleaved back.
            let work = |start: usize, d: &mut [T], s: &[T]| -> rotbatch::Result<()> {
                let m = d.len() / 3;
                let mut buf = vec![T::from_f64(0.0); 3 * m];
                let [bx, by, bz] = split3_mut(&mut buf);
                for (i, p) in s.chunks_exact(3).enumerate() {
                    bx[i] = p[0];
                    by[i] = p[1];
                    bz[i] = p[2];
                }
                let [w, x, y, z] = blocks(start, start + m);
                let qs = QuatBatchRef::new(&w, &x, &y, &z)?;
                batch::sandwich_per_point_in_place(e, qs, SoaMut::new(bx, by, bz)?)?;
                for (i, p) in d.chunks_exact_mut(3).enumerate() {
                    p[0] = bx[i];
                    p[1] = by[i];
                    p[2] = bz[i];
                }
                Ok(())
            };
            if n < e.par_threshold() {
                return match src {
                    Some(s) => work(0, dst, s),
                    None => {
                        let s = dst.to_vec();
                        work(0, dst, &s)
                    }
                };
            }
            match src {
                Some(s) => dst
                    .par_chunks_mut(3 * CHUNK)
                    .zip(s.par_chunks(3 * CHUNK))
                    .enumerate()
                    .try_for_each(|(k, (d, s))| work(k * CHUNK, d, s)),
                None => dst.par_chunks_mut(3 * CHUNK).enumerate().try_for_each(|(k, d)| {
                    let s = d.to_vec();
                    work(k * CHUNK, d, &s)
                }),
            }
        }
    }
}

fn apply_typed<'py, T: Prec>(
    py: Python<'py>,
    rot: &Rot<'_>,
    src: Option<&Bound<'py, PyAny>>,
    dst: &Bound<'py, PyAny>,
    aos: bool,
) -> PyResult<()> {
    let e = engine()?;
    let dst = dst.cast::<PyArrayDyn<T>>()?;
    let mut dw = dst.try_readwrite().map_err(|e| PyValueError::new_err(format!("out: {e}")))?;
    let d =
        dw.as_slice_mut().map_err(|_| PyValueError::new_err("out: expected a contiguous array"))?;
    match src {
        Some(s) => {
            let s = s.cast::<PyArrayDyn<T>>()?;
            let sr = s.try_readonly().map_err(|e| PyValueError::new_err(format!("points: {e}")))?;
            let s = sr
                .as_slice()
                .map_err(|_| PyValueError::new_err("points: expected a contiguous array"))?;
            if s.len() != d.len() {
                return Err(PyValueError::new_err(format!(
                    "out has {} values, the points {}",
                    d.len(),
                    s.len()
                )));
            }
            py.detach(|| rotate_buffers(e, rot, Some(s), d, aos)).map_err(py_err)
        }
        None => py.detach(|| rotate_buffers(e, rot, None, d, aos)).map_err(py_err),
    }
}

/// Rotates points: `dst = R·src`, or `dst` in place when `src` is None. Both arrays are
/// contiguous, of one dtype (float32 or float64) and one layout (`aos`: interleaved x, y, z;
/// else three blocks). `q` holds one rotation (applied to all) or one per point.
#[pyfunction]
#[pyo3(signature = (q, src, dst, aos, inverse))]
fn apply<'py>(
    py: Python<'py>,
    q: PyReadonlyArray1<'py, f64>,
    src: Option<Bound<'py, PyAny>>,
    dst: Bound<'py, PyAny>,
    aos: bool,
    inverse: bool,
) -> PyResult<()> {
    let flat = q.as_slice().map_err(|_| PyValueError::new_err("quat: expected contiguous"))?;
    let q = Quats::new(flat)?;
    let rot = if q.len() == 1 {
        let r = q.get(0)?;
        Rot::One(if inverse { r.inverse() } else { r }.to_matrix_coeffs())
    } else {
        Rot::Each(q, inverse)
    };
    let arr = dst.cast::<numpy::PyUntypedArray>()?;
    if !arr.len().is_multiple_of(3) {
        return Err(PyValueError::new_err("points: expected 3 coordinates per point"));
    }
    if let Rot::Each(q, _) = &rot
        && arr.len() / 3 != q.len()
    {
        return Err(PyValueError::new_err(format!(
            "Expected equal numbers of rotations and vectors , or a single rotation, or a \
             single vector, got {} rotations and {} vectors.",
            q.len(),
            arr.len() / 3
        )));
    }
    if dst.cast::<PyArrayDyn<f32>>().is_ok() {
        apply_typed::<f32>(py, &rot, src.as_ref(), &dst, aos)
    } else if dst.cast::<PyArrayDyn<f64>>().is_ok() {
        apply_typed::<f64>(py, &rot, src.as_ref(), &dst, aos)
    } else {
        Err(PyValueError::new_err("points: expected float32 or float64"))
    }
}

/// The library's own time for the work of one `apply` call, on the caller's arrays: only
/// the library function is timed (no argument handling, no Python), so `bench.py` can set
/// a Python call beside it in the same run, on the same memory. `op`: `soa_into` (one
/// rotation, three blocks in and out: `Engine::par_matrix`, what `par_rotate_into` runs),
/// `aos_in_place` (`Engine::par_aos_matrix_in_place`, what `par_rotate_aos` runs) or
/// `per_point_soa` (`batch::par_sandwich_per_point`; quaternions prepared untimed).
/// Returns seconds.
#[pyfunction]
#[pyo3(signature = (op, q, src, dst))]
fn library_seconds<'py>(
    py: Python<'py>,
    op: &str,
    q: PyReadonlyArray1<'py, f64>,
    src: Option<Bound<'py, PyAny>>,
    dst: Bound<'py, PyAny>,
) -> PyResult<f64> {
    fn run<T: Prec>(
        e: &Engine,
        op: &str,
        q: Quats<'_>,
        src: &[T],
        dst: &mut [T],
    ) -> rotbatch::Result<f64> {
        let m: [T; 9] = q.get_one()?.to_matrix_coeffs().map(T::from_f64);
        let [w, x, y, z] = T::quat_blocks(q, false, true);
        let [sx, sy, sz] = split3(src);
        let t;
        match op {
            "soa_into" => {
                let (s, [dx, dy, dz]) = (SoaRef::new(sx, sy, sz)?, split3_mut(dst));
                let d = SoaMut::new(dx, dy, dz)?;
                t = std::time::Instant::now();
                e.par_matrix(&m, s, d)?;
            }
            // The traffic roof of "soa_into": a copy of the same arrays, same engine.
            "copy_soa" => {
                let (s, [dx, dy, dz]) = (SoaRef::new(sx, sy, sz)?, split3_mut(dst));
                let d = SoaMut::new(dx, dy, dz)?;
                t = std::time::Instant::now();
                e.par_copy(s, d)?;
            }
            "aos_in_place" => {
                let d = dst.as_chunks_mut::<3>().0;
                t = std::time::Instant::now();
                e.par_aos_matrix_in_place(&m, d)?;
            }
            "per_point_soa" => {
                let (s, [dx, dy, dz]) = (SoaRef::new(sx, sy, sz)?, split3_mut(dst));
                let (d, qb) = (SoaMut::new(dx, dy, dz)?, QuatBatchRef::new(&w, &x, &y, &z)?);
                t = std::time::Instant::now();
                batch::par_sandwich_per_point(e, qb, s, d)?;
            }
            _ => {
                return Err(rotbatch::Error::new(
                    ErrorKind::InvalidArgument,
                    format!("unknown operation {op:?}"),
                ));
            }
        }
        Ok(t.elapsed().as_secs_f64())
    }
    fn typed<'py, T: Prec>(
        py: Python<'py>,
        op: &str,
        q: Quats<'_>,
        src: Option<&Bound<'py, PyAny>>,
        dst: &Bound<'py, PyAny>,
    ) -> PyResult<f64> {
        let e = engine()?;
        let mut dw = dst
            .cast::<PyArrayDyn<T>>()?
            .try_readwrite()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let d = dw.as_slice_mut().map_err(|_| PyValueError::new_err("dst: expected contiguous"))?;
        let sr = src.map(|s| s.cast::<PyArrayDyn<T>>().map(|a| a.readonly())).transpose()?;
        let s = match &sr {
            Some(a) => {
                a.as_slice().map_err(|_| PyValueError::new_err("src: expected contiguous"))?
            }
            None => &[],
        };
        py.detach(|| run(e, op, q, s, d)).map_err(py_err)
    }
    let flat = q.as_slice().map_err(|_| PyValueError::new_err("quat: expected contiguous"))?;
    let q = Quats::new(flat)?;
    if dst.cast::<PyArrayDyn<f32>>().is_ok() {
        typed::<f32>(py, op, q, src.as_ref(), &dst)
    } else {
        typed::<f64>(py, op, q, src.as_ref(), &dst)
    }
}

/// The SIMD tier the engine runs and its parallel threshold, for diagnostics.
#[pyfunction]
fn engine_info() -> PyResult<(String, usize)> {
    let e = engine()?;
    Ok((e.tier().name().to_string(), e.par_threshold()))
}

#[pymodule]
fn _rotbatch(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(from_quat, m)?)?;
    m.add_function(wrap_pyfunction!(canonical, m)?)?;
    m.add_function(wrap_pyfunction!(from_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(as_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(from_rotvec, m)?)?;
    m.add_function(wrap_pyfunction!(as_rotvec, m)?)?;
    m.add_function(wrap_pyfunction!(magnitude, m)?)?;
    m.add_function(wrap_pyfunction!(from_euler, m)?)?;
    m.add_function(wrap_pyfunction!(as_euler, m)?)?;
    m.add_function(wrap_pyfunction!(mul, m)?)?;
    m.add_function(wrap_pyfunction!(inv, m)?)?;
    m.add_function(wrap_pyfunction!(angle_between, m)?)?;
    m.add_function(wrap_pyfunction!(apply, m)?)?;
    m.add_function(wrap_pyfunction!(library_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(engine_info, m)?)?;
    extra::register(m)?;
    align::register(m)?;
    files::register(m)?;
    Ok(())
}
