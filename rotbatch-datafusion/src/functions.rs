//! The three scalar functions. Each checks its arguments at planning time
//! (`coerce_types`, `return_field_from_args`), so a bad sequence or a column where a literal
//! belongs fails before any file is read, and evaluates once per batch in `invoke_with_args`.

use std::hash::{Hash, Hasher};
use std::sync::Arc;

use datafusion::arrow::array::ArrayRef;
use datafusion::arrow::datatypes::{DataType, Field, FieldRef, Float32Type, Float64Type};
use datafusion::common::{Result, ScalarValue, exec_err};
use datafusion::logical_expr::{
    ColumnarValue, ReturnFieldArgs, ScalarFunctionArgs, ScalarUDFImpl, Signature, Volatility,
};
use rotbatch::{DRotation, DTransform, Engine, EulerSeq, ToAffine3, ToMatrix3};

use crate::args::{Params, scalar};
use crate::columns::{FixedMap, apply_fixed, apply_per_row, coordinate_type, point_fields};

const ROTATE_XYZ: Params = Params {
    name: "rotate_xyz",
    args: &["x", "y", "z", "Euler sequence", "a1, degrees", "a2, degrees", "a3, degrees"],
};

const ROTATE_QUAT: Params =
    Params { name: "rotate_quat", args: &["x", "y", "z", "qw", "qx", "qy", "qz"] };

const TRANSFORM_XYZ: Params = Params {
    name: "transform_xyz",
    args: &[
        "x", "y", "z", "m00", "m01", "m02", "m03", "m10", "m11", "m12", "m13", "m20", "m21", "m22",
        "m23",
    ],
};

/// `rotate_xyz(x, y, z, 'ZYX', a1, a2, a3)`: every point rotated by one Euler rotation,
/// returned as a struct `{x, y, z}` of the coordinates' type.
///
/// The sequence is spelled as the library parses it ([`EulerSeq`]): three axis letters,
/// upper case intrinsic (`'ZYX'`), lower case extrinsic (`'xyz'`), the first angle belonging
/// to the first letter. The sequence and the angles (degrees) must be literals.
#[derive(Debug, PartialEq, Eq)]
pub struct RotateXyz {
    engine: Engine,
    signature: Signature,
}

/// `rotate_quat(x, y, z, qw, qx, qy, qz)`: every point rotated by a quaternion given scalar
/// first (the paper's order), as literals (one rotation, normalized like
/// [`DRotation::try_from_wxyz`]) or as columns (one rotation per row, each checked under the
/// library's `Validation::Strict`).
#[derive(Debug, PartialEq, Eq)]
pub struct RotateQuat {
    engine: Engine,
    signature: Signature,
}

/// `transform_xyz(x, y, z, m00, m01, m02, m03, m10, …, m23)`: every point mapped by one
/// affine transform, the twelve literal coefficients of its 3×4 matrix row by row
/// (`x′ = m00·x + m01·y + m02·z + m03`, …), in one fused pass.
#[derive(Debug, PartialEq, Eq)]
pub struct TransformXyz {
    engine: Engine,
    signature: Signature,
}

macro_rules! constructor {
    ($t:ident) => {
        impl $t {
            /// The function, running on `engine` (its tier and thresholds).
            pub fn new(engine: Engine) -> Self {
                Self { engine, signature: Signature::user_defined(Volatility::Immutable) }
            }
        }

        // DataFusion compares and hashes functions to deduplicate expressions; the name and
        // signature identify one (an `Engine` has no `Hash`, and equal values hash equally
        // without it).
        impl Hash for $t {
            fn hash<H: Hasher>(&self, state: &mut H) {
                self.name().hash(state);
                self.signature.hash(state);
            }
        }
    };
}
constructor!(RotateXyz);
constructor!(RotateQuat);
constructor!(TransformXyz);

/// The struct `{x, y, z}` returned for these argument types.
fn point_struct(p: &Params, types: &[DataType]) -> Result<DataType> {
    p.check_count(types.len())?;
    Ok(DataType::Struct(point_fields(&coordinate_type(&types[..3]))))
}

