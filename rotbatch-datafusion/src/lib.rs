//! DataFusion scalar functions that rotate x, y, z columns with the rotbatch engine, so SQL
//! over Parquet datasets (or any table) rotates points in DataFusion's multi-threaded,
//! streaming execution.
//!
//! One call registers them on a session:
//!
//! ```
//! use datafusion::arrow::array::AsArray;
//! use datafusion::arrow::datatypes::Float64Type;
//! use datafusion::prelude::SessionContext;
//!
//! # tokio::runtime::Runtime::new().unwrap().block_on(async {
//! let ctx = SessionContext::new();
//! rotbatch_datafusion::register(&ctx)?;
//! let batches = ctx
//!     .sql(
//!         "SELECT rotate_xyz(x, y, z, 'ZYX', 90, 0, 0) AS p \
//!          FROM (VALUES (1.0, 0.0, 0.0)) AS t(x, y, z)",
//!     )
//!     .await?
//!     .collect()
//!     .await?;
//! let p = batches[0].column(0).as_struct();
//! let y = p.column_by_name("y").unwrap().as_primitive::<Float64Type>().value(0);
//! assert!((y - 1.0).abs() < 1e-12); // a quarter turn about z takes x onto y
//! # Ok::<(), datafusion::error::DataFusionError>(())
//! # }).unwrap();
//! ```
//!
//! # The functions
//!
//! | SQL | rotation | arguments after x, y, z |
//! |---|---|---|
//! | `rotate_xyz(x, y, z, 'ZYX', a1, a2, a3)` | Euler angles, degrees | literal sequence and angles |
//! | `rotate_quat(x, y, z, qw, qx, qy, qz)` | a quaternion, scalar first | literals (one rotation) or columns (one per row) |
//! | `transform_xyz(x, y, z, m00, …, m23)` | a 3×4 affine matrix, row by row | twelve literals |
//!
//! Each returns a struct `{x, y, z}`; take its fields with `get_field(p, 'x')`. Euler sequences are spelled as
//! [`rotbatch::EulerSeq`] parses them, as the `rotbatch` command takes them: upper case
//! intrinsic (`'ZYX'`), lower case extrinsic (`'xyz'`), the first angle belonging to the
//! first letter; the paper's yaw–pitch–roll is `'ZYX'` with (yaw, pitch, roll).
//!
//! # Types, nulls and errors
//!
//! - **Types.** Float32 x, y, z give a Float32 struct (all three must be Float32); any other
//!   numeric columns are cast to Float64 and give Float64. The rotation is built in f64
//!   and its matrix rounded to the column type once per batch. `rotate_quat`'s quaternion
//!   arguments take the points' type (so Float32 points read Float32 quaternion columns).
//! - **Literals.** The Euler sequence, its angles and the affine coefficients must be
//!   literals (a leading minus is part of a literal): a column or an expression there is a
//!   planning error naming the argument, as are a bad sequence (`'ZXX'`), a NaN angle, a
//!   NULL literal or a zero quaternion — the query fails before any file is read.
//! - **Nulls propagate.** A row whose x, y or z (or, with quaternion columns, qw, qx, qy or
//!   qz) is null gives a null struct, and its fields are null too: SQL's reading of a
//!   function of an unknown value. Nothing is computed into a NaN.
//! - **Per-row quaternions** are checked as the library's
//!   [`Validation::Strict`](rotbatch::Validation) checks them: a zero, non-finite or
//!   non-unit quaternion (beyond √ε of the type), or a non-finite point, fails the query
//!   with the row's index within its batch. NaN coordinates under one fixed rotation give
//!   NaN coordinates (the value was not a number before either).
//!
//! # How a batch is computed
//!
//! The value slices of the x, y, z arrays are borrowed as a [`rotbatch::SoaRef`] (no copy);
//! the engine's kernel writes three newly allocated buffers, which become the struct's
//! children without a copy. Above the engine's parallel threshold a batch is split over
//! rayon's pool; DataFusion's default batches (8192 rows) are below it, so each of
//! DataFusion's partitions runs the kernel on its own thread.

mod args;
mod columns;
mod functions;

pub use functions::{RotateQuat, RotateXyz, TransformXyz};

use datafusion::common::{DataFusionError, Result};
use datafusion::logical_expr::ScalarUDF;
use datafusion::prelude::SessionContext;
use rotbatch::Engine;

/// Registers `rotate_xyz`, `rotate_quat` and `transform_xyz` on `ctx`, running on the
/// engine [`Engine::new`] picks (the best SIMD tier, or the one `ROTBATCH_TIER` forces).
///
/// # Errors
/// A configuration error when `ROTBATCH_TIER` names an unknown tier or one this CPU lacks.
pub fn register(ctx: &SessionContext) -> Result<()> {
    let engine = Engine::new()
        .map_err(|e| DataFusionError::Configuration(format!("rotbatch engine: {e}")))?;
    register_with_engine(ctx, engine);
    Ok(())
}

/// [`register`] with a given engine (a forced tier, other thresholds).
pub fn register_with_engine(ctx: &SessionContext, engine: Engine) {
    for f in udfs(engine) {
        ctx.register_udf(f);
    }
}

/// The three functions, for registries other than a [`SessionContext`].
pub fn udfs(engine: Engine) -> Vec<ScalarUDF> {
    vec![
        ScalarUDF::new_from_impl(RotateXyz::new(engine)),
        ScalarUDF::new_from_impl(RotateQuat::new(engine)),
        ScalarUDF::new_from_impl(TransformXyz::new(engine)),
    ]
}
