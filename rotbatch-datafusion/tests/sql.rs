//! The functions in SQL, over an in-memory table and a partitioned Parquet dataset, against
//! the rotbatch engine called directly on the same values (bit for bit: the same kernel on
//! the same tier) and against an independent per-point f64 reference (within rounding).

use std::fs::{self, File};
use std::path::Path;
use std::sync::Arc;

use datafusion::arrow::array::{
    Array, ArrayRef, AsArray, Float32Array, Float64Array, Int32Array, Int64Array, RecordBatch,
};
use datafusion::arrow::datatypes::{DataType, Field, Float32Type, Float64Type, Int64Type, Schema};
use datafusion::datasource::MemTable;
use datafusion::parquet::arrow::ArrowWriter;
use datafusion::parquet::file::properties::WriterProperties;
use datafusion::prelude::{ParquetReadOptions, SessionConfig, SessionContext};
use glam::DVec3;
use rotbatch::batch::{QuatBatch, Validation, rotate_points};
use rotbatch::{DRotation, DTransform, Engine, EulerSeq, SoaMut, SoaRef, ToAffine3, ToMatrix3};

/// Deterministic coordinates in roughly ±100 (a splitmix64 stream), not a pattern a wrong
/// index could reproduce.
fn coords(n: usize, seed: u64) -> [Vec<f64>; 3] {
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 200.0 - 100.0
    };
    let x = (0..n).map(|_| next()).collect();
    let y = (0..n).map(|_| next()).collect();
    let z = (0..n).map(|_| next()).collect();
    [x, y, z]
}

fn ctx() -> SessionContext {
    // Two partitions and small batches: several threads and many kernel calls per query.
    let c = SessionConfig::new().with_target_partitions(2).with_batch_size(1000);
    let ctx = SessionContext::new_with_config(c);
    rotbatch_datafusion::register(&ctx).unwrap();
    ctx
}

async fn query(ctx: &SessionContext, sql: &str) -> datafusion::error::Result<Vec<RecordBatch>> {
    ctx.sql(sql).await?.collect().await
}

/// Column `name` of every batch, concatenated, as f64 (None for nulls).
fn column_f64(batches: &[RecordBatch], name: &str) -> Vec<Option<f64>> {
    let mut out = Vec::new();
    for b in batches {
        let c = b.column_by_name(name).unwrap_or_else(|| panic!("no column {name}"));
        match c.data_type() {
            DataType::Float64 => out.extend(c.as_primitive::<Float64Type>().iter()),
            DataType::Float32 => {
                out.extend(c.as_primitive::<Float32Type>().iter().map(|v| v.map(f64::from)))
            }
            t => panic!("{name} is {t}"),
        }
    }
    out
}

fn column_i64(batches: &[RecordBatch], name: &str) -> Vec<i64> {
    batches
        .iter()
        .flat_map(|b| b.column_by_name(name).unwrap().as_primitive::<Int64Type>().values().to_vec())
        .collect()
}

/// (id, x, y, z) rows of a result, sorted by id (partitions may return them in any order).
fn rows_by_id(batches: &[RecordBatch]) -> Vec<(i64, [Option<f64>; 3])> {
    let ids = column_i64(batches, "id");
    let [x, y, z] = ["rx", "ry", "rz"].map(|k| column_f64(batches, k));
    let mut rows: Vec<_> = (0..ids.len()).map(|i| (ids[i], [x[i], y[i], z[i]])).collect();
    rows.sort_by_key(|r| r.0);
    rows
}

fn points_table(n: usize, seed: u64, f32_columns: bool) -> (RecordBatch, [Vec<f64>; 3]) {
    let [x, y, z] = coords(n, seed);
    let col = |v: &Vec<f64>| -> ArrayRef {
        if f32_columns {
            Arc::new(Float32Array::from(v.iter().map(|&a| a as f32).collect::<Vec<_>>()))
        } else {
            Arc::new(Float64Array::from(v.clone()))
        }
    };
    let t = if f32_columns { DataType::Float32 } else { DataType::Float64 };
    let schema = Arc::new(Schema::new(vec![
        Field::new("id", DataType::Int64, false),
        Field::new("x", t.clone(), true),
        Field::new("y", t.clone(), true),
        Field::new("z", t, true),
    ]));
    let ids: ArrayRef = Arc::new(Int64Array::from_iter_values(0..n as i64));
    let batch = RecordBatch::try_new(schema, vec![ids, col(&x), col(&y), col(&z)]).unwrap();
    (batch, [x, y, z])
}

