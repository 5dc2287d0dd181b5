//! Arrow columns as point clouds (feature `arrow`): zero-copy views over `Float32Array` /
//! `Float64Array` coordinate columns, and transforms of a `RecordBatch`'s x, y, z columns
//! that share every other column with the input.
//!
//! Columnar data is structure-of-arrays already, so an Arrow batch needs no conversion to
//! meet the kernels: [`soa_ref`] borrows three columns' value buffers as a [`SoaRef`].
//!
//! # Writing: why there is no `SoaMut` over an array
//!
//! Arrow buffers are immutable and reference-counted: a `RecordBatch` clone, a slice, an
//! IPC reader and a DataFusion operator may all hold the same bytes. Writing through one of
//! them would change the others behind their backs. So the rule is:
//!
//! - **Uniquely owned buffers** (nobody else holds them, not sliced, no nulls) can be
//!   written in place: [`SoaColumns::<f64>::try_from_arrays`] takes three arrays by value and
//!   succeeds exactly then, giving [`SoaColumns::as_soa_mut`] over the same memory and
//!   [`SoaColumns::into_arrays`] back, with no copy either way.
//! - **Everything else** (the normal case) gets a new output buffer written by the kernel
//!   itself, out of place, in one pass: [`transform_columns`], [`rotate_batch`],
//!   [`transform_batch`], [`rotate_batch_by_quats`]. There is no per-element copy loop: the
//!   kernel reads the input buffers and stores into a fresh 64-byte-aligned one (streaming
//!   stores for large columns), which costs what an in-place pass costs out of cache.
//!
//! # Columns
//!
//! The batch functions find the coordinate columns by name: `x`, `y`, `z` matched
//! case-insensitively (so PDAL's `X`, `Y`, `Z` too) when `names` is `None`, or the three
//! names given (matched exactly). Per-point quaternions come from `qw`, `qx`, `qy`, `qz`
//! (scalar first; case-insensitive) or the four names given. The coordinate columns must
//! be all `Float32` or all `Float64`, the quaternion columns of the same type.
//!
//! The returned batch has the input's schema (the same `SchemaRef`, metadata included) and
//! every column other than the coordinates is the input's `ArrayRef` itself: shared, not
//! copied (`Arc::ptr_eq` holds). The new coordinate columns have no null buffer.
//!
//! # Errors
//!
//! A missing column, a coordinate column of another type (`Int32`, say) or of mixed
//! types is an [`ErrorKind::InvalidArgument`] error naming the column, its type and what was
//! expected. A null in a coordinate or quaternion column is an
//! [`ErrorKind::InvalidArgument`] error naming the column and the row (a null has no value to rotate, and writing one
//! would silently invent a number); the validation policy of [`rotate_batch_by_quats`]
//! governs bad quaternions, not nulls.
//!
//! ```
//! use std::sync::Arc;
//! use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray};
//! use rotbatch::{DRotation, arrow::rotate_batch};
//!
//! let x: ArrayRef = Arc::new(Float64Array::from(vec![1.0, 0.0]));
//! let y: ArrayRef = Arc::new(Float64Array::from(vec![0.0, 1.0]));
//! let z: ArrayRef = Arc::new(Float64Array::from(vec![0.0, 0.0]));
//! let label: ArrayRef = Arc::new(StringArray::from(vec!["a", "b"]));
//! let batch = RecordBatch::try_from_iter([("X", x), ("Y", y), ("Z", z), ("label", label)])
//!     .unwrap();
//! let quarter_turn = DRotation::from_rotation_z(std::f64::consts::FRAC_PI_2);
//! let out = rotate_batch(&batch, &quarter_turn, None)?;
//! let y_out = out.column(1).as_any().downcast_ref::<Float64Array>().unwrap();
//! assert!((y_out.value(0) - 1.0).abs() < 1e-12);
//! assert!(Arc::ptr_eq(out.column(3), batch.column(3))); // shared, not copied
//! # Ok::<(), rotbatch::Error>(())
//! ```

