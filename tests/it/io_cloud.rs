//! Integration tests: io_cloud — whole clouds read into memory and written back, in every
//! format, with every column carried and the all-or-nothing output rules.

use rotbatch::ErrorKind;
use rotbatch::io::{Cloud, CloudColumn, ColumnValues, ValueType, read_cloud, write_cloud};

fn sample() -> Cloud {
    let n = 70_000; // more than one chunk
    let f = |k: f64| (0..n).map(|i| (i as f64) * 0.25 + k).collect::<Vec<_>>();
    Cloud {
        x: f(0.0),
        y: f(1.0),
        z: f(-2.0),
        coord_type: ValueType::F64,
        columns: vec![
            CloudColumn {
                name: "intensity".into(),
                values: ColumnValues::Numbers {
                    ty: ValueType::U16,
                    values: (0..n).map(|i| (i % 65_000) as f64).collect(),
                },
            },
            CloudColumn {
                name: "quality".into(),
                values: ColumnValues::Numbers { ty: ValueType::F32, values: vec![0.5; n] },
            },
        ],
    }
}

fn numbers(v: &ColumnValues) -> Vec<f64> {
    match v {
        ColumnValues::Numbers { values, .. } => values.clone(),
        ColumnValues::Text(t) => t.iter().map(|s| s.parse().unwrap()).collect(),
    }
}

#[test]
fn round_trips_through_ply_csv_and_xyz() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = sample();
    for name in ["c.ply", "c.csv"] {
        let p = dir.path().join(name);
        assert!(write_cloud(&p, &cloud, false).unwrap().is_empty(), "{name}");
        let back = read_cloud(&p).unwrap();
        assert_eq!(back.x, cloud.x, "{name}");
        assert_eq!(back.z, cloud.z, "{name}");
        assert_eq!(back.columns.len(), 2, "{name}");
        assert_eq!(back.columns[0].name, "intensity");
        // Text formats carry extra columns as text, verbatim.
        assert!(numbers(&back.columns[0].values) == numbers(&cloud.columns[0].values), "{name}");
    }
    // PLY keeps the stored types.
    let back = read_cloud(&dir.path().join("c.ply")).unwrap();
    assert!(matches!(back.columns[0].values, ColumnValues::Numbers { ty: ValueType::U16, .. }));
    assert_eq!(back.coord_type, ValueType::F64);
    // XYZ has no column names: the extra columns come back as unnamed or text columns.
    let p = dir.path().join("c.xyz");
    write_cloud(&p, &cloud, false).unwrap();
    let back = read_cloud(&p).unwrap();
    assert_eq!(back.y, cloud.y);
    assert_eq!(back.len(), cloud.len());
}

#[cfg(feature = "las")]
#[test]
fn las_keeps_positions_to_its_scale() {
    let dir = tempfile::tempdir().unwrap();
    let mut cloud = sample();
    cloud.columns.clear();
    let p = dir.path().join("c.las");
    write_cloud(&p, &cloud, false).unwrap();
    let back = read_cloud(&p).unwrap();
    assert_eq!(back.len(), cloud.len());
    for i in [0, 1, 12_345, cloud.len() - 1] {
        assert!((back.x[i] - cloud.x[i]).abs() < 1e-3);
        assert!((back.z[i] - cloud.z[i]).abs() < 1e-3);
    }
}

#[test]
fn refuses_bad_clouds_and_existing_targets_without_writing() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("c.ply");
    let mut cloud = sample();
    cloud.y.pop();
    assert_eq!(write_cloud(&p, &cloud, false).unwrap_err().kind(), ErrorKind::LengthMismatch);
    let mut cloud = sample();
    cloud.x[5] = f64::NAN;
    let e = write_cloud(&p, &cloud, false).unwrap_err();
    assert_eq!((e.kind(), e.index()), (ErrorKind::NonFinite, Some(5)));
    assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none(), "nothing left behind");
    write_cloud(&p, &sample(), false).unwrap();
    assert_eq!(write_cloud(&p, &sample(), false).unwrap_err().kind(), ErrorKind::InvalidArgument);
    write_cloud(&p, &sample(), true).unwrap();
}

#[test]
fn malformed_and_missing_files_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.xyz");
    std::fs::write(&p, "1 2 3\n4 five 6\n").unwrap();
    let e = read_cloud(&p).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Parse);
    assert!(e.to_string().contains("bad.xyz") && e.to_string().contains('2'), "{e}");
    let e = read_cloud(&dir.path().join("missing.ply")).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io);
    assert!(read_cloud(&dir.path().join("x.e57")).is_err());
}