fn register_mem(ctx: &SessionContext, name: &str, batch: RecordBatch) {
    // Split into three partitions, so the scan itself is parallel.
    let n = batch.num_rows();
    let parts = [0, n / 3, 2 * n / 3, n];
    let partitions =
        parts.windows(2).map(|w| vec![batch.slice(w[0], w[1] - w[0])]).collect::<Vec<_>>();
    let t = MemTable::try_new(batch.schema(), partitions).unwrap();
    ctx.register_table(name, Arc::new(t)).unwrap();
}

/// The select that takes the struct apart, as a user would write it.
fn select_fields(call: &str, table: &str) -> String {
    format!(
        "SELECT id, get_field(p, 'x') AS rx, get_field(p, 'y') AS ry, get_field(p, 'z') AS rz \
         FROM (SELECT id, {call} AS p FROM {table})"
    )
}

/// `m` applied by the engine, directly, to f64 columns.
fn direct_f64(m: &[f64; 9], src: &[Vec<f64>; 3]) -> [Vec<f64>; 3] {
    let n = src[0].len();
    let [mut x, mut y, mut z] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let s = SoaRef::new(&src[0], &src[1], &src[2]).unwrap();
    Engine::new().unwrap().par_matrix(m, s, SoaMut::new(&mut x, &mut y, &mut z).unwrap()).unwrap();
    [x, y, z]
}

fn direct_f32(m: &[f64; 9], src: &[Vec<f32>; 3]) -> [Vec<f32>; 3] {
    let n = src[0].len();
    let [mut x, mut y, mut z] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let s = SoaRef::new(&src[0], &src[1], &src[2]).unwrap();
    let m32 = m.map(|v| v as f32);
    Engine::new()
        .unwrap()
        .par_matrix(&m32, s, SoaMut::new(&mut x, &mut y, &mut z).unwrap())
        .unwrap();
    [x, y, z]
}

fn assert_rows_equal(rows: &[(i64, [Option<f64>; 3])], want: &[Vec<f64>; 3]) {
    assert_eq!(rows.len(), want[0].len());
    for (i, (id, p)) in rows.iter().enumerate() {
        assert_eq!(*id, i as i64);
        for k in 0..3 {
            assert_eq!(p[k], Some(want[k][i]), "row {i}, axis {k}");
        }
    }
}

fn euler(seq: &str, deg: [f64; 3]) -> DRotation {
    DRotation::from_euler_degrees(seq.parse::<EulerSeq>().unwrap(), deg).unwrap()
}

#[tokio::test]
async fn rotate_xyz_f64_matches_the_engine_and_the_reference() {
    let ctx = ctx();
    let (batch, src) = points_table(10_007, 1, false);
    register_mem(&ctx, "t", batch);
    let rows = rows_by_id(
        &query(&ctx, &select_fields("rotate_xyz(x, y, z, 'ZYX', 30, 20, 10)", "t")).await.unwrap(),
    );
    let r = euler("ZYX", [30.0, 20.0, 10.0]);
    assert_rows_equal(&rows, &direct_f64(&r.to_matrix3(), &src));
    for (i, (_, p)) in rows.iter().enumerate().step_by(97) {
        let want = r.transform_point3(DVec3::new(src[0][i], src[1][i], src[2][i]));
        let got = DVec3::new(p[0].unwrap(), p[1].unwrap(), p[2].unwrap());
        assert!((got - want).length() < 1e-12, "row {i}: {got} vs {want}");
    }
}