use crate::batch::{BatchReport, QuatBatchRef, Validation, rotate_points};
use crate::dispatch::{Engine, SimdReal};
use crate::points::{SoaMut, SoaRef};
use crate::{Error, ErrorKind, Result, ToAffine3, ToMatrix3};
use arrow_array::types::{Float32Type, Float64Type};
use arrow_array::{Array, ArrayRef, ArrowPrimitiveType, PrimitiveArray, RecordBatch};
use arrow_buffer::{ArrowNativeType, Buffer, MutableBuffer, ScalarBuffer};
use arrow_schema::DataType;
use std::sync::Arc;

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// `f32` and `f64`, tied to their Arrow array types (`Float32Array`, `Float64Array`).
pub trait ArrowReal: SimdReal + ArrowNativeType + sealed::Sealed {
    /// `Float32Type` or `Float64Type`.
    type ArrowType: ArrowPrimitiveType<Native = Self>;
}

impl ArrowReal for f32 {
    type ArrowType = Float32Type;
}

impl ArrowReal for f64 {
    type ArrowType = Float64Type;
}

/// A float column of `T`.
pub type FloatArray<T> = PrimitiveArray<<T as ArrowReal>::ArrowType>;

/// The error for a null in a column that must hold a value in every row.
fn null_error(column: &str, a: &dyn Array) -> Option<Error> {
    let nulls = a.logical_nulls()?;
    let row = (0..a.len()).find(|&i| nulls.is_null(i))?;
    Some(
        Error::new(
            ErrorKind::InvalidArgument,
            format!(
                "column `{column}` row {row}: null ({} nulls in the column); coordinates and \
                 rotations need a value in every row",
                nulls.null_count()
            ),
        )
        .at_index(row),
    )
}

/// Borrows three float columns as a [`SoaRef`] without copying (their value buffers).
///
/// # Errors
/// [`ErrorKind::InvalidArgument`] naming the column (`x`, `y` or `z`) and row of the first
/// null;
/// [`ErrorKind::LengthMismatch`] for columns of different lengths.
///
/// ```
/// use arrow_array::Float32Array;
/// let (x, y, z) = (Float32Array::from(vec![1.0f32]), Float32Array::from(vec![2.0f32]),
///     Float32Array::from(vec![3.0f32]));
/// let soa = rotbatch::arrow::soa_ref(&x, &y, &z)?;
/// assert_eq!(soa.get(0), Some([1.0, 2.0, 3.0]));
/// assert!(std::ptr::eq(soa.x().as_ptr(), x.values().as_ptr())); // no copy
/// # Ok::<(), rotbatch::Error>(())
/// ```
pub fn soa_ref<'a, A>(
    x: &'a PrimitiveArray<A>,
    y: &'a PrimitiveArray<A>,
    z: &'a PrimitiveArray<A>,
) -> Result<SoaRef<'a, A::Native>>
where
    A: ArrowPrimitiveType,
    A::Native: ArrowReal<ArrowType = A>,
{
    for (name, a) in [("x", x), ("y", y), ("z", z)] {
        if let Some(e) = null_error(name, a) {
            return Err(e);
        }
    }
    SoaRef::new(x.values(), y.values(), z.values())
}

/// Three uniquely owned coordinate columns, taken out of their arrays without a copy, to be
/// written in place (see the module docs for when that is possible).
#[derive(Debug)]
pub struct SoaColumns<T: ArrowReal> {
    bufs: [MutableBuffer; 3],
    _t: std::marker::PhantomData<T>,
}

