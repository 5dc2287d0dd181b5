//! Arrow columns through the rotbatch engine: the value slices of the x, y, z arrays are
//! borrowed as a `SoaRef` (no copy), the kernel writes three freshly allocated buffers, and
//! those become the children of the `{x, y, z}` struct that the functions return.

use std::sync::Arc;

use datafusion::arrow::array::{Array, ArrayRef, AsArray, PrimitiveArray, StructArray};
use datafusion::arrow::buffer::{NullBuffer, ScalarBuffer};
use datafusion::arrow::datatypes::{ArrowNativeType, ArrowPrimitiveType, DataType, Field, Fields};
use datafusion::common::{DataFusionError, Result};
use rotbatch::batch::{Validation, rotate_points};
use rotbatch::{Engine, QuatBatchRef, Real, SimdReal, SoaMut, SoaRef};

/// One map for every row, in f64 (the function arguments are f64); rounded to the column
/// type once per batch, so f32 columns get the nearest f32 matrix of the f64 rotation.
#[derive(Clone, Copy, Debug)]
pub(crate) enum FixedMap {
    /// A row-major 3×3 rotation matrix.
    Matrix([f64; 9]),
    /// A row-major 3×4 affine map (rotation, scale, translation in one pass).
    Affine([f64; 12]),
}

/// The fields of the returned struct: `x`, `y`, `z`, all of the coordinate type. Nullable,
/// because a null coordinate gives a null point.
pub(crate) fn point_fields(value: &DataType) -> Fields {
    Fields::from(vec![
        Field::new("x", value.clone(), true),
        Field::new("y", value.clone(), true),
        Field::new("z", value.clone(), true),
    ])
}

/// The type the coordinates are computed in: f32 when every coordinate column is f32
/// (points stay as small as they came), f64 otherwise.
pub(crate) fn coordinate_type(types: &[DataType]) -> DataType {
    if types.iter().all(|t| *t == DataType::Float32) {
        DataType::Float32
    } else {
        DataType::Float64
    }
}

/// Applies `map` to the points of `xyz` (arrays of the primitive type `T`).
pub(crate) fn apply_fixed<T>(
    engine: &Engine,
    map: FixedMap,
    xyz: [&ArrayRef; 3],
) -> Result<ArrayRef>
where
    T: ArrowPrimitiveType,
    T::Native: SimdReal,
{
    let [x, y, z] = xyz.map(|a| a.as_primitive::<T>());
    let nulls = union_nulls(&[x.nulls(), y.nulls(), z.nulls()]);
    let n = x.len();
    let src = SoaRef::new(x.values(), y.values(), z.values()).map_err(library)?;
    let mut out = Output::<T::Native>::zeroed(n);
    // Values under a null slot are arbitrary; the matrix kernels never fail on any value,
    // and the null mask hides what they produce there.
    match map {
        FixedMap::Matrix(m) => engine.par_matrix(&m.map(T::Native::from_f64), src, out.view()?),
        FixedMap::Affine(a) => engine.par_affine(&a.map(T::Native::from_f64), src, out.view()?),
    }
    .map_err(library)?;
    Ok(out.into_struct::<T>(nulls))
}