#[tokio::test]
async fn rotate_xyz_f32_stays_f32_and_matches_the_engine() {
    let ctx = ctx();
    let (batch, _) = points_table(5_000, 2, true);
    let src32: [Vec<f32>; 3] =
        [1, 2, 3].map(|c| batch.column(c).as_primitive::<Float32Type>().values().to_vec());
    register_mem(&ctx, "t", batch);
    let out =
        query(&ctx, &select_fields("rotate_xyz(x, y, z, 'zyx', -15, 40, 200)", "t")).await.unwrap();
    assert_eq!(out[0].schema().field_with_name("rx").unwrap().data_type(), &DataType::Float32);
    let rows = rows_by_id(&out);
    let want = direct_f32(&euler("zyx", [-15.0, 40.0, 200.0]).to_matrix3(), &src32);
    assert_rows_equal(&rows, &want.map(|v| v.into_iter().map(f64::from).collect()));
}

#[tokio::test]
async fn intrinsic_and_extrinsic_follow_the_case_of_the_sequence() {
    // Intrinsic "ZYX" (a, b, c) is extrinsic "xyz" (c, b, a); "ZYX" and "zyx" with the same
    // angles differ.
    let ctx = ctx();
    let (batch, _) = points_table(300, 3, false);
    register_mem(&ctx, "t", batch);
    let a = rows_by_id(
        &query(&ctx, &select_fields("rotate_xyz(x, y, z, 'ZYX', 30, 20, 10)", "t")).await.unwrap(),
    );
    let b = rows_by_id(
        &query(&ctx, &select_fields("rotate_xyz(x, y, z, 'xyz', 10, 20, 30)", "t")).await.unwrap(),
    );
    let c = rows_by_id(
        &query(&ctx, &select_fields("rotate_xyz(x, y, z, 'zyx', 30, 20, 10)", "t")).await.unwrap(),
    );
    let dist = |p: &[Option<f64>; 3], q: &[Option<f64>; 3]| {
        (0..3).map(|k| (p[k].unwrap() - q[k].unwrap()).abs()).fold(0.0, f64::max)
    };
    assert!(a.iter().zip(&b).all(|(p, q)| dist(&p.1, &q.1) < 1e-12));
    assert!(a.iter().zip(&c).any(|(p, q)| dist(&p.1, &q.1) > 1.0));
}

#[tokio::test]
async fn nulls_give_null_points_and_null_fields() {
    let ctx = ctx();
    let schema = Arc::new(Schema::new(vec![
        Field::new("id", DataType::Int64, false),
        Field::new("x", DataType::Float64, true),
        Field::new("y", DataType::Float64, true),
        Field::new("z", DataType::Float64, true),
    ]));
    let batch = RecordBatch::try_new(
        schema,
        vec![
            Arc::new(Int64Array::from(vec![0, 1, 2, 3])),
            Arc::new(Float64Array::from(vec![Some(1.0), Some(1.0), None, Some(1.0)])),
            Arc::new(Float64Array::from(vec![Some(0.0), None, Some(0.0), Some(0.0)])),
            Arc::new(Float64Array::from(vec![Some(0.0), Some(0.0), Some(0.0), Some(0.0)])),
        ],
    )
    .unwrap();
    ctx.register_batch("t", batch).unwrap();
    let out =
        query(&ctx, "SELECT id, rotate_xyz(x, y, z, 'ZYX', 90, 0, 0) AS p FROM t ORDER BY id")
            .await
            .unwrap();
    let p = out[0].column(1).as_struct();
    assert_eq!(p.null_count(), 2);
    assert!(p.is_valid(0) && p.is_null(1) && p.is_null(2) && p.is_valid(3));
    let y = p.column_by_name("y").unwrap().as_primitive::<Float64Type>();
    assert!(y.is_null(1) && y.is_null(2), "fields are null where the point is");
    assert!((y.value(0) - 1.0).abs() < 1e-15 && (y.value(3) - 1.0).abs() < 1e-15);
}

