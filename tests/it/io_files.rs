//! Integration tests: io_files — the streaming paths at sizes where they split work
//! (text pieces, LAZ chunks, record blocks), their chunking, and `precision`.

use crate::io_formats::{Enc, dir, opts, ply_bytes, tf};
use rotbatch::io::{TransformOptions, transform_file};
use std::path::Path;
use std::sync::Mutex;

/// XYZ lines `i/4 2i/4 -i/4 tag`, a comment every 1000 lines, CRLF on every seventh.
fn big_xyz(n: usize) -> String {
    let mut s = String::new();
    for i in 0..n {
        if i % 1000 == 0 {
            s.push_str("# block\n");
        }
        let f = i as f64 / 4.0;
        let end = if i % 7 == 0 { "\r\n" } else { "\n" };
        s.push_str(&format!("{f} {} {} t{i}{end}", 2.0 * f, -f));
    }
    s
}

#[test]
fn text_split_into_parallel_pieces_keeps_every_line_in_order() {
    let d = dir();
    let (a, b) = (d.path().join("a.xyz"), d.path().join("b.xyz"));
    let n = 150_000;
    std::fs::write(&a, big_xyz(n)).unwrap();
    // Small chunks: many blocks, each cut into pieces at line breaks.
    let r =
        transform_file(&a, &b, &tf(), &TransformOptions { chunk_points: 5000, ..opts() }).unwrap();
    assert_eq!(r.points, n as u64);
    let out = std::fs::read_to_string(&b).unwrap();
    let mut i = 0;
    for line in out.split_inclusive('\n') {
        if line.starts_with('#') {
            assert_eq!(line, "# block\n");
            continue;
        }
        let f = i as f64 / 4.0;
        // (x, y, z) → (10 − y, 20 + x, 30 + z)
        let end = if i % 7 == 0 { "\r\n" } else { "\n" };
        let want = format!("{} {} {} t{i}{end}", 10.0 - 2.0 * f, 20.0 + f, 30.0 - f);
        assert_eq!(line, want, "point {i}");
        i += 1;
    }
    assert_eq!(i, n);
}

#[test]
fn text_errors_deep_in_a_big_file_name_the_right_line() {
    let d = dir();
    let (a, b) = (d.path().join("a.xyz"), d.path().join("b.xyz"));
    let mut s = big_xyz(120_000);
    // Line numbers count the comment lines: 1 comment per 1000 points before it.
    let at = s.match_indices('\n').nth(100_000).unwrap().0 + 1;
    s.insert_str(at, "1 2 oops\n");
    std::fs::write(&a, s).unwrap();
    let e = transform_file(&a, &b, &tf(), &TransformOptions { chunk_points: 7000, ..opts() })
        .unwrap_err();
    assert!(e.to_string().contains("line 100002") && e.to_string().contains("oops"), "{e}");
    assert!(!b.exists());
}

#[test]
fn text_seam_errors_deep_in_a_big_file_name_the_file_wide_point_and_line() {
    // The pieces of a block are transformed in parallel, each numbering its own points; the
    // error must still name the point and the line in the file.
    let d = dir();
    let (a, b) = (d.path().join("a.xyz"), d.path().join("b.xyz"));
    let mut s = big_xyz(120_000);
    // After 100 000 points and the 100 comment lines before them: line 100 101.
    let at = s.match_indices('\n').nth(100_099).unwrap().0 + 1;
    s.insert_str(at, "1 inf 3\n");
    std::fs::write(&a, s).unwrap();
    let e = transform_file(&a, &b, &tf(), &TransformOptions { chunk_points: 7000, ..opts() })
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 100101") && e.contains("point 100000"), "{e}");
    assert!(!b.exists());
}

#[test]
fn precision_sets_the_decimals_of_text_coordinates_only() {
    let d = dir();
    let (a, b) = (d.path().join("a.xyz"), d.path().join("b.csv"));
    std::fs::write(&a, "1 2 3 0.123456789\n").unwrap();
    transform_file(
        &a,
        &d.path().join("o.xyz"),
        &tf(),
        &TransformOptions { precision: Some(2), ..opts() },
    )
    .unwrap();
    assert_eq!(
        std::fs::read_to_string(d.path().join("o.xyz")).unwrap(),
        "8.00 21.00 33.00 0.123456789\n"
    );
    std::fs::write(&b, "x,y,z\n1,2,3\n").unwrap();
    transform_file(
        &b,
        &d.path().join("o.csv"),
        &tf(),
        &TransformOptions { precision: Some(0), ..opts() },
    )
    .unwrap();
    assert_eq!(std::fs::read_to_string(d.path().join("o.csv")).unwrap(), "x,y,z\n8,21,33\n");
}

