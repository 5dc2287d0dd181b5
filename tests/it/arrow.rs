//! Integration tests: rotbatch::arrow — views over Arrow columns and RecordBatch transforms,
//! checked against the f64 scalar math point by point.

use arrow_array::{
    Array, ArrayRef, Float32Array, Float64Array, Int32Array, RecordBatch, StringArray,
};
use rotbatch::arrow::{
    SoaColumns, batch_soa_ref, rotate_batch, rotate_batch_by_quats, soa_ref, transform_batch,
    transform_columns,
};
use rotbatch::batch::{QuatBatch, rotate_points};
use rotbatch::{DRotation, DTransform, Engine, ErrorKind, EulerSeq, PointCloud, Validation};
use std::sync::Arc;

fn f64s(v: &[f64]) -> ArrayRef {
    Arc::new(Float64Array::from(v.to_vec()))
}

/// n points spread over a few units, deterministic.
fn pts(n: usize) -> [Vec<f64>; 3] {
    [
        (0..n).map(|i| (i as f64 * 0.37).sin() * 5.0).collect(),
        (0..n).map(|i| (i as f64 * 0.11).cos() * 3.0 - 1.0).collect(),
        (0..n).map(|i| i as f64 / n.max(1) as f64 - 0.5).collect(),
    ]
}

fn batch64(n: usize, names: [&str; 3]) -> RecordBatch {
    let [x, y, z] = pts(n);
    let label: ArrayRef = Arc::new(StringArray::from_iter_values((0..n).map(|i| format!("p{i}"))));
    let id: ArrayRef = Arc::new(Int32Array::from_iter_values(0..n as i32));
    RecordBatch::try_from_iter([
        ("label", label),
        (names[0], f64s(&x)),
        ("id", id),
        (names[1], f64s(&y)),
        (names[2], f64s(&z)),
    ])
    .unwrap()
}

fn col64(b: &RecordBatch, i: usize) -> &Float64Array {
    b.column(i).as_any().downcast_ref::<Float64Array>().unwrap()
}

fn rot() -> DRotation {
    DRotation::from_euler_degrees("ZYX".parse::<EulerSeq>().unwrap(), [30.0, -20.0, 10.0]).unwrap()
}

#[test]
fn rotate_batch_matches_scalar_math_and_shares_other_columns() {
    // Lengths around the lane widths and past the parallel threshold.
    for n in [0, 1, 7, 17, 1023, 150_001] {
        let b = batch64(n, ["X", "Y", "Z"]);
        let r = rot();
        let out = rotate_batch(&b, &r, None).unwrap();
        assert!(Arc::ptr_eq(&out.schema(), &b.schema()));
        for i in [0, 2] {
            assert!(Arc::ptr_eq(out.column(i), b.column(i)), "column {i} was copied");
        }
        for i in [1, 3, 4] {
            assert!(!Arc::ptr_eq(out.column(i), b.column(i)));
            assert_eq!(out.column(i).null_count(), 0);
        }
        let m = r.to_matrix_coeffs();
        let (x, y, z) = (col64(&b, 1), col64(&b, 3), col64(&b, 4));
        let (ox, oy, oz) = (col64(&out, 1), col64(&out, 3), col64(&out, 4));
        for i in (0..n).step_by(1 + n / 500) {
            let p = [x.value(i), y.value(i), z.value(i)];
            let want =
                [0, 1, 2].map(|k| m[3 * k] * p[0] + m[3 * k + 1] * p[1] + m[3 * k + 2] * p[2]);
            let got = [ox.value(i), oy.value(i), oz.value(i)];
            for k in 0..3 {
                assert!((got[k] - want[k]).abs() < 1e-12, "n {n} point {i}: {got:?} vs {want:?}");
            }
        }
        // The input is untouched.
        assert_eq!(x.values().as_ref(), &pts(n)[0][..]);
    }
}