#[tokio::test]
async fn planning_errors_name_the_argument() {
    let ctx = ctx();
    let (batch, _) = points_table(10, 4, false);
    register_mem(&ctx, "t", batch);
    let cases = [
        (
            "rotate_xyz(x, y, z, 'ZYX', x, 0, 0)",
            "argument 5 (a1, degrees) must be a literal number",
        ),
        (
            "rotate_xyz(x, y, z, 'ZYX', 0, 0, 1 + id)",
            "argument 7 (a3, degrees) must be a literal number",
        ),
        ("rotate_xyz(x, y, z, 'ZXX', 0, 0, 0)", "invalid Euler sequence \"ZXX\""),
        ("rotate_xyz(x, y, z, 'ZyX', 0, 0, 0)", "invalid Euler sequence"),
        (
            "rotate_xyz(x, y, z, 'ZYX', NULL, 0, 0)",
            "argument 5 (a1, degrees) must be a number, not NULL",
        ),
        (
            "rotate_xyz(x, y, z, 'ZYX', 'ten', 0, 0)",
            "argument 5 (a1, degrees) must be a number, found Utf8",
        ),
        ("rotate_xyz(x, y, z, 'ZYX', 0, 0)", "rotate_xyz takes 7 arguments"),
        ("rotate_xyz('a', y, z, 'ZYX', 0, 0, 0)", "argument 1 (x) must be a number, found Utf8"),
        ("rotate_xyz(x, y, z, 1, 0, 0, 0)", "argument 4 (Euler sequence) must be a string literal"),
        // A cast is an expression, not a literal (SQL has no NaN literal).
        (
            "rotate_xyz(x, y, z, 'ZYX', 'NaN'::double, 0, 0)",
            "argument 5 (a1, degrees) must be a literal number",
        ),
        ("rotate_quat(x, y, z, 0, 0, 0, 0)", "rotate_quat: quaternion (qw, qx, qy, qz)"),
        (
            "transform_xyz(x, y, z, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, x)",
            "argument 15 (m23) must be a literal number",
        ),
    ];
    for (call, want) in cases {
        // Planning alone must fail: the error comes from `sql`, before any execution.
        let err = match ctx.sql(&select_fields(call, "t")).await {
            Err(e) => e.to_string(),
            Ok(_) => panic!("{call} planned without error"),
        };
        assert!(err.contains(want), "{call}: {err}");
    }
}

#[tokio::test]
async fn rotate_quat_literal_and_per_row() {
    let ctx = ctx();
    let n = 4_099;
    let [x, y, z] = coords(n, 5);
    // Per-row unit quaternions from Euler angles derived from the row.
    let q: Vec<[f64; 4]> = (0..n)
        .map(|i| {
            euler("ZYX", [i as f64 * 0.37, (i % 170) as f64 - 85.0, i as f64 * 1.3])
                .to_quat_coeffs()
        })
        .collect();
    let comp = |k: usize| -> ArrayRef {
        Arc::new(Float64Array::from(q.iter().map(|c| c[k]).collect::<Vec<_>>()))
    };
    let schema = Arc::new(Schema::new(
        ["x", "y", "z", "qw", "qx", "qy", "qz"]
            .iter()
            .map(|c| Field::new(*c, DataType::Float64, true))
            .chain([Field::new("id", DataType::Int64, false)])
            .collect::<Vec<_>>(),
    ));
    let batch = RecordBatch::try_new(
        schema,
        vec![
            Arc::new(Float64Array::from(x.clone())),
            Arc::new(Float64Array::from(y.clone())),
            Arc::new(Float64Array::from(z.clone())),
            comp(0),
            comp(1),
            comp(2),
            comp(3),
            Arc::new(Int64Array::from_iter_values(0..n as i64)),
        ],
    )
    .unwrap();
    register_mem(&ctx, "t", batch);

    // Per row, against the library's per-point kernel.
    let rows = rows_by_id(
        &query(&ctx, &select_fields("rotate_quat(x, y, z, qw, qx, qy, qz)", "t")).await.unwrap(),
    );
    let qb = QuatBatch::from_wxyz(&q);
    let src = [x.clone(), y.clone(), z.clone()];
    let [mut ox, mut oy, mut oz] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    rotate_points(
        &Engine::new().unwrap(),
        qb.as_ref(),
        SoaRef::new(&x, &y, &z).unwrap(),
        SoaMut::new(&mut ox, &mut oy, &mut oz).unwrap(),
        Validation::Strict,
    )
    .unwrap();
    assert_rows_equal(&rows, &[ox, oy, oz]);
    let i = 1234;
    let want = DRotation::try_from_wxyz(q[i][0], q[i][1], q[i][2], q[i][3])
        .unwrap()
        .transform_point3(DVec3::new(x[i], y[i], z[i]));
    assert!(
        (DVec3::new(rows[i].1[0].unwrap(), rows[i].1[1].unwrap(), rows[i].1[2].unwrap()) - want)
            .length()
            < 1e-11
    );

    // A literal quaternion (not unit: it is normalized) is one rotation, the matrix kernel.
    let r = DRotation::try_from_wxyz(2.0, 0.4, -1.0, 0.2).unwrap();
    let rows = rows_by_id(
        &query(&ctx, &select_fields("rotate_quat(x, y, z, 2, 0.4, -1, 0.2)", "t")).await.unwrap(),
    );
    assert_rows_equal(&rows, &direct_f64(&r.to_matrix3(), &src));

    // A mix of literals and columns is per row, and each row is checked: dropping qx and qy
    // leaves quaternions that are not unit, which Strict refuses, naming the first one.
    let err = query(&ctx, &select_fields("rotate_quat(x, y, z, qw, 0, 0, qz)", "t"))
        .await
        .unwrap_err()
        .to_string();
    assert!(err.contains("not unit length") && err.contains("at row "), "{err}");
}