impl<T: ArrowReal> SoaColumns<T> {
    /// Takes the value buffers of `x`, `y`, `z` when each is uniquely owned (no other array,
    /// batch or slice holds it), starts at its allocation and the column has no nulls.
    /// Otherwise gives the arrays back unchanged, as Arrow's own `into_builder` does: the
    /// caller then writes a new buffer instead ([`transform_columns`]).
    ///
    /// ```
    /// use arrow_array::Float64Array;
    /// use rotbatch::{DRotation, Engine, arrow::SoaColumns};
    /// let (x, y, z) = (Float64Array::from(vec![1.0]), Float64Array::from(vec![0.0]),
    ///     Float64Array::from(vec![0.0]));
    /// let shared = x.clone(); // a second owner of x's buffer
    /// let [x, y, z] = SoaColumns::<f64>::try_from_arrays(x, y, z).unwrap_err();
    /// drop(shared);
    /// let mut cols = SoaColumns::<f64>::try_from_arrays(x, y, z).unwrap();
    /// let r = DRotation::from_rotation_z(std::f64::consts::FRAC_PI_2);
    /// Engine::best().par_rotate(&r, cols.as_soa_mut())?;
    /// let [x, y, _] = cols.into_arrays();
    /// assert!(x.value(0).abs() < 1e-12 && (y.value(0) - 1.0).abs() < 1e-12);
    /// # Ok::<(), rotbatch::Error>(())
    /// ```
    #[allow(clippy::result_large_err)]
    pub fn try_from_arrays(
        x: FloatArray<T>,
        y: FloatArray<T>,
        z: FloatArray<T>,
    ) -> std::result::Result<Self, [FloatArray<T>; 3]> {
        let arrays = [x, y, z];
        let n = arrays[0].len();
        if arrays.iter().any(|a| a.null_count() > 0 || a.len() != n) {
            return Err(arrays);
        }
        // Float arrays carry nothing besides values and nulls, so nothing else is lost.
        let taken = arrays.map(|a| a.into_parts().1.into_inner().into_mutable());
        if taken.iter().all(|t| t.is_ok()) {
            let bufs = taken.map(|t| t.unwrap_or_else(|_| unreachable!("all were Ok")));
            return Ok(Self { bufs, _t: std::marker::PhantomData });
        }
        // Give every buffer back as an array again; a taken one moves back without a copy.
        Err(taken.map(|t| {
            let b = match t {
                Ok(m) => Buffer::from(m),
                Err(b) => b,
            };
            FloatArray::<T>::new(ScalarBuffer::from(b), None)
        }))
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.bufs[0].len() / size_of::<T>()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The three columns as a mutable view, over the arrays' own memory.
    pub fn as_soa_mut(&mut self) -> SoaMut<'_, T> {
        let [x, y, z] = &mut self.bufs;
        SoaMut::new(x.typed_data_mut(), y.typed_data_mut(), z.typed_data_mut())
            .unwrap_or_else(|_| unreachable!("the three lengths were checked equal"))
    }

    /// The three columns as arrays again, without a copy.
    pub fn into_arrays(self) -> [FloatArray<T>; 3] {
        self.bufs.map(|m| PrimitiveArray::new(ScalarBuffer::from(Buffer::from(m)), None))
    }
}

/// A zeroed (so never uninitialized), 64-byte-aligned buffer of `n` values; large ones come
/// from the allocator's already-zero pages, so the kernel's stores are the first writes.
fn output_buffer<T: ArrowReal>(n: usize) -> Result<MutableBuffer> {
    let bytes = n.checked_mul(size_of::<T>()).ok_or_else(|| {
        Error::new(ErrorKind::OutOfRange, format!("{n} points do not fit in memory"))
    })?;
    MutableBuffer::try_from_len_zeroed(bytes).map_err(|e| {
        Error::new(ErrorKind::OutOfRange, format!("allocating {bytes} bytes of output: {e}"))
    })
}

fn into_array<T: ArrowReal>(m: MutableBuffer) -> FloatArray<T> {
    FloatArray::<T>::new(ScalarBuffer::from(Buffer::from(m)), None)
}

/// Runs `f(src, dst)` with `dst` three new buffers the length of `src`, returned as arrays.
fn with_output<T: ArrowReal, R>(
    src: SoaRef<'_, T>,
    f: impl FnOnce(SoaRef<'_, T>, SoaMut<'_, T>) -> Result<R>,
) -> Result<([FloatArray<T>; 3], R)> {
    let n = src.len();
    let mut bufs = [output_buffer::<T>(n)?, output_buffer::<T>(n)?, output_buffer::<T>(n)?];
    let r = {
        let [x, y, z] = &mut bufs;
        f(src, SoaMut::new(x.typed_data_mut(), y.typed_data_mut(), z.typed_data_mut())?)?
    };
    Ok((bufs.map(into_array::<T>), r))
}

