//! Integration tests: io_formats — every format read, transformed and written back through
//! the library API, with everything that is not a coordinate carried through.

use rotbatch::ErrorKind;
use rotbatch::io::{
    AffineTransform, ChunkTransform, Format, TransformOptions, read_info, transform_file,
};
use std::path::{Path, PathBuf};

/// 90° about z, then translate by (10, 20, 30): (x, y, z) → (10 − y, 20 + x, 30 + z).
pub(crate) const ROT_Z90_T: [f64; 12] = [0., -1., 0., 10., 1., 0., 0., 20., 0., 0., 1., 30.];

pub(crate) fn tf() -> AffineTransform {
    AffineTransform::try_from_affine(ROT_Z90_T).unwrap()
}

pub(crate) fn opts() -> TransformOptions<'static> {
    TransformOptions::default()
}

pub(crate) fn dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Files in `dir` other than `keep`: what a failed run must not leave behind.
pub(crate) fn leftovers(dir: &Path, keep: &[&Path]) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| !keep.iter().any(|k| k == p))
        .collect()
}

#[derive(Clone, Copy, PartialEq, Debug)]
pub(crate) enum Enc {
    Ascii,
    Le,
    Be,
}

/// A PLY with float positions and normals, uchar colors, a vertex list property, a face
/// element, comments and obj_info. Vertex i is at (i, 2i, −i)/4 with normal (1, 0, 0).
pub(crate) fn ply_bytes(enc: Enc, n: usize) -> Vec<u8> {
    let fmt = match enc {
        Enc::Ascii => "ascii",
        Enc::Le => "binary_little_endian",
        Enc::Be => "binary_big_endian",
    };
    let mut out = format!(
        "ply\nformat {fmt} 1.0\ncomment made for a test\nobj_info scanner 7\nelement vertex {n}\n\
         property float x\nproperty float y\nproperty float z\nproperty float nx\n\
         property float ny\nproperty float nz\nproperty uchar red\nproperty list uchar short tags\n\
         property uchar green\nelement face 2\nproperty list uchar int vertex_indices\n\
         property int flags\nend_header\n"
    )
    .into_bytes();
    let big = enc == Enc::Be;
    let f = |v: f32, o: &mut Vec<u8>| o.extend(if big { v.to_be_bytes() } else { v.to_le_bytes() });
    let i32b =
        |v: i32, o: &mut Vec<u8>| o.extend(if big { v.to_be_bytes() } else { v.to_le_bytes() });
    let i16b =
        |v: i16, o: &mut Vec<u8>| o.extend(if big { v.to_be_bytes() } else { v.to_le_bytes() });
    for i in 0..n {
        let p = [i as f32 / 4.0, 2.0 * i as f32 / 4.0, -(i as f32) / 4.0, 1.0, 0.0, 0.0];
        let tags: Vec<i16> = (0..(i % 3) as i16).map(|k| k - 7).collect();
        if enc == Enc::Ascii {
            let t: Vec<String> = tags.iter().map(|t| t.to_string()).collect();
            let mut line = format!(
                "{} {} {} {} {} {} {} {}",
                p[0],
                p[1],
                p[2],
                p[3],
                p[4],
                p[5],
                i % 256,
                tags.len()
            );
            for s in t {
                line.push(' ');
                line.push_str(&s);
            }
            line.push_str(&format!(" {}\n", (i * 7) % 256));
            out.extend(line.bytes());
        } else {
            for v in p {
                f(v, &mut out);
            }
            out.push((i % 256) as u8);
            out.push(tags.len() as u8);
            for t in tags {
                i16b(t, &mut out);
            }
            out.push(((i * 7) % 256) as u8);
        }
    }
    for (k, face) in [[0, 1, 2], [2, 1, 0]].iter().enumerate() {
        if enc == Enc::Ascii {
            out.extend(format!("3 {} {} {} {}\n", face[0], face[1], face[2], -(k as i32)).bytes());
        } else {
            out.push(3);
            for &v in face {
                i32b(v, &mut out);
            }
            i32b(-(k as i32), &mut out);
        }
    }
    out
}

/// Splits a PLY into (header bytes, body bytes).
fn split_header(b: &[u8]) -> (&[u8], &[u8]) {
    let end = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    b.split_at(end)
}

fn expected_f32(i: usize) -> ([f32; 3], [f32; 3]) {
    let (x, y, z) = (i as f32 / 4.0, 2.0 * i as f32 / 4.0, -(i as f32) / 4.0);
    let mut p = ([x], [y], [z]);
    tf().apply_f32(&mut p.0, &mut p.1, &mut p.2).unwrap();
    ([p.0[0], p.1[0], p.2[0]], [0.0, 1.0, 0.0])
}