/// The rows of a text file, each split at `delim`.
fn rows(path: &Path, delim: char) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split(delim).map(String::from).collect())
        .collect()
}

#[test]
fn precision_leaves_rotated_normals_whole_and_holds_when_converting_to_text() {
    let d = dir();
    let a = d.path().join("a.csv");
    std::fs::write(&a, "x,y,z,nx,ny,nz\n1.23456,2,3,0.6,0.64,0.48\n-4,5.5,6,0,0.28,0.96\n")
        .unwrap();
    let run = |out: &str, precision| {
        let o = d.path().join(out);
        transform_file(&a, &o, &tf(), &TransformOptions { precision, ..opts() }).unwrap();
        o
    };
    // Same format: x y z to one decimal, the rotated normals as without `--precision`.
    let (full, short) = (rows(&run("full.csv", None), ','), rows(&run("p1.csv", Some(1)), ','));
    assert_eq!(short[1][..3], ["8.0", "21.2", "33.0"]);
    assert_eq!(short[2][..3], ["4.5", "16.0", "36.0"]);
    for (f, s) in full.iter().zip(&short).skip(1) {
        assert_eq!(f[3..], s[3..]);
        assert!(f[3..].iter().any(|v| v.len() > 4), "{f:?}: the normals must have digits to lose");
    }
    // Another format through the neutral model: the same decimals.
    let conv = rows(&run("p1.xyz", Some(1)), ' ');
    assert_eq!(conv[0], ["#", "x", "y", "z", "nx", "ny", "nz"]);
    assert_eq!(conv[1][..3], short[1][..3]);
    assert_eq!(conv[2][..3], short[2][..3]);
}

/// The points reported after each chunk: the file is processed in bounded steps.
fn steps(input: &Path, output: &Path, chunk: usize) -> Vec<u64> {
    let seen = Mutex::new(Vec::new());
    let progress = |done: u64| seen.lock().unwrap().push(done);
    let o = TransformOptions { chunk_points: chunk, progress: Some(&progress), ..opts() };
    transform_file(input, output, &tf(), &o).unwrap();
    let v = seen.into_inner().unwrap();
    let mut last = 0;
    v.iter()
        .map(|&d| {
            let s = d - last;
            last = d;
            s
        })
        .collect()
}

#[test]
fn every_format_streams_in_bounded_chunks() {
    let d = dir();
    let n = 200_000;
    let ply = d.path().join("a.ply");
    std::fs::write(&ply, ply_bytes(Enc::Le, n)).unwrap();
    let s = steps(&ply, &d.path().join("b.ply"), 10_000);
    assert!(s.len() >= 20 && s.iter().all(|&k| k <= 10_000), "PLY {s:?}");

    let xyz = d.path().join("a.xyz");
    std::fs::write(&xyz, big_xyz(n)).unwrap();
    // Text goes in blocks of at least 256 KiB: lines here are ≥ 14 bytes.
    let s = steps(&xyz, &d.path().join("b.xyz"), 1000);
    assert!(s.len() >= 10 && s.iter().all(|&k| k <= (256 << 10) / 14), "XYZ {s:?}");

    #[cfg(feature = "las")]
    {
        let las = d.path().join("a.las");
        crate::io_formats::write_las(&las, n);
        let s = steps(&las, &d.path().join("b.las"), 10_000);
        assert!(s.len() >= 20 && s.iter().all(|&k| k <= 10_000), "LAS {s:?}");
        // LAZ: 50 000-point chunks, four per worker thread and step.
        let laz = d.path().join("b.laz");
        let s = steps(&las, &laz, 10_000);
        let per = 4 * 50_000 * rayon::current_num_threads().max(1) as u64;
        assert!(!s.is_empty() && s.iter().all(|&k| k <= per), "LAS→LAZ {s:?}");
        let s = steps(&laz, &d.path().join("c.laz"), 10_000);
        assert!(!s.is_empty() && s.iter().all(|&k| k <= per), "LAZ {s:?}");
        // And the chunked LAZ reads back with the las crate, every point transformed twice.
        let mut r = las::Reader::from_path(d.path().join("c.laz")).unwrap();
        assert_eq!(r.header().number_of_points(), n as u64);
        let p: Vec<las::Point> = r.read_all().unwrap().points().map(|p| p.unwrap()).collect();
        // Twice (x, y) → (10 − y, 20 + x) is (x, y) → (−10 − x, 30 − y).
        let want_x = |i: usize| -(1000.0 + i as f64) - 10.0;
        assert!((p[1234].x - want_x(1234)).abs() < 1e-3, "{}", p[1234].x);
    }
}

