//! Integration tests: io_parquet — Parquet rewrites keep every column, the schema, the
//! key-value metadata, row groups and codecs; conversions to and from LAS/PLY; bad files.

use crate::cli::testdata;
use crate::io_formats::{ROT_Z90_T, dir, leftovers, opts, tf};
use arrow_array::builder::{Int32Builder, ListBuilder};
use arrow_array::cast::AsArray;
use arrow_array::types::{Float32Type, Float64Type, UInt16Type};
use arrow_array::{Array, ArrayRef, Float32Array, Float64Array, Int32Array, RecordBatch};
use arrow_array::{StringArray, UInt16Array};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::{Compression, GzipLevel, ZstdLevel};
use parquet::file::metadata::{KeyValue, ParquetMetaData};
use parquet::file::properties::WriterProperties;
use parquet::schema::types::ColumnPath;
use rotbatch::ErrorKind;
use rotbatch::io::{ColumnValues, TransformOptions, read_cloud, read_info, transform_file};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

fn f64s(v: Vec<f64>) -> ArrayRef {
    Arc::new(Float64Array::from(v))
}

/// A batch of `n` rows: float64 X Y Z, a u16 intensity, a string, a nullable list column
/// (nested: one root, two levels) and a column with nulls that is carried as it is.
fn sample(n: usize, start: usize) -> RecordBatch {
    let ids = start..start + n;
    let mut list = ListBuilder::new(Int32Builder::new());
    for i in ids.clone() {
        if i % 5 == 0 {
            list.append_null();
        } else {
            list.append_value((0..(i % 3) as i32).map(Some));
        }
    }
    let list: ArrayRef = Arc::new(list.finish());
    let maybe: ArrayRef =
        Arc::new(Int32Array::from_iter(ids.clone().map(|i| (i % 4 != 0).then_some(i as i32))));
    RecordBatch::try_from_iter([
        ("X", f64s(ids.clone().map(|i| i as f64 * 0.25).collect())),
        ("Intensity", Arc::new(UInt16Array::from_iter_values(ids.clone().map(|i| i as u16))) as _),
        ("Y", f64s(ids.clone().map(|i| -(i as f64) * 0.5).collect())),
        ("Z", f64s(ids.clone().map(|i| 100.0 + i as f64).collect())),
        (
            "name",
            Arc::new(StringArray::from_iter_values(ids.clone().map(|i| format!("p{i}")))) as _,
        ),
        ("tags", list),
        ("maybe", maybe),
    ])
    .unwrap()
}

fn kv() -> Vec<KeyValue> {
    vec![
        KeyValue::new("pdal_metadata".into(), "{\"srs\": \"EPSG:2992\"}".to_string()),
        KeyValue::new("note".into(), "kept".to_string()),
    ]
}

/// Writes `n` rows of [`sample`] in row groups of `group` rows: zstd on X, gzip on `name`,
/// snappy elsewhere, no dictionary on Y, the key-value pairs of [`kv`].
fn write_sample(path: &Path, n: usize, group: usize) {
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_column_compression(ColumnPath::from("X"), Compression::ZSTD(ZstdLevel::default()))
        .set_column_compression(ColumnPath::from("name"), Compression::GZIP(GzipLevel::default()))
        .set_column_dictionary_enabled(ColumnPath::from("Y"), false)
        .set_max_row_group_row_count(Some(group))
        .set_key_value_metadata(Some(kv()))
        .build();
    let b = sample(n, 0);
    let mut w = ArrowWriter::try_new(std::fs::File::create(path).unwrap(), b.schema(), Some(props))
        .unwrap();
    // Several writes, so batches and row groups do not line up.
    let mut at = 0;
    while at < n {
        let k = (n - at).min(777);
        w.write(&b.slice(at, k)).unwrap();
        at += k;
    }
    w.close().unwrap();
}

fn read_all(path: &Path) -> (RecordBatch, Arc<ParquetMetaData>) {
    let b = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap()).unwrap();
    let md = Arc::clone(b.metadata());
    let schema = Arc::clone(b.schema());
    let rows = md.file_metadata().num_rows().max(1) as usize;
    // One batch holding every row: small test files only.
    let mut batches: Vec<RecordBatch> =
        b.with_batch_size(rows).build().unwrap().map(|r| r.unwrap()).collect();
    assert!(batches.len() <= 1);
    (batches.pop().unwrap_or_else(|| RecordBatch::new_empty(schema)), md)
}