#[test]
fn ply_every_encoding_rotates_positions_and_normals_and_keeps_everything_else() {
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        let d = dir();
        let (a, b) = (d.path().join("in.ply"), d.path().join("out.ply"));
        let n = 37;
        std::fs::write(&a, ply_bytes(enc, n)).unwrap();
        // Small chunks so chunk edges are crossed.
        let o = TransformOptions { chunk_points: 5, ..opts() };
        let r = transform_file(&a, &b, &tf(), &o).unwrap();
        assert_eq!(r.points, n as u64);
        assert!(r.warnings.is_empty());
        let (src, out) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        let (h0, _) = split_header(&src);
        let (h1, body) = split_header(&out);
        assert_eq!(h0, h1, "{enc:?}: header must be carried byte for byte");
        if enc == Enc::Ascii {
            let text = std::str::from_utf8(body).unwrap();
            let lines: Vec<&str> = text.lines().collect();
            assert_eq!(lines.len(), n + 2);
            for (i, l) in lines[..n].iter().enumerate() {
                let t: Vec<&str> = l.split(' ').collect();
                let (p, nv) = expected_f32(i);
                let got: Vec<f32> = t[..6].iter().map(|s| s.parse().unwrap()).collect();
                assert_eq!(&got[..3], &p[..], "{enc:?} vertex {i}");
                assert_eq!(&got[3..6], &nv[..], "{enc:?} normal {i}");
                let src_line =
                    std::str::from_utf8(split_header(&src).1).unwrap().lines().nth(i).unwrap();
                let s: Vec<&str> = src_line.split(' ').collect();
                assert_eq!(t[6..], s[6..], "{enc:?}: colors and list carried");
            }
            assert_eq!(lines[n], "3 0 1 2 0");
            assert_eq!(lines[n + 1], "3 2 1 0 -1");
        } else {
            let big = enc == Enc::Be;
            let rd = |b: &[u8]| {
                let a: [u8; 4] = b[..4].try_into().unwrap();
                if big { f32::from_be_bytes(a) } else { f32::from_le_bytes(a) }
            };
            let (_, sbody) = split_header(&src);
            let mut at = 0;
            for i in 0..n {
                let rec_len = 24 + 1 + 1 + 2 * (i % 3) + 1;
                let rec = &body[at..at + rec_len];
                let (p, nv) = expected_f32(i);
                for k in 0..3 {
                    assert_eq!(rd(&rec[4 * k..]), p[k], "{enc:?} vertex {i} axis {k}");
                    assert_eq!(rd(&rec[12 + 4 * k..]), nv[k], "{enc:?} normal {i} axis {k}");
                }
                assert_eq!(
                    rec[24..],
                    sbody[at + 24..at + rec_len],
                    "{enc:?}: non-coordinate bytes carried"
                );
                at += rec_len;
            }
            assert_eq!(body[at..], sbody[at..], "{enc:?}: faces carried byte for byte");
        }
    }
}

#[test]
fn ply_double_properties_use_f64_and_affine_normals_are_renormalized() {
    let d = dir();
    let (a, b) = (d.path().join("in.ply"), d.path().join("out.ply"));
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\n\
        property double y\nproperty double z\nproperty double nx\nproperty double ny\n\
        property double nz\nend_header\n"
        .to_vec();
    let s = 0.5f64.sqrt();
    for v in [0.1f64, 0.2, 0.3, s, s, 0.0] {
        bytes.extend(v.to_le_bytes());
    }
    std::fs::write(&a, &bytes).unwrap();
    // Stretch x by 2: a normal on the plane x = y tilts towards y and stays unit length.
    let t =
        AffineTransform::try_from_affine([2., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 5.]).unwrap();
    transform_file(&a, &b, &t, &opts()).unwrap();
    let out = std::fs::read(&b).unwrap();
    let body = split_header(&out).1;
    let v: Vec<f64> = body.chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
    assert_eq!(&v[..3], &[0.2, 0.2, 5.3]);
    let len = (v[3] * v[3] + v[4] * v[4] + v[5] * v[5]).sqrt();
    assert!((len - 1.0).abs() < 1e-15 && (v[4] / v[3] - 2.0).abs() < 1e-12, "{v:?}");
}

#[test]
fn ply_truncated_at_every_offset_is_an_error_never_a_panic_and_leaves_no_output() {
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        let full = ply_bytes(enc, 9);
        let d = dir();
        let (a, b) = (d.path().join("in.ply"), d.path().join("out.ply"));
        for cut in 0..full.len() {
            std::fs::write(&a, &full[..cut]).unwrap();
            // Cuts that only drop the final newline of an ascii file leave a valid file.
            if enc == Enc::Ascii && cut == full.len() - 1 {
                continue;
            }
            let e =
                transform_file(&a, &b, &tf(), &opts()).expect_err(&format!("{enc:?} cut at {cut}"));
            assert!(
                matches!(e.kind(), ErrorKind::Parse | ErrorKind::Unsupported),
                "{enc:?} {cut}: {e}"
            );
            assert!(e.to_string().contains("in.ply"), "names the file: {e}");
            assert!(
                e.to_string().contains("line ") || e.to_string().contains("byte "),
                "names the place: {e}"
            );
            assert_eq!(leftovers(d.path(), &[&a]), Vec::<PathBuf>::new(), "{enc:?} cut {cut}");
        }
    }
}