/// Coordinates become the computation type; the literal-only arguments keep their types so
/// that they stay literals (a cast would hide them from the planning-time check).
fn coerce(p: &Params, types: &[DataType], string_arg: Option<usize>) -> Result<Vec<DataType>> {
    p.check_count(types.len())?;
    let coords = coordinate_type(&types[..3]);
    types
        .iter()
        .enumerate()
        .map(|(i, t)| {
            if Some(i) == string_arg {
                p.check_string_type(i, t)?;
                return Ok(t.clone());
            }
            p.check_number_type(i, t)?;
            Ok(if i < 3 { coords.clone() } else { t.clone() })
        })
        .collect()
}

fn return_field(p: &Params, fields: &[FieldRef]) -> Result<FieldRef> {
    let types: Vec<DataType> = fields.iter().map(|f| f.data_type().clone()).collect();
    Ok(Arc::new(Field::new(p.name, point_struct(p, &types)?, true)))
}

fn euler_map(lits: &[Option<&ScalarValue>]) -> Result<FixedMap> {
    let p = &ROTATE_XYZ;
    let seq: EulerSeq =
        p.literal_string(3, lits[3])?.parse().map_err(|e| p.library_error("argument 4", e))?;
    let a = [
        p.literal_number(4, lits[4])?,
        p.literal_number(5, lits[5])?,
        p.literal_number(6, lits[6])?,
    ];
    let r = DRotation::from_euler_degrees(seq, a).map_err(|e| p.library_error("angles", e))?;
    Ok(FixedMap::Matrix(r.to_matrix3()))
}

fn quat_map(lits: &[Option<&ScalarValue>]) -> Result<FixedMap> {
    let p = &ROTATE_QUAT;
    let q = [
        p.literal_number(3, lits[3])?,
        p.literal_number(4, lits[4])?,
        p.literal_number(5, lits[5])?,
        p.literal_number(6, lits[6])?,
    ];
    let r = DRotation::try_from_wxyz(q[0], q[1], q[2], q[3])
        .map_err(|e| p.library_error("quaternion (qw, qx, qy, qz)", e))?;
    Ok(FixedMap::Matrix(r.to_matrix3()))
}

fn affine_map(lits: &[Option<&ScalarValue>]) -> Result<FixedMap> {
    let p = &TRANSFORM_XYZ;
    let mut m = [0.0; 12];
    for (k, v) in m.iter_mut().enumerate() {
        *v = p.literal_number(k + 3, lits[k + 3])?;
    }
    let t = DTransform::try_from_rows34(m).map_err(|e| p.library_error("matrix", e))?;
    Ok(FixedMap::Affine(t.to_affine3()))
}

/// The first `k` arguments as arrays of the batch's length (a constant coordinate is
/// broadcast), all of one float type.
fn arrays(p: &Params, args: &ScalarFunctionArgs, k: usize) -> Result<Vec<ArrayRef>> {
    let out: Vec<ArrayRef> =
        args.args[..k].iter().map(|v| v.to_array(args.number_rows)).collect::<Result<_>>()?;
    let t = out[0].data_type();
    if let Some(other) = out.iter().find(|a| a.data_type() != t) {
        return exec_err!(
            "{}: arguments of mixed types {t} and {} after coercion",
            p.name,
            other.data_type()
        );
    }
    Ok(out)
}

fn run_fixed(
    p: &Params,
    engine: &Engine,
    map: FixedMap,
    args: &ScalarFunctionArgs,
) -> Result<ColumnarValue> {
    let a = arrays(p, args, 3)?;
    let xyz = [&a[0], &a[1], &a[2]];
    let out = match a[0].data_type() {
        DataType::Float32 => apply_fixed::<Float32Type>(engine, map, xyz)?,
        DataType::Float64 => apply_fixed::<Float64Type>(engine, map, xyz)?,
        t => return exec_err!("{}: coordinates must be Float32 or Float64, found {t}", p.name),
    };
    Ok(ColumnarValue::Array(out))
}

fn literals(args: &[ColumnarValue]) -> Vec<Option<&ScalarValue>> {
    args.iter().map(scalar).collect()
}