fn user_kv(md: &ParquetMetaData) -> Vec<KeyValue> {
    let mut v: Vec<KeyValue> = md
        .file_metadata()
        .key_value_metadata()
        .map(|k| k.iter().filter(|k| k.key != "ARROW:schema").cloned().collect())
        .unwrap_or_default();
    v.sort_by(|a, b| a.key.cmp(&b.key));
    v
}

#[test]
fn rewrite_transforms_coordinates_and_keeps_everything_else() {
    let d = dir();
    let (i, o) = (d.path().join("in.parquet"), d.path().join("out.parquet"));
    let n = 5000;
    write_sample(&i, n, 1200);
    // Small chunks: several batches per row group per column.
    let o2 = d.path().join("small-chunks.parquet");
    let report = transform_file(&i, &o, &tf(), &opts()).unwrap();
    assert_eq!(report.points, n as u64);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    transform_file(&i, &o2, &tf(), &TransformOptions { chunk_points: 100, ..opts() }).unwrap();

    let (a, amd) = read_all(&i);
    let (b, bmd) = read_all(&o);
    assert_eq!(a.schema(), b.schema(), "the Arrow schema is kept");
    assert_eq!(user_kv(&amd), user_kv(&bmd));
    let mut want_kv = kv();
    want_kv.sort_by(|a, b| a.key.cmp(&b.key));
    assert_eq!(user_kv(&bmd), want_kv);
    assert_eq!(bmd.num_row_groups(), amd.num_row_groups());
    for g in 0..amd.num_row_groups() {
        let (ga, gb) = (amd.row_group(g), bmd.row_group(g));
        assert_eq!(ga.num_rows(), gb.num_rows());
        for (ca, cb) in ga.columns().iter().zip(gb.columns()) {
            assert_eq!(ca.column_path(), cb.column_path());
            assert_eq!(ca.compression(), cb.compression(), "{}", ca.column_path());
            assert_eq!(
                ca.dictionary_page_offset().is_some(),
                cb.dictionary_page_offset().is_some(),
                "{}",
                ca.column_path()
            );
        }
    }
    assert!(matches!(bmd.row_group(0).column(0).compression(), Compression::ZSTD(_)));
    // Every other column is equal, nulls included.
    for k in [1, 4, 5, 6] {
        assert_eq!(a.column(k).as_ref(), b.column(k).as_ref(), "column {k}");
    }
    assert!(b.column(6).null_count() > 0 && b.column(5).null_count() > 0);
    // (x, y, z) → (10 − y, 20 + x, 30 + z)
    let g = |b: &RecordBatch, k: usize| b.column(k).as_primitive::<Float64Type>().clone();
    let (x, y, z) = (g(&a, 0), g(&a, 2), g(&a, 3));
    let (ox, oy, oz) = (g(&b, 0), g(&b, 2), g(&b, 3));
    for r in 0..n {
        assert_eq!(
            [ox.value(r), oy.value(r), oz.value(r)],
            [10.0 - y.value(r), 20.0 + x.value(r), 30.0 + z.value(r)],
            "row {r}"
        );
    }
    // The batch size changes nothing.
    assert_eq!(read_all(&o2).0, b);
    // info reads it.
    let info = read_info(&o).unwrap();
    assert_eq!(info.points, n as u64);
    assert!(info.detail.starts_with("Parquet"), "{}", info.detail);
}

#[test]
fn f32_lower_case_columns_and_empty_files() {
    let d = dir();
    let (i, o) = (d.path().join("in.parquet"), d.path().join("out.parquet"));
    let c = |v: Vec<f32>| Arc::new(Float32Array::from(v)) as ArrayRef;
    let b = RecordBatch::try_from_iter([
        ("x", c(vec![1.0, 2.0])),
        ("y", c(vec![3.0, 4.0])),
        ("z", c(vec![5.0, 6.0])),
    ])
    .unwrap();
    let mut w = ArrowWriter::try_new(std::fs::File::create(&i).unwrap(), b.schema(), None).unwrap();
    w.write(&b).unwrap();
    w.close().unwrap();
    transform_file(&i, &o, &tf(), &opts()).unwrap();
    let (out, _) = read_all(&o);
    let x = out.column(0).as_primitive::<Float32Type>();
    assert_eq!(x.values().as_ref(), &[7.0f32, 6.0]);

    // No rows at all: the schema is still written.
    let (e, eo) = (d.path().join("empty.parquet"), d.path().join("empty-out.parquet"));
    let w = ArrowWriter::try_new(std::fs::File::create(&e).unwrap(), b.schema(), None).unwrap();
    w.close().unwrap();
    assert_eq!(transform_file(&e, &eo, &tf(), &opts()).unwrap().points, 0);
    assert_eq!(read_all(&eo).0.schema(), b.schema());
}