#[test]
fn non_finite_values_in_split_binary_ply_name_the_point_and_byte() {
    let d = dir();
    let n = 50_000usize;
    let head = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\n\
         property float y\nproperty float z\nproperty float nx\nproperty float ny\n\
         property float nz\nend_header\n"
    );
    let mut b = head.clone().into_bytes();
    for i in 0..n {
        for v in [i as f32, 1.0, 2.0, 0.0, 0.0, 1.0] {
            b.extend(v.to_le_bytes());
        }
    }
    let at = head.len() + 40_000 * 24 + 4;
    for (what, bad) in [("coordinate", f32::NAN), ("normal", f32::INFINITY)] {
        let mut m = b.clone();
        let off = if what == "normal" { at + 12 } else { at };
        m[off..off + 4].copy_from_slice(&bad.to_le_bytes());
        let (i, o) = (d.path().join("i.ply"), d.path().join("o.ply"));
        std::fs::write(&i, &m).unwrap();
        let e = transform_file(&i, &o, &tf(), &opts()).unwrap_err().to_string();
        assert!(e.contains("point 40000") && e.contains(what), "{e}");
        assert!(e.contains(&format!("byte {}", head.len() + 40_000 * 24)), "{e}");
        assert!(!o.exists());
    }
}

/// A COPC input's octree records are dropped (the moved points leave their cubes and the
/// recompressed chunks move): the output is a plain LAZ with every point, and says so.
#[test]
fn copc_input_gives_plain_laz_without_stale_octree_records() {
    let Some(data) = crate::cli::testdata() else { return };
    let src = data.join("laspy/simple.copc.laz");
    let d = dir();
    let out = d.path().join("out.laz");
    let r = transform_file(&src, &out, &tf(), &opts()).unwrap();
    assert!(r.warnings.iter().any(|w| w.contains("COPC")), "{:?}", r.warnings);
    // The records' user id is "copc" padded with NULs to 16 bytes.
    let copc_user = b"copc\0\0\0\0\0\0\0\0\0\0\0\0";
    let has = |p: &Path| std::fs::read(p).unwrap().windows(16).any(|w| w == copc_user);
    assert!(has(&src), "the input is COPC");
    assert!(!has(&out), "no copc record carried");
    let (a, b) = (rotbatch::io::read_cloud(&src).unwrap(), rotbatch::io::read_cloud(&out).unwrap());
    assert_eq!(a.x.len(), b.x.len());
    // (x, y, z) → (10 − y, 20 + x, 30 + z), to the 0.01 quantum of the file.
    for i in 0..a.x.len() {
        let want = [10.0 - a.y[i], 20.0 + a.x[i], 30.0 + a.z[i]];
        let got = [b.x[i], b.y[i], b.z[i]];
        for k in 0..3 {
            assert!((want[k] - got[k]).abs() <= 0.0051, "point {i}: {got:?} vs {want:?}");
        }
    }
}

/// LAS 1.3 keeps internal waveform packets in an EVLR found only through the header's
/// pointer at byte 227: the record is carried after the points and the pointer follows it,
/// in LAS and LAZ output.
#[test]
fn las_1_3_waveform_record_is_carried_and_its_pointer_follows() {
    let Some(data) = crate::cli::testdata() else { return };
    let src = data.join("laspy/simple1_3.las");
    let input = std::fs::read(&src).unwrap();
    let at = |b: &[u8]| u64::from_le_bytes(b[227..235].try_into().unwrap()) as usize;
    let old = at(&input);
    assert!(old > 0 && old < input.len(), "the test file has an internal waveform record");
    let record = &input[old..];
    let d = dir();
    for ext in ["las", "laz"] {
        let out = d.path().join(format!("out.{ext}"));
        transform_file(&src, &out, &tf(), &opts()).unwrap();
        let b = std::fs::read(&out).unwrap();
        let new = at(&b);
        assert!(new > 0 && new + record.len() <= b.len(), "{ext}: pointer {new} of {}", b.len());
        assert_eq!(&b[new..new + record.len()], record, "{ext}: the record, byte for byte");
    }
}