#[tokio::test]
async fn rotate_quat_per_row_errors_name_the_row_and_nulls_pass() {
    let ctx = ctx();
    let f = |v: Vec<Option<f64>>| -> ArrayRef { Arc::new(Float64Array::from(v)) };
    let schema = Arc::new(Schema::new(
        ["x", "y", "z", "qw", "qx", "qy", "qz"]
            .iter()
            .map(|c| Field::new(*c, DataType::Float64, true))
            .collect::<Vec<_>>(),
    ));
    let one = |v: f64| vec![Some(v); 4];
    // Row 2 is a zero quaternion; row 1 has a null qw (zero underneath, yet not an error).
    let good = RecordBatch::try_new(
        schema.clone(),
        vec![
            f(one(1.0)),
            f(one(0.0)),
            f(one(0.0)),
            f(vec![Some(1.0), None, Some(1.0), Some(1.0)]),
            f(one(0.0)),
            f(one(0.0)),
            f(one(0.0)),
        ],
    )
    .unwrap();
    ctx.register_batch("good", good).unwrap();
    let out =
        query(&ctx, "SELECT rotate_quat(x, y, z, qw, qx, qy, qz) AS p FROM good").await.unwrap();
    let p = out[0].column(0).as_struct();
    assert!(p.is_null(1) && p.is_valid(0) && p.is_valid(2));
    assert_eq!(p.column_by_name("x").unwrap().as_primitive::<Float64Type>().value(3), 1.0);

    let bad = RecordBatch::try_new(
        schema,
        vec![
            f(one(1.0)),
            f(one(0.0)),
            f(one(0.0)),
            f(vec![Some(1.0), Some(1.0), Some(0.0), Some(1.0)]),
            f(one(0.0)),
            f(one(0.0)),
            f(one(0.0)),
        ],
    )
    .unwrap();
    ctx.register_batch("bad", bad).unwrap();
    let err = query(&ctx, "SELECT rotate_quat(x, y, z, qw, qx, qy, qz) AS p FROM bad")
        .await
        .unwrap_err()
        .to_string();
    assert!(err.contains("rotate_quat") && err.contains("at row 2 of a batch of 4 rows"), "{err}");
}