/// Runs a transform expected to fail; checks the message and that nothing is left behind.
fn refused(input: &Path, want: &str) -> rotbatch::Error {
    let d = input.parent().unwrap();
    let o = d.join("refused-out.parquet");
    let e = transform_file(input, &o, &tf(), &opts()).unwrap_err();
    assert!(e.to_string().contains(want), "{e}");
    assert_eq!(leftovers(d, &[input]), Vec::<std::path::PathBuf>::new());
    e
}

fn write_batch(path: &Path, b: &RecordBatch) {
    let mut w =
        ArrowWriter::try_new(std::fs::File::create(path).unwrap(), b.schema(), None).unwrap();
    w.write(b).unwrap();
    w.close().unwrap();
}

#[test]
fn bad_files_are_errors_that_leave_no_output() {
    let d = dir();
    let sub = |name: &str| {
        let p = d.path().join(name);
        std::fs::create_dir(&p).unwrap();
        p
    };
    // Not Parquet.
    let p = sub("text").join("a.parquet");
    std::fs::write(&p, b"x,y,z\n1,2,3\n").unwrap();
    let e = refused(&p, "not a readable Parquet file");
    assert_eq!(e.kind(), ErrorKind::Parse);
    // Truncated: the footer is gone, or the data.
    let good = d.path().join("good.parquet");
    write_sample(&good, 3000, 1000);
    let bytes = std::fs::read(&good).unwrap();
    for cut in [bytes.len() - 3, bytes.len() / 2, 10] {
        let p = sub(&format!("cut{cut}")).join("a.parquet");
        std::fs::write(&p, &bytes[..cut]).unwrap();
        refused(&p, "Parquet");
    }
    // Data pages overwritten (the footer intact): a decode error, never a panic.
    let mut mangled = bytes.clone();
    for b in &mut mangled[200..2000] {
        *b ^= 0x5a;
    }
    let p = sub("mangled").join("a.parquet");
    std::fs::write(&p, &mangled).unwrap();
    let o = p.with_file_name("o.parquet");
    assert!(transform_file(&p, &o, &tf(), &opts()).is_err());
    assert!(!o.exists());

    // Integer coordinates.
    let p = sub("int").join("a.parquet");
    let ints = |v: i32| Arc::new(Int32Array::from(vec![v; 3])) as ArrayRef;
    write_batch(
        &p,
        &RecordBatch::try_from_iter([("X", ints(1)), ("Y", ints(2)), ("Z", ints(3))]).unwrap(),
    );
    let e = refused(&p, "coordinate column `X` is Int32; expected Float32 or Float64");
    assert_eq!(e.kind(), ErrorKind::Unsupported);
    // No coordinates.
    let p = sub("none").join("a.parquet");
    write_batch(&p, &RecordBatch::try_from_iter([("a", ints(1))]).unwrap());
    refused(&p, "no x, y, z columns");
    // A null coordinate in the second row group.
    let p = sub("null").join("a.parquet");
    let props = WriterProperties::builder().set_max_row_group_row_count(Some(4)).build();
    let zs: ArrayRef =
        Arc::new(Float64Array::from_iter((0..10).map(|i| (i != 6).then_some(i as f64))));
    let b = RecordBatch::try_from_iter([
        ("x", f64s(vec![0.0; 10])),
        ("y", f64s(vec![0.0; 10])),
        ("z", zs),
    ])
    .unwrap();
    let mut w =
        ArrowWriter::try_new(std::fs::File::create(&p).unwrap(), b.schema(), Some(props)).unwrap();
    w.write(&b).unwrap();
    w.close().unwrap();
    refused(&p, "column `z`, row group 1, row 2 (row 6 of the file): null");
    // The conversion path names it the same way.
    let o = p.with_file_name("o.ply");
    let e = transform_file(&p, &o, &tf(), &opts()).unwrap_err();
    assert!(e.to_string().contains("row group 1, row 2 (row 6 of the file)"), "{e}");
    assert!(!o.exists());
    // NaN coordinates are refused as in every format.
    let p = sub("nan").join("a.parquet");
    write_batch(
        &p,
        &RecordBatch::try_from_iter([
            ("x", f64s(vec![0.0, f64::NAN])),
            ("y", f64s(vec![0.0; 2])),
            ("z", f64s(vec![0.0; 2])),
        ])
        .unwrap(),
    );
    refused(&p, "point 1: coordinate is NaN or infinite");
}