/// `dst = t(src)` into three new columns: the natural way to transform shared Arrow data.
///
/// The engine's kernel writes the output buffers directly (no copy, then transform);
/// parallel across the current rayon pool above [`Engine::par_threshold`] points.
///
/// # Errors
/// As [`soa_ref`].
pub fn transform_columns<A>(
    engine: &Engine,
    t: &impl ToAffine3<A::Native>,
    x: &PrimitiveArray<A>,
    y: &PrimitiveArray<A>,
    z: &PrimitiveArray<A>,
) -> Result<[PrimitiveArray<A>; 3]>
where
    A: ArrowPrimitiveType,
    A::Native: ArrowReal<ArrowType = A>,
{
    Ok(with_output(soa_ref(x, y, z)?, |s, d| engine.par_transform_into(t, s, d))?.0)
}

/// Finds the column a name asks for: exactly, or case-insensitively for the defaults.
fn find_column(batch: &RecordBatch, name: &str, exact: bool) -> Result<usize> {
    let schema = batch.schema_ref();
    let hit = if exact {
        schema.fields().iter().position(|f| f.name() == name)
    } else {
        schema.fields().iter().position(|f| f.name().eq_ignore_ascii_case(name))
    };
    hit.ok_or_else(|| {
        let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
        Error::new(
            ErrorKind::InvalidArgument,
            format!(
                "no column `{name}`{}; the batch has {}",
                if exact { "" } else { " (matched case-insensitively)" },
                if names.is_empty() { "no columns".to_string() } else { names.join(", ") }
            ),
        )
    })
}

/// Resolves column names to indices: the given names exactly, or the defaults
/// case-insensitively.
pub(crate) fn find_columns<const K: usize>(
    batch: &RecordBatch,
    names: Option<[&str; K]>,
    defaults: [&str; K],
) -> Result<[usize; K]> {
    let mut idx = [0; K];
    for k in 0..K {
        idx[k] = match names {
            Some(n) => find_column(batch, n[k], true)?,
            None => find_column(batch, defaults[k], false)?,
        };
    }
    Ok(idx)
}

/// The float type all the columns share, or an error naming the one that differs.
fn common_float_type(batch: &RecordBatch, idx: &[usize], what: &str) -> Result<DataType> {
    let schema = batch.schema_ref();
    let fields: Vec<_> = idx.iter().map(|&i| schema.field(i)).collect();
    for f in &fields {
        if !matches!(f.data_type(), DataType::Float32 | DataType::Float64) {
            return Err(Error::new(
                ErrorKind::InvalidArgument,
                format!(
                    "{what} column `{}` is {}; expected Float32 or Float64",
                    f.name(),
                    f.data_type()
                ),
            ));
        }
    }
    let t = fields[0].data_type().clone();
    if let Some(f) = fields.iter().find(|f| f.data_type() != &t) {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!(
                "{what} columns are of mixed types (`{}` {t}, `{}` {}); expected one float type",
                fields[0].name(),
                f.name(),
                f.data_type()
            ),
        ));
    }
    Ok(t)
}

fn column<T: ArrowReal>(batch: &RecordBatch, i: usize) -> Result<&FloatArray<T>> {
    batch.column(i).as_any().downcast_ref::<FloatArray<T>>().ok_or_else(|| {
        Error::new(
            ErrorKind::InvalidArgument,
            format!(
                "column `{}` is {}; expected {}",
                batch.schema_ref().field(i).name(),
                batch.column(i).data_type(),
                T::ArrowType::DATA_TYPE
            ),
        )
    })
}

/// Borrows the x, y, z columns of a batch (found as for [`transform_batch`]) as a [`SoaRef`]
/// in their own type, without copying.
///
/// # Errors
/// As [`transform_batch`], and [`ErrorKind::InvalidArgument`] when the columns are not of
/// type `T`.
pub fn batch_soa_ref<'a, T: ArrowReal>(
    batch: &'a RecordBatch,
    names: Option<[&str; 3]>,
) -> Result<SoaRef<'a, T>> {
    let idx = find_columns(batch, names, ["x", "y", "z"])?;
    common_float_type(batch, &idx, "coordinate")?;
    let [x, y, z] = idx.map(|i| column::<T>(batch, i));
    let (x, y, z) = (x?, y?, z?);
    let names = idx.map(|i| batch.schema_ref().field(i).name().as_str());
    for (name, a) in names.iter().zip([x, y, z]) {
        if let Some(e) = null_error(name, a) {
            return Err(e);
        }
    }
    SoaRef::new(x.values(), y.values(), z.values())
}