#[test]
fn ply_flipped_bytes_never_panic() {
    // A small deterministic generator: the test must not depend on a seed source.
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        let full = ply_bytes(enc, 6);
        let d = dir();
        let (a, b) = (d.path().join("in.ply"), d.path().join("out.ply"));
        for _ in 0..300 {
            let mut m = full.clone();
            for _ in 0..1 + next() % 3 {
                let i = (next() % m.len() as u64) as usize;
                m[i] ^= 1 << (next() % 8);
            }
            std::fs::write(&a, &m).unwrap();
            match transform_file(&a, &b, &tf(), &TransformOptions { force: true, ..opts() }) {
                Ok(_) => {}
                Err(e) => {
                    assert!(!e.to_string().is_empty());
                    assert!(!b.exists() || leftovers(d.path(), &[&a, &b]).is_empty());
                }
            }
            assert!(leftovers(d.path(), &[&a, &b]).is_empty(), "no temp files left");
        }
    }
}

#[test]
fn ply_malformed_headers_and_bodies_name_what_was_expected() {
    let cases: &[(&str, &[u8], &str)] = &[
        ("magic", b"plx\nformat ascii 1.0\nend_header\n", "line 1"),
        ("format", b"ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown format"),
        ("type", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n", "unknown property type"),
        ("count", b"ply\nformat ascii 1.0\nelement vertex -3\nend_header\n", "not a non-negative integer"),
        ("noxyz", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float q\nend_header\n1\n", "no x, y, z"),
        (
            "intxyz",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nproperty int y\nproperty int z\nend_header\n1 2 3\n",
            "expected all float or all double",
        ),
        (
            "text",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 two 3\n",
            "line 8: record 0 of element `vertex`: value \"two\" of `y` is not a float",
        ),
        (
            "few",
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n",
            "file ends before record 1",
        ),
        (
            "many",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n4 5 6\n",
            "element counts are wrong",
        ),
        (
            "extra-token",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3 4\n",
            "4 values where the header declares 3",
        ),
        ("noend", b"ply\nformat ascii 1.0\nelement vertex 1\n", "expected `end_header`"),
        (
            "nan",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 NaN 3\n",
            "NaN or infinite",
        ),
    ];
    let d = dir();
    let b = d.path().join("out.ply");
    for (name, bytes, want) in cases {
        let a = d.path().join(format!("{name}.ply"));
        std::fs::write(&a, bytes).unwrap();
        let e = transform_file(&a, &b, &tf(), &opts()).expect_err(name);
        let msg = e.to_string();
        assert!(msg.contains(want), "{name}: {msg}");
        assert!(msg.contains(&format!("{name}.ply")), "{name}: {msg}");
        assert!(!b.exists());
    }
    // Binary truncation names the byte offset.
    let a = d.path().join("cut.ply");
    let full = ply_bytes(Enc::Le, 3);
    let h = split_header(&full).0.len();
    std::fs::write(&a, &full[..h + 10]).unwrap();
    let e = transform_file(&a, &b, &tf(), &opts()).unwrap_err();
    assert!(e.to_string().contains(&format!("byte {}", h + 10)), "{e}");
}

#[test]
fn xyz_keeps_comments_separators_and_extra_columns() {
    let d = dir();
    let (a, b) = (d.path().join("in.xyz"), d.path().join("out.xyz"));
    let src = "# header comment\n// another\n\n1 2 3 255 0 0 label\r\n0.1\t0.2\t0.3\n  -1   -2 -3  extra  \n";
    std::fs::write(&a, src).unwrap();
    let r = transform_file(&a, &b, &tf(), &TransformOptions { chunk_points: 2, ..opts() }).unwrap();
    assert_eq!(r.points, 3);
    assert!(r.warnings.iter().any(|w| w.contains("not rotated")), "six columns may be normals");
    let out = std::fs::read_to_string(&b).unwrap();
    let want = format!(
        "# header comment\n// another\n\n8 21 33 255 0 0 label\r\n{}\t{}\t{}\n  12   19 27  extra  \n",
        10.0 - 0.2,
        20.0 + 0.1,
        30.0 + 0.3
    );
    assert_eq!(out, want);
}

#[test]
fn text_coordinates_round_trip_exactly() {
    let d = dir();
    let (a, b) = (d.path().join("in.xyz"), d.path().join("out.xyz"));
    let vals: [f64; 6] = [0.1, 1.0 / 3.0, 1e-300, 6.02214076e23, -123456.789012345, 5e-324];
    let src: String = vals.iter().map(|v| format!("{v:e} {v:e} {v:e}\n")).collect();
    std::fs::write(&a, &src).unwrap();
    transform_file(&a, &b, &AffineTransform::identity(), &opts()).unwrap();
    let out = std::fs::read_to_string(&b).unwrap();
    for (line, v) in out.lines().zip(vals) {
        for t in line.split(' ') {
            assert_eq!(t.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{line}");
        }
        assert!(line.len() < 80, "short form: {line}");
    }
}

#[test]
fn xyz_bad_lines_name_the_line() {
    let d = dir();
    let b = d.path().join("out.xyz");
    for (src, want) in
        [("1 2 3\n1 2\n", "line 2: 2 column(s)"), ("# c\n1 2 x\n", "line 2: column 3 value \"x\"")]
    {
        let a = d.path().join("in.xyz");
        std::fs::write(&a, src).unwrap();
        let e = transform_file(&a, &b, &tf(), &opts()).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Parse);
        assert!(e.to_string().contains(want) && e.to_string().contains("in.xyz"), "{e}");
        assert!(!b.exists());
    }
}

#[test]
fn csv_finds_named_columns_keeps_the_rest_and_rotates_normals() {
    let d = dir();
    let (a, b) = (d.path().join("in.csv"), d.path().join("out.csv"));
    std::fs::write(
        &a,
        "id,\"name, quoted\",Z,Y,X,nx,ny,nz\n7,\"a,b\",3,2,1,1,0,0\n8,c,0,0,0,0,1,0\n",
    )
    .unwrap();
    transform_file(&a, &b, &tf(), &opts()).unwrap();
    let out = std::fs::read_to_string(&b).unwrap();
    assert_eq!(
        out,
        "id,\"name, quoted\",Z,Y,X,nx,ny,nz\n7,\"a,b\",33,21,8,0,1,0\n8,c,30,20,10,-1,0,0\n"
    );
    for (src, want) in [
        ("a,b,c\n1,2,3\n", "no `x` column"),
        ("x,y,z\n1,2\n", "line 2: 2 fields; expected 3"),
        ("x,y,z\n1,2,zz\n", "line 2: z value \"zz\" is not a number"),
    ] {
        std::fs::write(&a, src).unwrap();
        let e =
            transform_file(&a, &b, &tf(), &TransformOptions { force: true, ..opts() }).unwrap_err();
        assert!(e.to_string().contains(want), "{e}");
    }
}

#[test]
fn output_rules_refuse_overwrites_and_same_file() {
    let d = dir();
    let (a, b) = (d.path().join("in.xyz"), d.path().join("out.xyz"));
    std::fs::write(&a, "1 2 3\n").unwrap();
    std::fs::write(&b, "old").unwrap();
    let e = transform_file(&a, &b, &tf(), &opts()).unwrap_err();
    assert!(e.to_string().contains("--force"), "{e}");
    assert_eq!(std::fs::read_to_string(&b).unwrap(), "old");
    transform_file(&a, &b, &tf(), &TransformOptions { force: true, ..opts() }).unwrap();
    assert_eq!(std::fs::read_to_string(&b).unwrap(), "8 21 33\n");
    // The same file through another spelling of its path.
    let same = d.path().join(".").join("in.xyz");
    let e =
        transform_file(&a, &same, &tf(), &TransformOptions { force: true, ..opts() }).unwrap_err();
    assert!(e.to_string().contains("output is the input"), "{e}");
    assert_eq!(std::fs::read_to_string(&a).unwrap(), "1 2 3\n");
    // And through a hard link.
    let link = d.path().join("link.xyz");
    std::fs::hard_link(&a, &link).unwrap();
    let e =
        transform_file(&a, &link, &tf(), &TransformOptions { force: true, ..opts() }).unwrap_err();
    assert!(e.to_string().contains("output is the input"), "{e}");
    std::fs::remove_file(&link).unwrap();
    // An error mid-file leaves the old output untouched and no temporary file.
    std::fs::write(&a, "1 2 3\n4 5 six\n").unwrap();
    transform_file(&a, &b, &tf(), &TransformOptions { force: true, chunk_points: 1, ..opts() })
        .unwrap_err();
    assert_eq!(std::fs::read_to_string(&b).unwrap(), "8 21 33\n");
    assert!(leftovers(d.path(), &[&a, &b]).is_empty());
}

#[test]
fn conversions_keep_what_the_target_holds_and_report_the_rest() {
    let d = dir();
    let ply = d.path().join("in.ply");
    std::fs::write(&ply, ply_bytes(Enc::Le, 12)).unwrap();
    // PLY → CSV: positions and normals transformed, scalar properties as columns.
    let csv = d.path().join("a.csv");
    let r = transform_file(&ply, &csv, &tf(), &opts()).unwrap();
    assert!(r.warnings.iter().any(|w| w.contains("element `face`")), "{:?}", r.warnings);
    assert!(r.warnings.iter().any(|w| w.contains("list property `tags`")), "{:?}", r.warnings);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "x,y,z,nx,ny,nz,red,green");
    let row3: Vec<f64> = lines.nth(3).unwrap().split(',').map(|s| s.parse().unwrap()).collect();
    let (p, nv) = expected_f32(3);
    // Converted through f64 from the f32 input.
    let mut q = ([0.75f64], [1.5f64], [-0.75f64]);
    tf().apply_f64(&mut q.0, &mut q.1, &mut q.2).unwrap();
    assert_eq!(&row3[..3], &[q.0[0], q.1[0], q.2[0]]);
    assert!((row3[0] - f64::from(p[0])).abs() < 1e-5);
    assert_eq!(&row3[3..6], &nv.map(f64::from)[..]);
    assert_eq!(&row3[6..], &[3.0, 21.0]);
    // CSV → PLY → XYZ: back to the same numbers (the inverse transform undoes it).
    let ply2 = d.path().join("b.ply");
    let r = transform_file(&csv, &ply2, &AffineTransform::identity(), &opts()).unwrap();
    assert_eq!(r.points, 12);
    let info = read_info(&ply2).unwrap();
    assert_eq!(info.points, 12);
    let names: Vec<&str> = info.properties.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["x", "y", "z", "nx", "ny", "nz", "red", "green"]);
    let xyz = d.path().join("c.xyz");
    transform_file(&ply2, &xyz, &AffineTransform::identity(), &opts()).unwrap();
    let back = std::fs::read_to_string(&xyz).unwrap();
    assert!(back.starts_with("# x y z nx ny nz red green\n"), "{back}");
    assert_eq!(
        back.lines()
            .nth(4)
            .unwrap()
            .split(' ')
            .map(|s| s.parse::<f64>().unwrap())
            .collect::<Vec<_>>(),
        row3
    );
}