/// A column chunk whose data pages say RLE_DICTIONARY but whose dictionary page is gone: the
/// `parquet` crate's decoder panics on it ("Decoder for dict should have been set"; found by
/// fuzzing, `fuzz/regressions/parquet-dictionary-page-missing.parquet`). The io layer checks
/// every page before the decoder sees it and refuses this one by row group, column and page,
/// in the rewrite and in a conversion, for data pages v1 and v2.
#[test]
fn a_dictionary_encoded_page_without_its_dictionary_page_is_refused_by_name() {
    use parquet::file::properties::WriterVersion;
    let d = dir();
    for (k, version) in
        [WriterVersion::PARQUET_1_0, WriterVersion::PARQUET_2_0].into_iter().enumerate()
    {
        let sub = d.path().join(format!("v{k}"));
        std::fs::create_dir(&sub).unwrap();
        let p = sub.join("a.parquet");
        let n = 50;
        let b = RecordBatch::try_from_iter([
            ("X", f64s((0..n).map(|i| i as f64).collect())),
            ("Y", f64s(vec![1.0; n])),
            ("Z", f64s(vec![2.0; n])),
            (
                "Intensity",
                Arc::new(UInt16Array::from_iter_values((0..n).map(|i| (i % 3) as u16))) as _,
            ),
        ])
        .unwrap();
        let props = WriterProperties::builder()
            .set_writer_version(version)
            .set_compression(Compression::UNCOMPRESSED)
            .build();
        let mut w =
            ArrowWriter::try_new(std::fs::File::create(&p).unwrap(), b.schema(), Some(props))
                .unwrap();
        w.write(&b).unwrap();
        w.close().unwrap();
        // The written file reads; then the dictionary page of `Intensity` becomes an index
        // page, which readers skip: its PageHeader starts with field 1 (`type`, i32), in the
        // thrift compact protocol 0x15 then the zigzag varint of the PageType, 2 (DICTIONARY)
        // → 0x04; 1 (INDEX_PAGE) → 0x02 (parquet-format's parquet.thrift).
        let o = sub.join("good-out.parquet");
        transform_file(&p, &o, &tf(), &opts()).unwrap();
        std::fs::remove_file(&o).unwrap();
        let (_, md) = read_all(&p);
        let c = md.row_group(0).column(3);
        assert_eq!(c.column_path().string(), "Intensity");
        let at = c.dictionary_page_offset().expect("a dictionary page") as usize;
        let mut bytes = std::fs::read(&p).unwrap();
        assert_eq!(bytes[at..at + 2], [0x15, 0x04], "a dictionary page header at {at}");
        bytes[at + 1] = 0x02;
        std::fs::write(&p, &bytes).unwrap();

        let want = "row group 0, column `Intensity`, data page 0 (counting from 0): encoded \
                    RLE_DICTIONARY, but no dictionary page comes before it in the column chunk";
        let e = refused(&p, want);
        assert_eq!(e.kind(), ErrorKind::Parse);
        // Refused before the decoder ran, not a decoder panic caught on the way out.
        assert!(!e.to_string().contains("the decoder failed"), "{e}");
        let o = sub.join("o.ply");
        let e = transform_file(&p, &o, &tf(), &opts()).unwrap_err();
        assert!(e.to_string().contains(want), "{e}");
        assert!(!o.exists());
    }
}