#[tokio::test]
async fn transform_xyz_matches_the_engine_affine() {
    let ctx = ctx();
    let (batch, src) = points_table(2_500, 6, false);
    register_mem(&ctx, "t", batch);
    let t = DTransform::from_rotation(euler("XYZ", [5.0, -60.0, 120.0]))
        .then_uniform_scale(2.5)
        .then_translate(DVec3::new(10.0, -3.0, 0.25));
    let m = t.to_affine_coeffs();
    let args = m.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(", ");
    let rows = rows_by_id(
        &query(&ctx, &select_fields(&format!("transform_xyz(x, y, z, {args})"), "t"))
            .await
            .unwrap(),
    );
    let n = src[0].len();
    let [mut x, mut y, mut z] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    Engine::new()
        .unwrap()
        .par_affine(
            &t.to_affine3(),
            SoaRef::new(&src[0], &src[1], &src[2]).unwrap(),
            SoaMut::new(&mut x, &mut y, &mut z).unwrap(),
        )
        .unwrap();
    assert_rows_equal(&rows, &[x, y, z]);
    let want = t.transform_point3(DVec3::new(src[0][7], src[1][7], src[2][7]));
    assert!(
        (DVec3::new(rows[7].1[0].unwrap(), rows[7].1[1].unwrap(), rows[7].1[2].unwrap()) - want)
            .length()
            < 1e-12
    );
}

/// A hive-partitioned dataset: `tile=K/part-J.parquet`, several row groups per file.
fn write_dataset(
    root: &Path,
    tiles: usize,
    files_per_tile: usize,
    rows_per_file: usize,
) -> [Vec<f64>; 3] {
    let mut all = [Vec::new(), Vec::new(), Vec::new()];
    let mut id = 0i64;
    for tile in 0..tiles {
        let dir = root.join(format!("tile={tile}"));
        fs::create_dir_all(&dir).unwrap();
        for j in 0..files_per_tile {
            let (batch, src) = points_table(rows_per_file, (tile * 100 + j) as u64, false);
            // Renumber ids to be global.
            let ids: ArrayRef =
                Arc::new(Int64Array::from_iter_values(id..id + rows_per_file as i64));
            id += rows_per_file as i64;
            let batch = RecordBatch::try_new(
                batch.schema(),
                vec![
                    ids,
                    batch.column(1).clone(),
                    batch.column(2).clone(),
                    batch.column(3).clone(),
                ],
            )
            .unwrap();
            let props =
                WriterProperties::builder().set_max_row_group_row_count(Some(1_500)).build();
            let mut w = ArrowWriter::try_new(
                File::create(dir.join(format!("part-{j}.parquet"))).unwrap(),
                batch.schema(),
                Some(props),
            )
            .unwrap();
            w.write(&batch).unwrap();
            w.close().unwrap();
            for k in 0..3 {
                all[k].extend_from_slice(&src[k]);
            }
        }
    }
    all
}

#[tokio::test]
async fn sql_over_a_partitioned_parquet_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let src = write_dataset(dir.path(), 3, 2, 4_000);
    let ctx = ctx();
    let opts = ParquetReadOptions::default()
        .table_partition_cols(vec![("tile".to_string(), DataType::Int32)]);
    ctx.register_parquet("points", dir.path().to_str().unwrap(), opts).await.unwrap();
    let sql = "SELECT id, tile, get_field(p, 'x') AS rx, get_field(p, 'y') AS ry, get_field(p, 'z') AS rz \
               FROM (SELECT id, tile, rotate_xyz(x, y, z, 'ZYX', 30, 20, 10) AS p FROM points)";
    let out = query(&ctx, sql).await.unwrap();
    let rows = rows_by_id(&out);
    assert_rows_equal(&rows, &direct_f64(&euler("ZYX", [30.0, 20.0, 10.0]).to_matrix3(), &src));
    // The partition column came through, and each tile holds its own rows.
    let mut tiles: Vec<(i64, i32)> = Vec::new();
    for b in &out {
        let ids = b.column_by_name("id").unwrap().as_primitive::<Int64Type>();
        let t = b.column_by_name("tile").unwrap();
        let t = datafusion::arrow::compute::cast(t, &DataType::Int32).unwrap();
        let t = t.as_any().downcast_ref::<Int32Array>().unwrap();
        tiles.extend(ids.values().iter().zip(t.values()).map(|(a, b)| (*a, *b)));
    }
    assert!(tiles.iter().all(|&(id, t)| id / 8_000 == i64::from(t)));

    // A filter on the partition column prunes to one tile, and the rows still match.
    let out = query(&ctx, &format!("{sql} WHERE tile = 1")).await.unwrap();
    assert_eq!(out.iter().map(RecordBatch::num_rows).sum::<usize>(), 8_000);
}