/// Rotates point `i` of `xyz` by quaternion `i` of `wxyz` (scalar first), under the
/// library's `Validation::Strict`: a zero, non-finite or non-unit quaternion or a non-finite
/// point is an error naming the row. Rows that are null in any input give a null point.
pub(crate) fn apply_per_row<T>(
    engine: &Engine,
    name: &str,
    xyz: [&ArrayRef; 3],
    wxyz: [&ArrayRef; 4],
) -> Result<ArrayRef>
where
    T: ArrowPrimitiveType,
    T::Native: SimdReal,
{
    let [x, y, z] = xyz.map(|a| a.as_primitive::<T>());
    let q = wxyz.map(|a| a.as_primitive::<T>());
    let nulls = union_nulls(&[
        x.nulls(),
        y.nulls(),
        z.nulls(),
        q[0].nulls(),
        q[1].nulls(),
        q[2].nulls(),
        q[3].nulls(),
    ]);
    let n = x.len();
    let mut out = Output::<T::Native>::zeroed(n);
    let result = match nulls.as_ref().filter(|m| m.null_count() > 0) {
        // The common case: no nulls, every input is read where it lies.
        None => {
            let src = SoaRef::new(x.values(), y.values(), z.values()).map_err(library)?;
            let qb = QuatBatchRef::new(q[0].values(), q[1].values(), q[2].values(), q[3].values())
                .map_err(library)?;
            rotate_points(engine, qb, src, out.view()?, Validation::Strict)
        }
        // Strict validation would refuse whatever lies under a null slot (often a zero
        // quaternion), so those rows get the identity and the origin in copies of the inputs.
        Some(mask) => {
            let one = T::Native::from_f64(1.0);
            let zero = T::Native::from_f64(0.0);
            let [px, py, pz] = [x, y, z].map(|a| patched(a.values(), mask, zero));
            let [qw, qx, qy, qz] = [
                patched(q[0].values(), mask, one),
                patched(q[1].values(), mask, zero),
                patched(q[2].values(), mask, zero),
                patched(q[3].values(), mask, zero),
            ];
            let src = SoaRef::new(&px, &py, &pz).map_err(library)?;
            let qb = QuatBatchRef::new(&qw, &qx, &qy, &qz).map_err(library)?;
            rotate_points(engine, qb, src, out.view()?, Validation::Strict)
        }
    };
    result.map_err(|e| match e.index() {
        Some(i) => DataFusionError::Execution(format!(
            "{name}: {}, at row {i} of a batch of {n} rows",
            e.message()
        )),
        None => DataFusionError::Execution(format!("{name}: {e}")),
    })?;
    Ok(out.into_struct::<T>(nulls))
}

/// A copy of `values` with `fill` at every null row of `mask`.
fn patched<V: Copy>(values: &[V], mask: &NullBuffer, fill: V) -> Vec<V> {
    let mut v = values.to_vec();
    for i in (!mask.inner()).set_indices() {
        v[i] = fill;
    }
    v
}

fn union_nulls(all: &[Option<&NullBuffer>]) -> Option<NullBuffer> {
    all.iter().fold(None, |acc, n| NullBuffer::union(acc.as_ref(), *n))
}

/// Turns a library error (lengths, tiers) into an execution error.
fn library(e: rotbatch::Error) -> DataFusionError {
    DataFusionError::Execution(format!("rotbatch: {e}"))
}

/// The three output columns, written by the kernel.
struct Output<V> {
    x: Vec<V>,
    y: Vec<V>,
    z: Vec<V>,
}

impl<V: SimdReal + ArrowNativeType> Output<V> {
    fn zeroed(n: usize) -> Self {
        // Zero-filled vectors of floats come from the allocator's zeroed pages for large
        // sizes, so this is no extra pass over memory before the kernel's.
        let zero = V::from_f64(0.0);
        Self { x: vec![zero; n], y: vec![zero; n], z: vec![zero; n] }
    }

    fn view(&mut self) -> Result<SoaMut<'_, V>> {
        SoaMut::new(&mut self.x, &mut self.y, &mut self.z).map_err(library)
    }

    fn into_struct<T: ArrowPrimitiveType<Native = V>>(self, nulls: Option<NullBuffer>) -> ArrayRef {
        // Each child carries the row mask too, so `get_field(p, 'x')` is null where the point
        // is, rather than showing the value computed from whatever lay under the null.
        let child = |v: Vec<V>| -> ArrayRef {
            Arc::new(PrimitiveArray::<T>::new(ScalarBuffer::from(v), nulls.clone()))
        };
        let fields = point_fields(&T::DATA_TYPE);
        let children = vec![child(self.x), child(self.y), child(self.z)];
        Arc::new(StructArray::new(fields, children, nulls))
    }
}