#[test]
fn interrupt_flag_stops_before_anything_is_kept() {
    let d = dir();
    let (i, o) = (d.path().join("in.parquet"), d.path().join("out.parquet"));
    write_sample(&i, 3000, 1000);
    let flag = AtomicBool::new(true);
    let e = transform_file(&i, &o, &tf(), &TransformOptions { interrupt: Some(&flag), ..opts() })
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Io);
    assert_eq!(leftovers(d.path(), &[&i]), Vec::<std::path::PathBuf>::new());
}

#[test]
fn ply_to_parquet_and_back_keeps_types_and_normals() {
    let d = dir();
    let i = d.path().join("in.ply");
    std::fs::write(&i, crate::io_formats::ply_bytes(crate::io_formats::Enc::Le, 300)).unwrap();
    let (p, back) = (d.path().join("mid.parquet"), d.path().join("back.ply"));
    transform_file(&i, &p, &tf(), &opts()).unwrap();
    let (b, md) = read_all(&p);
    let names: Vec<&str> = b.schema_ref().fields().iter().map(|f| f.name().as_str()).collect();
    assert_eq!(&names[..3], &["X", "Y", "Z"]);
    assert!(names.contains(&"NormalX") && names.contains(&"Red"), "{names:?}");
    assert_eq!(b.schema_ref().field(0).data_type(), &arrow_schema::DataType::Float32);
    assert_eq!(md.row_group(0).column(0).compression(), Compression::SNAPPY);
    // Rotating back through the inverse restores the PLY's values.
    let inv = rotbatch::io::AffineTransform::try_from_affine([
        0., 1., 0., -20., -1., 0., 0., 10., 0., 0., 1., -30.,
    ])
    .unwrap();
    transform_file(&p, &back, &inv, &opts()).unwrap();
    let (a, c) = (read_cloud(&i).unwrap(), read_cloud(&back).unwrap());
    assert_eq!(a.len(), c.len());
    for k in 0..a.len() {
        assert!((a.x[k] - c.x[k]).abs() < 1e-4 && (a.y[k] - c.y[k]).abs() < 1e-4, "point {k}");
    }
    let red = |c: &rotbatch::io::Cloud| {
        c.columns.iter().find(|c| c.name == "red").unwrap().values.clone()
    };
    assert_eq!(red(&a), red(&c));
    let nx = |c: &rotbatch::io::Cloud| match &c
        .columns
        .iter()
        .find(|c| c.name == "nx")
        .unwrap()
        .values
    {
        ColumnValues::Numbers { values, .. } => values.clone(),
        _ => unreachable!(),
    };
    for (u, v) in nx(&a).iter().zip(nx(&c)) {
        assert!((u - v).abs() < 1e-6);
    }
}

#[test]
fn las_to_parquet_and_back_on_real_data() {
    let Some(root) = testdata() else {
        println!("SKIPPED: no .cache/testdata; run scripts/fetch-test-data.sh");
        return;
    };
    let d = dir();
    for name in ["simple.las", "autzen_trim.laz", "1_4_w_evlr.las"] {
        let las = root.join("laspy").join(name);
        if !las.is_file() {
            println!("SKIPPED: {} missing", las.display());
            continue;
        }
        let p = d.path().join(format!("{name}.parquet"));
        transform_file(&las, &p, &tf(), &opts()).unwrap();
        let (b, _) = read_all(&p);
        let schema = b.schema();
        let field = |n: &str| schema.field_with_name(n).unwrap().data_type().clone();
        // PDAL's names and LAS types.
        assert_eq!(field("X"), arrow_schema::DataType::Float64);
        assert_eq!(field("Intensity"), arrow_schema::DataType::UInt16);
        assert_eq!(field("Classification"), arrow_schema::DataType::UInt8);
        let src = read_cloud(&las).unwrap();
        assert_eq!(b.num_rows(), src.len());
        let inten = b.column_by_name("Intensity").unwrap().as_primitive::<UInt16Type>();
        let want = src.columns.iter().find(|c| c.name == "intensity").unwrap();
        match &want.values {
            ColumnValues::Numbers { values, .. } => {
                assert!(values.iter().zip(inten.values().iter()).all(|(a, &b)| *a == b as f64))
            }
            _ => unreachable!(),
        }
        let x = b.column(0).as_primitive::<Float64Type>();
        for k in (0..src.len()).step_by(97) {
            assert!((x.value(k) - (10.0 - src.y[k])).abs() < 1e-9, "{name} point {k}");
        }
        // And back to LAS: the points return, up to the LAS scale.
        let inv = rotbatch::io::AffineTransform::try_from_affine([
            0., 1., 0., -20., -1., 0., 0., 10., 0., 0., 1., -30.,
        ])
        .unwrap();
        let back = d.path().join(format!("{name}.back.las"));
        transform_file(&p, &back, &inv, &opts()).unwrap();
        let c = read_cloud(&back).unwrap();
        assert_eq!(c.len(), src.len());
        for k in 0..c.len() {
            assert!((c.x[k] - src.x[k]).abs() < 2e-3 && (c.z[k] - src.z[k]).abs() < 2e-3);
        }
        let gps = |c: &rotbatch::io::Cloud| {
            c.columns.iter().find(|c| c.name == "gps_time").map(|c| c.values.clone())
        };
        assert_eq!(gps(&c), gps(&src), "{name}");
    }
    let _ = ROT_Z90_T;
}