fn arc<T: ArrowReal>(a: FloatArray<T>) -> ArrayRef {
    Arc::new(a)
}

/// The batch with columns `idx` replaced by `cols`; every other column shared.
fn replace(batch: &RecordBatch, idx: [usize; 3], cols: [ArrayRef; 3]) -> Result<RecordBatch> {
    let mut columns: Vec<ArrayRef> = batch.columns().to_vec();
    for (i, c) in idx.into_iter().zip(cols) {
        columns[i] = c;
    }
    RecordBatch::try_new(batch.schema(), columns)
        .map_err(|e| Error::new(ErrorKind::InvalidArgument, format!("building the batch: {e}")))
}

/// Applies `f` to the batch's coordinates in their own type, into new columns.
fn map_coords(
    batch: &RecordBatch,
    names: Option<[&str; 3]>,
    f32_op: impl FnOnce(SoaRef<'_, f32>, SoaMut<'_, f32>) -> Result<()>,
    f64_op: impl FnOnce(SoaRef<'_, f64>, SoaMut<'_, f64>) -> Result<()>,
) -> Result<RecordBatch> {
    let idx = find_columns(batch, names, ["x", "y", "z"])?;
    let cols = match common_float_type(batch, &idx, "coordinate")? {
        DataType::Float32 => {
            with_output(batch_soa_ref::<f32>(batch, names)?, f32_op)?.0.map(arc::<f32>)
        }
        _ => with_output(batch_soa_ref::<f64>(batch, names)?, f64_op)?.0.map(arc::<f64>),
    };
    replace(batch, idx, cols)
}

/// Rotates the x, y, z columns of `batch` by `r` into a new batch; every other column is
/// shared with `batch` (see the module docs). Float32 columns get `r`'s coefficients
/// rounded to f32 once; parallel across the current rayon pool above the engine's threshold.
///
/// `names`: `None` finds `x`, `y`, `z` case-insensitively; `Some([x, y, z])` names them.
///
/// # Errors
/// See the module docs: missing or wrongly typed columns, nulls.
pub fn rotate_batch(
    batch: &RecordBatch,
    r: &impl ToMatrix3<f64>,
    names: Option<[&str; 3]>,
) -> Result<RecordBatch> {
    let engine = Engine::new()?;
    let m = r.to_matrix3();
    let m32 = m.map(|v| v as f32);
    map_coords(
        batch,
        names,
        |s, d| engine.par_matrix(&m32, s, d),
        |s, d| engine.par_matrix(&m, s, d),
    )
}

/// [`rotate_batch`] for an affine transform (rotation, scale, translation in one pass).
///
/// ```
/// use std::sync::Arc;
/// use arrow_array::{ArrayRef, Float32Array, Int32Array, RecordBatch};
/// use rotbatch::{DTransform, arrow::transform_batch};
/// let col = |v: f32| Arc::new(Float32Array::from(vec![v])) as ArrayRef;
/// let id: ArrayRef = Arc::new(Int32Array::from(vec![7]));
/// let batch = RecordBatch::try_from_iter([("px", col(1.0)), ("py", col(2.0)), ("pz", col(3.0)),
///     ("id", id)]).unwrap();
/// let t = DTransform::from_translation(glam::DVec3::new(10.0, 0.0, 0.0));
/// let out = transform_batch(&batch, &t, Some(["px", "py", "pz"]))?;
/// let px = out.column(0).as_any().downcast_ref::<Float32Array>().unwrap();
/// assert_eq!(px.value(0), 11.0);
/// // Integer coordinates are refused with the column's name and type.
/// let e = transform_batch(&batch, &t, Some(["id", "py", "pz"])).unwrap_err();
/// assert!(e.to_string().contains("`id` is Int32"), "{e}");
/// # Ok::<(), rotbatch::Error>(())
/// ```
///
/// # Errors
/// As [`rotate_batch`].
pub fn transform_batch(
    batch: &RecordBatch,
    t: &impl ToAffine3<f64>,
    names: Option<[&str; 3]>,
) -> Result<RecordBatch> {
    let engine = Engine::new()?;
    let a = t.to_affine3();
    let a32 = a.map(|v| v as f32);
    map_coords(
        batch,
        names,
        |s, d| engine.par_affine(&a32, s, d),
        |s, d| engine.par_affine(&a, s, d),
    )
}