impl ScalarUDFImpl for RotateXyz {
    fn name(&self) -> &str {
        ROTATE_XYZ.name
    }
    fn signature(&self) -> &Signature {
        &self.signature
    }
    fn coerce_types(&self, types: &[DataType]) -> Result<Vec<DataType>> {
        coerce(&ROTATE_XYZ, types, Some(3))
    }
    fn return_type(&self, types: &[DataType]) -> Result<DataType> {
        point_struct(&ROTATE_XYZ, types)
    }
    fn return_field_from_args(&self, args: ReturnFieldArgs) -> Result<FieldRef> {
        let field = return_field(&ROTATE_XYZ, args.arg_fields)?;
        euler_map(args.scalar_arguments)?;
        Ok(field)
    }
    fn invoke_with_args(&self, args: ScalarFunctionArgs) -> Result<ColumnarValue> {
        let map = euler_map(&literals(&args.args))?;
        run_fixed(&ROTATE_XYZ, &self.engine, map, &args)
    }
}

impl ScalarUDFImpl for RotateQuat {
    fn name(&self) -> &str {
        ROTATE_QUAT.name
    }
    fn signature(&self) -> &Signature {
        &self.signature
    }
    fn coerce_types(&self, types: &[DataType]) -> Result<Vec<DataType>> {
        // Quaternion columns must have the points' type for the per-point kernel; literal
        // quaternions may be cast too, as they are not required to be literals.
        let mut t = coerce(&ROTATE_QUAT, types, None)?;
        let coords = t[0].clone();
        t[3..].fill(coords);
        Ok(t)
    }
    fn return_type(&self, types: &[DataType]) -> Result<DataType> {
        point_struct(&ROTATE_QUAT, types)
    }
    fn return_field_from_args(&self, args: ReturnFieldArgs) -> Result<FieldRef> {
        let field = return_field(&ROTATE_QUAT, args.arg_fields)?;
        // A constant quaternion is checked now (a zero one fails before the scan).
        if args.scalar_arguments[3..].iter().all(Option::is_some) {
            quat_map(args.scalar_arguments)?;
        }
        Ok(field)
    }
    fn invoke_with_args(&self, args: ScalarFunctionArgs) -> Result<ColumnarValue> {
        let p = &ROTATE_QUAT;
        let lits = literals(&args.args);
        if lits[3..].iter().all(Option::is_some) {
            return run_fixed(p, &self.engine, quat_map(&lits)?, &args);
        }
        let a = arrays(p, &args, 7)?;
        let (xyz, q) = ([&a[0], &a[1], &a[2]], [&a[3], &a[4], &a[5], &a[6]]);
        let out = match a[0].data_type() {
            DataType::Float32 => apply_per_row::<Float32Type>(&self.engine, p.name, xyz, q)?,
            DataType::Float64 => apply_per_row::<Float64Type>(&self.engine, p.name, xyz, q)?,
            t => return exec_err!("{}: coordinates must be Float32 or Float64, found {t}", p.name),
        };
        Ok(ColumnarValue::Array(out))
    }
}

impl ScalarUDFImpl for TransformXyz {
    fn name(&self) -> &str {
        TRANSFORM_XYZ.name
    }
    fn signature(&self) -> &Signature {
        &self.signature
    }
    fn coerce_types(&self, types: &[DataType]) -> Result<Vec<DataType>> {
        coerce(&TRANSFORM_XYZ, types, None)
    }
    fn return_type(&self, types: &[DataType]) -> Result<DataType> {
        point_struct(&TRANSFORM_XYZ, types)
    }
    fn return_field_from_args(&self, args: ReturnFieldArgs) -> Result<FieldRef> {
        let field = return_field(&TRANSFORM_XYZ, args.arg_fields)?;
        affine_map(args.scalar_arguments)?;
        Ok(field)
    }
    fn invoke_with_args(&self, args: ScalarFunctionArgs) -> Result<ColumnarValue> {
        let map = affine_map(&literals(&args.args))?;
        run_fixed(&TRANSFORM_XYZ, &self.engine, map, &args)
    }
}