#[test]
fn info_reports_counts_types_bounds_and_centroid() {
    let d = dir();
    let ply = d.path().join("in.ply");
    std::fs::write(&ply, ply_bytes(Enc::Be, 5)).unwrap();
    let info = read_info(&ply).unwrap();
    assert_eq!(info.format, Format::Ply);
    assert_eq!(info.detail, "PLY binary_big_endian 1.0");
    assert_eq!(info.points, 5);
    assert!(info.properties.iter().any(|p| p.name == "tags" && p.ty == "list uchar short"));
    assert!(info.properties.iter().any(|p| p.name == "face.vertex_indices"));
    assert_eq!(info.bounds, Some(([0.0, 0.0, -1.0], [1.0, 2.0, 0.0])));
    assert_eq!(info.centroid, Some([0.5, 1.0, -0.5]));
    let shown = info.to_string();
    assert!(shown.contains("points:     5") && shown.contains("centroid:   0.5 1 -0.5"), "{shown}");
}

/// A LAS 1.2 point format 3 file (GPS time, colors) with 3 extra bytes per point and a
/// VLR; point i at (1000 + i, 2000 − i, 10 + i/10) on a 0.001 grid.
#[cfg(feature = "las")]
pub(crate) fn write_las(path: &Path, n: usize) {
    let mut b = las::Builder::from((1, 2));
    b.point_format = las::point::Format::new(3).unwrap();
    b.point_format.extra_bytes = 3;
    b.transforms = las::Vector {
        x: las::Transform { scale: 0.001, offset: 1000.0 },
        y: las::Transform { scale: 0.001, offset: 2000.0 },
        z: las::Transform { scale: 0.001, offset: 0.0 },
    };
    b.vlrs.push(las::Vlr {
        user_id: "rotbatch-test".into(),
        record_id: 42,
        description: "kept".into(),
        data: vec![1, 2, 3, 4],
    });
    let mut w = las::Writer::from_path(path, b.into_header().unwrap()).unwrap();
    for i in 0..n {
        w.write_point(las::Point {
            x: 1000.0 + i as f64,
            y: 2000.0 - i as f64,
            z: 10.0 + i as f64 / 10.0,
            intensity: (i * 11) as u16,
            return_number: 1 + (i % 2) as u8,
            number_of_returns: 2,
            classification: las::point::Classification::new((i % 10) as u8).unwrap(),
            is_withheld: i % 3 == 0,
            scan_angle: -(i as f32),
            user_data: 9,
            point_source_id: 77,
            gps_time: Some(1.5e5 + i as f64),
            color: Some(las::Color { red: i as u16, green: 300, blue: 65535 }),
            extra_bytes: vec![i as u8, 0xAB, 0xCD],
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
}

#[cfg(feature = "las")]
#[test]
fn las_and_laz_keep_every_field_and_move_the_offsets() {
    let d = dir();
    let a = d.path().join("in.las");
    write_las(&a, 50);
    for ext in ["las", "laz"] {
        let b = d.path().join(format!("out.{ext}"));
        let r =
            transform_file(&a, &b, &tf(), &TransformOptions { chunk_points: 7, ..opts() }).unwrap();
        assert_eq!(r.points, 50);
        assert!(r.warnings.is_empty());
        let mut ra = las::Reader::from_path(&a).unwrap();
        let mut rb = las::Reader::from_path(&b).unwrap();
        let (ha, hb) = (ra.header().clone(), rb.header().clone());
        assert_eq!(ha.version(), hb.version());
        assert_eq!(hb.point_format().to_u8().unwrap(), 3);
        assert_eq!(hb.point_format().extra_bytes, 3);
        assert_eq!(hb.point_format().is_compressed, ext == "laz");
        assert!(hb.vlrs().iter().any(|v| v.user_id == "rotbatch-test" && v.data == [1, 2, 3, 4]));
        assert_eq!(hb.transforms().x.scale, 0.001);
        assert_eq!(hb.number_of_points(), 50);
        let (pa, pb) = (ra.read_all().unwrap(), rb.read_all().unwrap());
        for (i, (p, q)) in pa.points().zip(pb.points()).enumerate() {
            let (p, q) = (p.unwrap(), q.unwrap());
            let want = [10.0 - p.y, 20.0 + p.x, 30.0 + p.z];
            for (k, (w, g)) in want.iter().zip([q.x, q.y, q.z]).enumerate() {
                assert!((w - g).abs() <= 0.0005 + 1e-9, "{ext} point {i} axis {k}: {w} vs {g}");
            }
            let strip = |mut p: las::Point| {
                (p.x, p.y, p.z) = (0.0, 0.0, 0.0);
                p
            };
            assert_eq!(strip(p), strip(q), "{ext} point {i}: every other field carried");
        }
        let bb = hb.bounds();
        assert!(
            (bb.min.x - (10.0 - 2000.0)).abs() < 1e-6 && (bb.max.y - 1069.0).abs() < 1e-6,
            "{bb:?}"
        );
    }
}

#[cfg(feature = "las")]
#[test]
fn las_coordinates_that_do_not_fit_are_errors_not_wraparound() {
    let d = dir();
    let (a, b) = (d.path().join("in.las"), d.path().join("out.las"));
    write_las(&a, 4);
    // ×1e7: a 3-unit range becomes 3e7 units = 3e10 steps of 0.001, beyond 32 bits.
    let mut m = AffineTransform::identity().to_affine_coeffs();
    m[0] = 1e7;
    let t = AffineTransform::try_from_affine(m).unwrap();
    let e = transform_file(&a, &b, &t, &opts()).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::OutOfRange, "{e}");
    assert!(e.to_string().contains("in.las") && e.to_string().contains("32"), "{e}");
    assert!(leftovers(d.path(), &[&a]).is_empty());
}

#[cfg(feature = "las")]
#[test]
fn las_converts_to_text_and_back_with_its_fields() {
    let d = dir();
    let a = d.path().join("in.laz");
    write_las(&a, 20);
    let csv = d.path().join("p.csv");
    let r = transform_file(&a, &csv, &AffineTransform::identity(), &opts()).unwrap();
    assert!(r.warnings.iter().any(|w| w.contains("extra bytes")), "{:?}", r.warnings);
    assert!(r.warnings.iter().any(|w| w.contains("flags")), "{:?}", r.warnings);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(
        text.starts_with(
            "x,y,z,intensity,return_number,number_of_returns,classification,scan_angle,user_data,\
         point_source_id,gps_time,red,green,blue\n1000,2000,10,0,1,2,0,0,9,77,150000,0,300,65535\n"
        ),
        "{text}"
    );
    let back = d.path().join("q.las");
    let r = transform_file(&csv, &back, &AffineTransform::identity(), &opts()).unwrap();
    assert!(r.warnings.iter().any(|w| w.contains("quantized")), "{:?}", r.warnings);
    let mut rb = las::Reader::from_path(&back).unwrap();
    assert_eq!(rb.header().point_format().to_u8().unwrap(), 3);
    let p: Vec<las::Point> = rb.read_all().unwrap().points().map(|p| p.unwrap()).collect();
    assert_eq!(p.len(), 20);
    assert!((p[5].x - 1005.0).abs() < 1e-6 && (p[5].z - 10.5).abs() < 1e-6);
    assert_eq!((p[5].intensity, p[5].gps_time, p[5].color.unwrap().red), (55, Some(150005.0), 5));
}

#[cfg(feature = "las")]
#[test]
fn las_and_laz_truncated_or_flipped_are_errors_never_panics() {
    for ext in ["las", "laz"] {
        let d = dir();
        let src = d.path().join(format!("src.{ext}"));
        write_las(&src, 30);
        let full = std::fs::read(&src).unwrap();
        let (a, b) = (d.path().join(format!("in.{ext}")), d.path().join(format!("out.{ext}")));
        let step = (full.len() / 150).max(1);
        for cut in (0..full.len()).step_by(step) {
            std::fs::write(&a, &full[..cut]).unwrap();
            let e =
                transform_file(&a, &b, &tf(), &opts()).expect_err(&format!("{ext} cut at {cut}"));
            assert!(e.to_string().contains(&format!("in.{ext}")), "{e}");
            assert!(!b.exists());
        }
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..200 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let mut m = full.clone();
            let i = (s % m.len() as u64) as usize;
            m[i] ^= 1 << ((s >> 40) % 8);
            std::fs::write(&a, &m).unwrap();
            let _ = transform_file(&a, &b, &tf(), &TransformOptions { force: true, ..opts() });
            assert!(leftovers(d.path(), &[&src, &a, &b]).is_empty());
        }
    }
}

#[test]
fn ply_absurd_list_length_is_an_error_not_an_allocation() {
    let d = dir();
    let (a, b) = (d.path().join("in.ply"), d.path().join("out.ply"));
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n\
        property float y\nproperty float z\nproperty list uint double junk\nend_header\n"
        .to_vec();
    bytes.extend([0u8; 12]);
    bytes.extend(u32::MAX.to_le_bytes());
    bytes.extend([0u8; 16]);
    std::fs::write(&a, &bytes).unwrap();
    let e = transform_file(&a, &b, &tf(), &opts()).unwrap_err();
    assert!(
        e.to_string().contains("file ends inside record 0") && e.to_string().contains("junk"),
        "{e}"
    );
}

#[test]
fn float_values_print_short_when_converted_to_text() {
    let d = dir();
    let (a, b) = (d.path().join("in.ply"), d.path().join("out.csv"));
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n\
        property float y\nproperty float z\nproperty float quality\nproperty double t\nend_header\n"
        .to_vec();
    for v in [0.1f32, 0.2, 0.3, 0.7] {
        bytes.extend(v.to_le_bytes());
    }
    bytes.extend(0.1f64.to_le_bytes());
    std::fs::write(&a, &bytes).unwrap();
    transform_file(&a, &b, &AffineTransform::identity(), &opts()).unwrap();
    assert_eq!(std::fs::read_to_string(&b).unwrap(), "x,y,z,quality,t\n0.1,0.2,0.3,0.7,0.1\n");
}

#[cfg(feature = "las")]
#[test]
fn stale_las_header_bounds_are_measured_instead() {
    let d = dir();
    let (a, b) = (d.path().join("in.las"), d.path().join("out.las"));
    write_las(&a, 10);
    // Header bounds (max x, min x, max y, min y, max z, min z at byte 179) far from the data.
    let mut bytes = std::fs::read(&a).unwrap();
    for k in 0..6 {
        bytes[179 + 8 * k..187 + 8 * k].copy_from_slice(&(-5.0e7f64).to_le_bytes());
    }
    std::fs::write(&a, &bytes).unwrap();
    let r = transform_file(&a, &b, &tf(), &opts()).unwrap();
    assert!(r.warnings.iter().any(|w| w.contains("header bounds")), "{:?}", r.warnings);
    let pb = las::Reader::from_path(&b).unwrap().read_all().unwrap();
    let p: Vec<las::Point> = pb.points().map(|p| p.unwrap()).collect();
    assert!(
        (p[3].x - (10.0 - 1997.0)).abs() < 1e-6 && (p[3].y - 1023.0).abs() < 1e-6,
        "{:?}",
        p[3]
    );
}

/// Records of the parallel LAS pass that do not fit the offsets from the header's (stale)
/// bounds: the error (and so the warning) names the first such record in file order
/// whatever part or thread meets one first, and the points are measured and written.
#[cfg(feature = "las")]
#[test]
fn stale_las_bounds_name_the_first_record_outside_them_on_every_thread_count() {
    let d = dir();
    let (a, b) = (d.path().join("in.las"), d.path().join("out.las"));
    let mut h = las::Builder::from((1, 2));
    h.point_format = las::point::Format::new(0).unwrap();
    h.transforms = las::Vector {
        x: las::Transform { scale: 0.001, offset: 1.5e6 },
        y: las::Transform { scale: 0.001, offset: 0.0 },
        z: las::Transform { scale: 0.001, offset: 0.0 },
    };
    let far = [23usize, 61, 62, 140];
    let mut w = las::Writer::from_path(&a, h.into_header().unwrap()).unwrap();
    for i in 0..200 {
        let x = if far.contains(&i) { 3.0e6 } else { i as f64 };
        w.write_point(las::Point { x, y: 1.0, z: 2.0, ..Default::default() }).unwrap();
    }
    w.close().unwrap();
    // Header bounds (max x, min x at byte 179) of the near points only.
    let mut bytes = std::fs::read(&a).unwrap();
    bytes[179..187].copy_from_slice(&199.0f64.to_le_bytes());
    bytes[187..195].copy_from_slice(&0.0f64.to_le_bytes());
    std::fs::write(&a, &bytes).unwrap();
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let o = TransformOptions { chunk_points: 3, force: true, ..opts() };
        let r = pool.install(|| transform_file(&a, &b, &tf(), &o)).unwrap();
        let w = r.warnings.iter().find(|w| w.contains("header bounds")).expect("a warning");
        assert!(w.contains("point 23:"), "{threads} threads: {w}");
        let p: Vec<las::Point> = las::Reader::from_path(&b)
            .unwrap()
            .read_all()
            .unwrap()
            .points()
            .map(|p| p.unwrap())
            .collect();
        assert_eq!(p.len(), 200);
        // ROT_Z90_T: (x, y, z) → (10 − y, 20 + x, 30 + z).
        for (i, q) in p.iter().enumerate() {
            let x = if far.contains(&i) { 3.0e6 } else { i as f64 };
            assert!((q.x - 9.0).abs() < 1e-6 && (q.y - (20.0 + x)).abs() < 1e-6, "{i}: {q:?}");
        }
    }
}