/// Rotates point `i` of `batch` by the quaternion in row `i` of its quaternion columns
/// (`qw, qx, qy, qz`, scalar first, found case-insensitively, or `quat_names`), under the
/// crate's [`Validation`] policy, into a new batch; every other column is shared (the
/// quaternion columns too). Returns what the policy found ([`BatchReport`]); skipped points
/// are copied through unrotated.
///
/// ```
/// use std::sync::Arc;
/// use arrow_array::{ArrayRef, Float64Array, RecordBatch};
/// use rotbatch::{Validation, arrow::rotate_batch_by_quats};
/// let col = |v: Vec<f64>| Arc::new(Float64Array::from(v)) as ArrayRef;
/// let h = 0.5f64.sqrt();
/// let batch = RecordBatch::try_from_iter([
///     ("x", col(vec![1.0, 1.0])), ("y", col(vec![0.0, 0.0])), ("z", col(vec![0.0, 0.0])),
///     ("qw", col(vec![h, 0.0])), ("qx", col(vec![0.0, 0.0])), ("qy", col(vec![0.0, 0.0])),
///     ("qz", col(vec![h, 0.0])),
/// ]).unwrap();
/// let (out, report) = rotate_batch_by_quats(&batch, None, None, Validation::SkipAndFlag)?;
/// assert_eq!(report.skipped, vec![1]); // the zero quaternion
/// let y = out.column(1).as_any().downcast_ref::<Float64Array>().unwrap();
/// assert!((y.value(0) - 1.0).abs() < 1e-12 && y.value(1) == 0.0);
/// assert!(rotate_batch_by_quats(&batch, None, None, Validation::Strict).is_err());
/// # Ok::<(), rotbatch::Error>(())
/// ```
///
/// # Errors
/// As [`rotate_batch`]; quaternion columns of another type than the coordinates; under
/// [`Validation::Strict`], [`ErrorKind::InvalidQuaternion`] or [`ErrorKind::NonFinite`]
/// naming the first bad row.
pub fn rotate_batch_by_quats(
    batch: &RecordBatch,
    names: Option<[&str; 3]>,
    quat_names: Option<[&str; 4]>,
    policy: Validation,
) -> Result<(RecordBatch, BatchReport)> {
    fn run<T: ArrowReal>(
        batch: &RecordBatch,
        names: Option<[&str; 3]>,
        qidx: [usize; 4],
        policy: Validation,
    ) -> Result<([ArrayRef; 3], BatchReport)> {
        let engine = Engine::new()?;
        let q: Vec<&FloatArray<T>> =
            qidx.iter().map(|&i| column::<T>(batch, i)).collect::<Result<_>>()?;
        for (&i, a) in qidx.iter().zip(&q) {
            if let Some(e) = null_error(batch.schema_ref().field(i).name(), *a) {
                return Err(e);
            }
        }
        let src = batch_soa_ref::<T>(batch, names)?;
        let quats = QuatBatchRef::new(q[0].values(), q[1].values(), q[2].values(), q[3].values())?;
        let (cols, report) = with_output(src, |s, d| rotate_points(&engine, quats, s, d, policy))?;
        Ok((cols.map(arc::<T>), report))
    }
    let idx = find_columns(batch, names, ["x", "y", "z"])?;
    let qidx = find_columns(batch, quat_names, ["qw", "qx", "qy", "qz"])?;
    let ty = common_float_type(batch, &idx, "coordinate")?;
    let qty = common_float_type(batch, &qidx, "quaternion")?;
    if ty != qty {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!(
                "the coordinate columns are {ty} but the quaternion columns {qty}; expected one type"
            ),
        ));
    }
    let (cols, report) = match ty {
        DataType::Float32 => run::<f32>(batch, names, qidx, policy)?,
        _ => run::<f64>(batch, names, qidx, policy)?,
    };
    Ok((replace(batch, idx, cols)?, report))
}