#[test]
fn f32_columns_and_explicit_names() {
    let n = 1000;
    let [x, y, z] = pts(n);
    let c32 = |v: &[f64]| {
        Arc::new(Float32Array::from_iter_values(v.iter().map(|&a| a as f32))) as ArrayRef
    };
    let b =
        RecordBatch::try_from_iter([("px", c32(&x)), ("py", c32(&y)), ("pz", c32(&z))]).unwrap();
    let t = DTransform::from_rotation(rot()).then_translate(glam::DVec3::new(1.0, 2.0, 3.0));
    let out = transform_batch(&b, &t, Some(["px", "py", "pz"])).unwrap();
    let a = t.to_affine_coeffs();
    let g = |b: &RecordBatch, i: usize| {
        b.column(i).as_any().downcast_ref::<Float32Array>().unwrap().clone()
    };
    let (ox, oy, oz) = (g(&out, 0), g(&out, 1), g(&out, 2));
    for i in 0..n {
        let p = [x[i] as f32 as f64, y[i] as f32 as f64, z[i] as f32 as f64];
        let w = [0, 1, 2]
            .map(|k| a[4 * k] * p[0] + a[4 * k + 1] * p[1] + a[4 * k + 2] * p[2] + a[4 * k + 3]);
        for (got, want) in [ox.value(i), oy.value(i), oz.value(i)].into_iter().zip(w) {
            assert!((got as f64 - want).abs() < 1e-5, "point {i}: {got} vs {want}");
        }
    }
    // Default names are not found here; exact names are exact.
    let e = transform_batch(&b, &t, None).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidArgument);
    assert!(e.to_string().contains("no column `x`") && e.to_string().contains("px, py, pz"), "{e}");
    assert!(transform_batch(&b, &t, Some(["PX", "py", "pz"])).is_err());
}

#[test]
fn wrong_types_mixed_types_and_nulls_are_errors_naming_the_column() {
    let b = batch64(10, ["x", "y", "z"]);
    let e = rotate_batch(&b, &rot(), Some(["id", "y", "z"])).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidArgument);
    assert!(e.to_string().contains("`id` is Int32"), "{e}");

    let x32: ArrayRef = Arc::new(Float32Array::from(vec![1.0f32; 3]));
    let mixed =
        RecordBatch::try_from_iter([("x", x32), ("y", f64s(&[0.0; 3])), ("z", f64s(&[0.0; 3]))])
            .unwrap();
    let e = rotate_batch(&mixed, &rot(), None).unwrap_err();
    assert!(e.to_string().contains("mixed types"), "{e}");

    let xn: ArrayRef = Arc::new(Float64Array::from(vec![Some(1.0), Some(2.0), None, Some(4.0)]));
    let nulls =
        RecordBatch::try_from_iter([("X", f64s(&[0.0; 4])), ("y", f64s(&[0.0; 4])), ("Z", xn)])
            .unwrap();
    let e = rotate_batch(&nulls, &rot(), None).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidArgument);
    assert!(e.to_string().contains("column `Z` row 2: null"), "{e}");
    assert_eq!(e.index(), Some(2));
    assert!(batch_soa_ref::<f64>(&nulls, None).is_err());
}