#[test]
fn deskew_reads_gps_time_beside_the_coordinates() {
    let d = dir();
    let n = 3000;
    let t: Vec<f64> = (0..n).map(|i| 10.0 + i as f64 * 0.01).collect();
    let x: Vec<f64> = (0..n).map(|i| (i % 17) as f64).collect();
    let b = RecordBatch::try_from_iter([
        ("X", f64s(x.clone())),
        ("Y", f64s(vec![1.0; n])),
        ("Z", f64s(vec![2.0; n])),
        ("GpsTime", f64s(t.clone())),
    ])
    .unwrap();
    let (i, o) = (d.path().join("in.parquet"), d.path().join("out.parquet"));
    let props = WriterProperties::builder().set_max_row_group_row_count(Some(1000)).build();
    let mut w =
        ArrowWriter::try_new(std::fs::File::create(&i).unwrap(), b.schema(), Some(props)).unwrap();
    w.write(&b).unwrap();
    w.close().unwrap();
    // A quarter turn about z and 30 along x between t = 10 and t = 40.
    let h = 0.5f64.sqrt();
    let traj = format!("t,x,y,z,qw,qx,qy,qz\n10,0,0,0,1,0,0,0\n40,30,0,0,{h},0,0,{h}\n");
    let tr = rotbatch::trajectory::Trajectory::from_csv(
        traj.as_bytes(),
        "t.csv",
        rotbatch::Validation::Strict,
    )
    .unwrap();
    let dt = rotbatch::io::DeskewTransform::new(tr.clone(), Default::default()).unwrap();
    transform_file(&i, &o, &dt, &TransformOptions { chunk_points: 333, ..opts() }).unwrap();
    // The same points through CSV (the neutral model's path) give the same result.
    let (c, co) = (d.path().join("in.csv"), d.path().join("out.csv"));
    let mut text = String::from("x,y,z,gps_time\n");
    for k in 0..n {
        text.push_str(&format!("{},1,2,{}\n", x[k], t[k]));
    }
    std::fs::write(&c, text).unwrap();
    transform_file(&c, &co, &dt, &opts()).unwrap();
    let (a, want) = (read_all(&o).0, read_cloud(&co).unwrap());
    let ox = a.column(0).as_primitive::<Float64Type>();
    let oy = a.column(1).as_primitive::<Float64Type>();
    for k in 0..n {
        assert!(
            (ox.value(k) - want.x[k]).abs() < 1e-9 && (oy.value(k) - want.y[k]).abs() < 1e-9,
            "point {k}"
        );
    }
    // The last point took (almost) the whole quarter turn and move: (x, 1) → (30 − 1, x).
    let k = n - 1;
    assert!((oy.value(k) - x[k]).abs() < 0.1, "{}", oy.value(k));
    // A file without the time column is refused, naming what it has.
    let no_time = RecordBatch::try_from_iter([
        ("X", f64s(vec![0.0])),
        ("Y", f64s(vec![0.0])),
        ("Z", f64s(vec![0.0])),
    ])
    .unwrap();
    write_batch(&d.path().join("x.parquet"), &no_time);
    let e = transform_file(&d.path().join("x.parquet"), &d.path().join("y.parquet"), &dt, &opts())
        .unwrap_err();
    assert!(e.to_string().contains("no column `gps_time`"), "{e}");
}