#[test]
fn csv_with_semicolons_is_read_too() {
    let d = dir();
    let (a, b) = (d.path().join("in.csv"), d.path().join("out.csv"));
    std::fs::write(&a, "x;y;z;note\n1;2;3;\"a;b\"\n").unwrap();
    transform_file(&a, &b, &tf(), &opts()).unwrap();
    assert_eq!(std::fs::read_to_string(&b).unwrap(), "x;y;z;note\n8;21;33;\"a;b\"\n");
}

#[test]
fn empty_clouds_are_fine_and_text_byte_flips_never_panic() {
    let d = dir();
    let empties: [(&str, &[u8]); 3] = [
        ("e.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n"),
        ("e.xyz", b"# nothing here\n"),
        ("e.csv", b"x,y,z\n"),
    ];
    for (name, bytes) in empties {
        let a = d.path().join(name);
        std::fs::write(&a, bytes).unwrap();
        let b = d.path().join(format!("out-{name}"));
        assert_eq!(transform_file(&a, &b, &tf(), &opts()).unwrap().points, 0, "{name}");
        assert_eq!(std::fs::read(&b).unwrap(), bytes, "{name}");
        let info = read_info(&a).unwrap();
        assert_eq!((info.points, info.bounds, info.centroid), (0, None, None));
    }
    let mut s = 0x1234_5678_9abc_def1u64;
    for (name, src) in [
        ("f.xyz", &b"# c\n1 2 3 x\n4 5 6 y\n"[..]),
        ("f.csv", &b"x,y,z,n\n1,2,3,\"q\"\n4,5,6,r\n"[..]),
    ] {
        let (a, b) = (d.path().join(name), d.path().join(format!("o-{name}")));
        for _ in 0..300 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let mut m = src.to_vec();
            let i = (s % m.len() as u64) as usize;
            m[i] ^= 1 << ((s >> 40) % 8);
            std::fs::write(&a, &m).unwrap();
            if let Err(e) =
                transform_file(&a, &b, &tf(), &TransformOptions { force: true, ..opts() })
            {
                assert!(matches!(e.kind(), ErrorKind::Parse | ErrorKind::NonFinite), "{name}: {e}");
                assert!(e.to_string().contains("line "), "{name}: {e}");
            }
        }
    }
}