#[test]
fn per_point_quaternions_follow_the_validation_policy() {
    let n = 2000;
    let b = batch64(n, ["x", "y", "z"]);
    let q = QuatBatch::<f64>::from_fn(n, |i| {
        let a = i as f64 * 0.01;
        match i {
            5 => [0.0; 4],             // zero
            9 => [2.0, 0.0, 0.0, 0.0], // non-unit
            _ => [a.cos(), 0.0, a.sin() * 0.6, a.sin() * 0.8],
        }
    });
    let schema = b.schema();
    let mut cols: Vec<(&str, ArrayRef)> = schema
        .fields()
        .iter()
        .map(|f| f.name().as_str())
        .zip(b.columns().iter().cloned())
        .collect();
    for (name, v) in [("QW", q.w()), ("qx", q.x()), ("qy", q.y()), ("qz", q.z())] {
        cols.push((name, f64s(v)));
    }
    let qb = RecordBatch::try_from_iter(cols).unwrap();

    let e = rotate_batch_by_quats(&qb, None, None, Validation::Strict).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidQuaternion);
    let (out, report) = rotate_batch_by_quats(&qb, None, None, Validation::Normalize).unwrap();
    assert_eq!(report.skipped, vec![5]);
    assert_eq!(report.nonunit_rotations, 1);
    // The reference: the batch layer on a PointCloud.
    let [x, y, z] = pts(n);
    let src = PointCloud::try_from_vecs(x, y, z).unwrap();
    let mut dst = PointCloud::<f64>::zeros(n);
    rotate_points(&Engine::best(), q.as_ref(), &src, &mut dst, Validation::Normalize).unwrap();
    let want = dst.to_aos();
    for (i, w) in want.iter().enumerate() {
        let got = [col64(&out, 1).value(i), col64(&out, 3).value(i), col64(&out, 4).value(i)];
        assert_eq!(&got, w, "point {i}");
    }
    for i in [0, 2, 5, 6, 7, 8] {
        assert!(Arc::ptr_eq(out.column(i), qb.column(i)));
    }
    // Quaternions of another type than the points are refused.
    let mut cols: Vec<ArrayRef> = qb.columns().to_vec();
    cols[5] = Arc::new(Float32Array::from(vec![1.0f32; n]));
    let bad = RecordBatch::try_new(
        Arc::new(arrow_schema::Schema::new(
            qb.schema()
                .fields()
                .iter()
                .enumerate()
                .map(|(i, f)| {
                    if i == 5 {
                        arrow_schema::Field::new("QW", arrow_schema::DataType::Float32, false)
                    } else {
                        f.as_ref().clone()
                    }
                })
                .collect::<Vec<_>>(),
        )),
        cols,
    )
    .unwrap();
    assert!(rotate_batch_by_quats(&bad, None, None, Validation::Strict).is_err());
}

#[test]
fn views_borrow_and_owned_columns_write_in_place_only_when_unique() {
    let x = Float64Array::from(vec![1.0, 2.0, 3.0]);
    let y = Float64Array::from(vec![0.0; 3]);
    let z = Float64Array::from(vec![0.0; 3]);
    let v = soa_ref(&x, &y, &z).unwrap();
    assert!(std::ptr::eq(v.x().as_ptr(), x.values().as_ptr()));

    // Out of place into new buffers, the input unchanged.
    let r = DRotation::from_rotation_z(std::f64::consts::FRAC_PI_2);
    let [ox, oy, _] = transform_columns(&Engine::best(), &r, &x, &y, &z).unwrap();
    assert!((oy.value(2) - 3.0).abs() < 1e-12 && ox.value(2).abs() < 1e-12);
    assert_eq!(x.value(2), 3.0);

    // A shared buffer (the view's x still alive as `x2`) is refused; the arrays come back.
    let x2 = x.clone();
    let [x, y, z] = SoaColumns::<f64>::try_from_arrays(x, y, z).unwrap_err();
    assert_eq!(x.values().as_ref(), x2.values().as_ref());
    drop(x2);
    // A slice does not start at its allocation: refused too.
    let sliced = x.slice(1, 2);
    assert!(SoaColumns::<f64>::try_from_arrays(sliced, y.slice(1, 2), z.slice(1, 2)).is_err());
    let ptr = x.values().as_ptr();
    let mut cols = SoaColumns::<f64>::try_from_arrays(x, y, z).unwrap();
    assert_eq!(cols.len(), 3);
    Engine::best().par_rotate(&r, cols.as_soa_mut()).unwrap();
    let [x, y, _] = cols.into_arrays();
    assert!(std::ptr::eq(x.values().as_ptr(), ptr), "written in place, not copied");
    assert!((y.value(0) - 1.0).abs() < 1e-12);
    // Nulls are refused.
    let n = Float64Array::from(vec![Some(1.0), None]);
    let e = soa_ref(&n, &n, &n).unwrap_err();
    assert!(e.to_string().contains("column `x` row 1"), "{e}");
    assert!(SoaColumns::<f64>::try_from_arrays(n.clone(), n.clone(), n).is_err());
}