#[test]
fn a_cloud_with_part_of_a_normal_is_refused_as_ply_and_nothing_is_left() {
    use rotbatch::io::{Cloud, CloudColumn, ColumnValues, ValueType, read_cloud, write_cloud};
    let d = dir();
    let output = d.path().join("out.ply");
    let col = |name: &str, v: f64| CloudColumn {
        name: name.into(),
        values: ColumnValues::Numbers { ty: ValueType::F64, values: vec![v] },
    };
    let mut cloud = Cloud {
        x: vec![1.0],
        y: vec![2.0],
        z: vec![3.0],
        coord_type: ValueType::F64,
        columns: vec![col("nx", 1.0), col("label", 7.0)],
    };
    // A PLY with nx alone would not read back (the reader takes a normal only whole).
    let e = write_cloud(&output, &cloud, false).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Unsupported);
    assert!(e.to_string().contains("have nx but not all of nx, ny, nz"), "{e}");
    assert!(leftovers(d.path(), &[]).is_empty());
    cloud.columns.insert(1, col("ny", 0.0));
    cloud.columns.insert(2, col("nz", 0.0));
    write_cloud(&output, &cloud, false).unwrap();
    let back = read_cloud(&output).unwrap();
    assert_eq!((back.x, back.columns.len()), (vec![1.0], 4));
}
