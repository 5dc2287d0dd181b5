//! Integration tests: cli — the `rotbatch` binary end to end.

use crate::io_formats::{Enc, dir, leftovers, ply_bytes};
use nalgebra::{Matrix3, Quaternion, Rotation3, Unit, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};
use std::process::Output;

#[cfg(feature = "las")]
mod deskew;
mod real_data;
#[cfg(unix)]
mod signals;
mod threads;

pub(crate) fn run(args: &[&str]) -> Output {
    assert_cmd::Command::new(env!("CARGO_BIN_EXE_rotbatch")).args(args).output().unwrap()
}

pub(crate) fn ok(args: &[&str]) -> Output {
    let o = run(args);
    assert!(o.status.success(), "{args:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    o
}

fn code(o: &Output) -> i32 {
    o.status.code().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub(crate) fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

const PTS: [[f64; 3]; 4] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.3, -0.7, 2.5], [-12.0, 4.0, 1e-3]];

fn write_xyz(p: &Path) {
    let t: String = PTS.iter().map(|q| format!("{} {} {}\n", q[0], q[1], q[2])).collect();
    std::fs::write(p, t).unwrap();
}

fn read_xyz(p: &Path) -> Vec<[f64; 3]> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().take(3).map(|t| t.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// Runs `rotate in.xyz out.xyz ARGS` and returns the points.
fn rotate_xyz(args: &[&str]) -> Vec<[f64; 3]> {
    let d = dir();
    let (a, b) = (d.path().join("in.xyz"), d.path().join("out.xyz"));
    write_xyz(&a);
    let mut all = vec!["rotate", s(&a), s(&b)];
    all.extend_from_slice(args);
    ok(&all);
    read_xyz(&b)
}

fn assert_maps(got: &[[f64; 3]], f: impl Fn(Vector3<f64>) -> Vector3<f64>, tol: f64, what: &str) {
    assert_eq!(got.len(), PTS.len());
    for (g, p) in got.iter().zip(PTS) {
        let w = f(Vector3::from(p));
        for k in 0..3 {
            assert!((g[k] - w[k]).abs() <= tol, "{what}: {p:?} → {g:?}, expected {w:?}");
        }
    }
}

fn axis(c: char) -> Unit<Vector3<f64>> {
    match c.to_ascii_lowercase() {
        'x' => Vector3::x_axis(),
        'y' => Vector3::y_axis(),
        _ => Vector3::z_axis(),
    }
}

#[test]
fn euler_all_24_conventions_match_an_independent_reference() {
    let (a, b, c) = (10.0f64, -20.0f64, 135.0f64);
    let arg = format!("{a},{b},{c}");
    for seq in ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ"]
    {
        for seq in [seq.to_string(), seq.to_lowercase()] {
            let l: Vec<char> = seq.chars().collect();
            let r = |k: usize, ang: f64| Rotation3::from_axis_angle(&axis(l[k]), ang.to_radians());
            let m = if l[0].is_ascii_uppercase() {
                r(0, a) * r(1, b) * r(2, c)
            } else {
                r(2, c) * r(1, b) * r(0, a)
            };
            let got = rotate_xyz(&["--euler", &format!("{seq}:{arg}")]);
            assert_maps(&got, |p| m * p, 1e-12, &seq);
            // And the library's own rotation type agrees.
            let lib =
                rotbatch::DRotation::from_euler_degrees(seq.parse().unwrap(), [a, b, c]).unwrap();
            let lm = lib.to_matrix_coeffs();
            let lib_apply = |p: Vector3<f64>| {
                Vector3::new(
                    lm[0] * p.x + lm[1] * p.y + lm[2] * p.z,
                    lm[3] * p.x + lm[4] * p.y + lm[5] * p.z,
                    lm[6] * p.x + lm[7] * p.y + lm[8] * p.z,
                )
            };
            assert_maps(&got, lib_apply, 1e-12, &format!("{seq} vs library"));
        }
    }
    // nalgebra's roll-pitch-yaw is Rz(yaw)·Ry(pitch)·Rx(roll): intrinsic ZYX with the angles
    // reversed, extrinsic xyz with them in order.
    let rpy = Rotation3::from_euler_angles(a.to_radians(), b.to_radians(), c.to_radians());
    assert_maps(&rotate_xyz(&["--euler", &format!("ZYX:{c},{b},{a}")]), |p| rpy * p, 1e-12, "ZYX");
    assert_maps(&rotate_xyz(&["--euler", &format!("xyz:{a},{b},{c}")]), |p| rpy * p, 1e-12, "xyz");
    // Radians.
    let got = rotate_xyz(&["--euler", "ZYX:1.5707963267948966,0,0", "--radians"]);
    assert_maps(&got, |p| Vector3::new(-p.y, p.x, p.z), 1e-13, "radians");
}

#[test]
fn quaternions_in_both_orders_and_normalization() {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(0.9, 0.1, -0.3, 0.2));
    let a = rotate_xyz(&["--quat", "0.9,0.1,-0.3,0.2"]);
    assert_maps(&a, |p| q * p, 1e-12, "--quat");
    let b = rotate_xyz(&["--quat-xyzw", "0.1,-0.3,0.2,0.9"]);
    assert_eq!(a, b, "scalar-last order gives the same rotation");
    let d = dir();
    let (i, o) = (d.path().join("i.xyz"), d.path().join("o.xyz"));
    write_xyz(&i);
    let out = ok(&["rotate", s(&i), s(&o), "--quat", "2,0,0,0"]);
    assert!(stderr(&out).contains("normalized"), "{}", stderr(&out));
    assert_eq!(read_xyz(&o), PTS.to_vec());
    for bad in ["0,0,0,0", "1,2,3", "1,nan,0,0", "1,inf,0,0"] {
        let out = run(&["rotate", s(&i), s(&d.path().join("z.xyz")), "--quat", bad]);
        assert_eq!(code(&out), 2, "{bad}: {}", stderr(&out));
    }
}

#[test]
fn axis_angle_and_matrices() {
    let r = Rotation3::from_axis_angle(
        &Unit::new_normalize(Vector3::new(1.0, 2.0, -2.0)),
        40f64.to_radians(),
    );
    assert_maps(&rotate_xyz(&["--axis-angle", "1,2,-2,40"]), |p| r * p, 1e-12, "axis-angle");
    let rad = rotate_xyz(&["--axis-angle", "1,2,-2,0.6981317007977318", "--radians"]);
    assert_maps(&rad, |p| r * p, 1e-12, "axis-angle radians");
    // 9 numbers, comma separated; 16 numbers, whitespace separated with a translation.
    let m = r.matrix();
    let nine: Vec<String> =
        (0..3).flat_map(|i| (0..3).map(move |j| m[(i, j)].to_string())).collect();
    assert_maps(&rotate_xyz(&["--matrix", &nine.join(",")]), |p| r * p, 1e-12, "3×3");
    let mut sixteen = Vec::new();
    for i in 0..3 {
        sixteen.extend((0..3).map(|j| m[(i, j)].to_string()));
        sixteen.push(["5", "-6", "7"][i].to_string());
    }
    sixteen.extend(["0", "0", "0", "1"].map(String::from));
    let t = Vector3::new(5.0, -6.0, 7.0);
    assert_maps(&rotate_xyz(&["--matrix", &sixteen.join(" ")]), |p| r * p + t, 1e-12, "4×4");
    // Not a rotation: refused unless --allow-affine.
    let shear = "1 0.5 0 0 0 1 0 0 0 0 1 0 0 0 0 1";
    let d = dir();
    let (i, o) = (d.path().join("i.xyz"), d.path().join("o.xyz"));
    write_xyz(&i);
    let out = run(&["rotate", s(&i), s(&o), "--matrix", shear]);
    assert_eq!(code(&out), 2);
    assert!(stderr(&out).contains("not a rotation") && stderr(&out).contains("--allow-affine"));
    let sh = Matrix3::new(1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    assert_maps(&rotate_xyz(&["--matrix", shear, "--allow-affine"]), |p| sh * p, 1e-12, "affine");
    for bad in ["1 0 0 0 0 1 0 0 0 0 1 0 0 0 1 1", "1 2 3", "1 0 0 0 1 0 0 0 -1"] {
        let out = run(&["rotate", s(&i), s(&o), "--matrix", bad]);
        assert_eq!(code(&out), 2, "{bad}: {}", stderr(&out));
    }
}

#[test]
fn center_scale_translate_inverse_and_print_matrix_compose_as_documented() {
    let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 30f64.to_radians());
    let c = Vector3::new(1.0, -2.0, 3.0);
    let t = Vector3::new(-1.0, 2.0, -3.0);
    let f = |p: Vector3<f64>| (q * (p - c)) * 2.5 + c + t;
    let args = [
        "--axis-angle",
        "0,0,1,30",
        "--center",
        "1,-2,3",
        "--scale",
        "2.5",
        "--translate",
        "-1,2,-3",
    ];
    assert_maps(&rotate_xyz(&args), f, 1e-12, "composed");
    // Centroid: the mean of PTS.
    let m = PTS.iter().fold(Vector3::zeros(), |s, p| s + Vector3::from(*p)) / PTS.len() as f64;
    let got = rotate_xyz(&["--quat", "0,0,0,1", "--center", "centroid"]);
    // 180° about z through the centroid.
    assert_maps(
        &got,
        |p| Vector3::new(m.x - (p.x - m.x), m.y - (p.y - m.y), p.z),
        1e-12,
        "centroid",
    );
    // Inverse undoes the whole transform; print-matrix prints something other tools accept.
    let d = dir();
    let (i, o, back) = (d.path().join("i.xyz"), d.path().join("o.xyz"), d.path().join("b.xyz"));
    write_xyz(&i);
    let mut fwd = vec!["rotate", s(&i), s(&o), "--print-matrix"];
    fwd.extend_from_slice(&args);
    let out = ok(&fwd);
    let printed = String::from_utf8(out.stdout).unwrap();
    let nums: Vec<f64> = printed.split_whitespace().map(|v| v.parse().unwrap()).collect();
    assert_eq!(nums.len(), 16);
    assert_eq!(&nums[12..], &[0.0, 0.0, 0.0, 1.0]);
    let mut inv = vec!["rotate", s(&o), s(&back), "--inverse"];
    inv.extend_from_slice(&args);
    ok(&inv);
    for (g, p) in read_xyz(&back).iter().zip(PTS) {
        for k in 0..3 {
            assert!((g[k] - p[k]).abs() < 1e-12, "inverse: {g:?} vs {p:?}");
        }
    }
    let via = rotate_xyz(&["--matrix", printed.trim(), "--allow-affine"]);
    assert_maps(&via, f, 1e-12, "printed matrix");
}

#[test]
fn usage_errors_exit_2_and_bad_input_exits_1() {
    let d = dir();
    let (i, o) = (d.path().join("i.xyz"), d.path().join("o.xyz"));
    write_xyz(&i);
    let usage: &[&[&str]] = &[
        &[],
        &["--euler", "ZYX:1,2,3", "--quat", "1,0,0,0"],
        &["--euler", "ZYQ:1,2,3"],
        &["--euler", "ZZX:1,2,3"],
        &["--euler", "ZyX:1,2,3"],
        &["--euler", "ZYX:1,2"],
        &["--quat", "1,0,0,0", "--threads", "0"],
        &["--quat", "1,0,0,0", "--translate", "1,2"],
        &["--quat", "1,0,0,0", "--scale", "0"],
        &["--quat", "1,0,0,0", "--scale", "-1"],
        &["--quat", "1,0,0,0", "--center", "middle"],
        &["--axis-angle", "0,0,0,10"],
    ];
    for extra in usage {
        let mut a = vec!["rotate", s(&i), s(&o)];
        a.extend_from_slice(extra);
        let out = run(&a);
        assert_eq!(code(&out), 2, "{extra:?}: {}", stderr(&out));
        assert!(!o.exists());
    }
    assert_eq!(code(&run(&["frobnicate"])), 2);
    // Negative numbers as option values, and a thread count.
    ok(&[
        "rotate",
        s(&i),
        s(&o),
        "--quat",
        "-1,0,0,0",
        "--translate",
        "-1,-2,-3",
        "--threads",
        "2",
    ]);
    assert_maps(&read_xyz(&o), |p| p - Vector3::new(1.0, 2.0, 3.0), 0.0, "negative values");
    // Bad input: exit 1, the file named.
    let missing = d.path().join("nope.ply");
    let out = run(&["rotate", s(&missing), s(&d.path().join("x.ply")), "--quat", "1,0,0,0"]);
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("nope.ply"), "{}", stderr(&out));
    let out = run(&["rotate", s(&i), s(&d.path().join("x.e57")), "--quat", "1,0,0,0"]);
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("unknown file extension"));
}

/// One malformed file per class of bad input, with what the message must contain.
#[test]
fn every_class_of_bad_input_names_file_and_place_and_writes_nothing() {
    let d = dir();
    let full = ply_bytes(Enc::Le, 4);
    let hlen = full.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("header.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nbogus\n".to_vec(), "line 5"),
        ("types.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n".to_vec(), "unknown property type"),
        ("counts.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n".to_vec(), "file ends before record 1"),
        ("truncated.ply", full[..hlen + 30].to_vec(), "byte"),
        ("text.xyz", b"1 2 3\n4 5 6\n7 8 nine\n".to_vec(), "line 3"),
        ("short.xyz", b"1 2 3\n4 5\n".to_vec(), "line 2"),
        ("cols.csv", b"x,y,z\n1,2,3\n1,2,3,4\n".to_vec(), "line 3"),
        ("noxyz.csv", b"a,b\n1,2\n".to_vec(), "no `x` column"),
        ("garbage.las", b"LASF but not really a las file at all".to_vec(), "garbage.las"),
    ];
    for (name, bytes, want) in cases {
        let i = d.path().join(name);
        std::fs::write(&i, &bytes).unwrap();
        let ext = Path::new(name).extension().unwrap().to_str().unwrap();
        let o = d.path().join(format!("out.{ext}"));
        std::fs::write(&o, b"previous").unwrap();
        let out = run(&["rotate", s(&i), s(&o), "--quat", "1,0,0,0", "--force"]);
        assert_eq!(code(&out), 1, "{name}: {}", stderr(&out));
        let e = stderr(&out);
        assert!(e.contains(name) && e.contains(want), "{name}: {e}");
        assert!(!e.contains("panicked"), "{name}: {e}");
        assert_eq!(std::fs::read(&o).unwrap(), b"previous", "{name}: output untouched");
        let _ = std::fs::remove_file(&i);
        std::fs::remove_file(&o).unwrap();
        assert!(leftovers(d.path(), &[]).is_empty(), "{name}: no temporary file left");
    }
}

#[test]
fn existing_output_and_same_file_are_refused() {
    let d = dir();
    let (i, o) = (d.path().join("i.xyz"), d.path().join("o.xyz"));
    write_xyz(&i);
    std::fs::write(&o, "keep").unwrap();
    let out = run(&["rotate", s(&i), s(&o), "--quat", "1,0,0,0"]);
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("--force"));
    assert_eq!(std::fs::read_to_string(&o).unwrap(), "keep");
    let out = run(&["rotate", s(&i), s(&i), "--quat", "1,0,0,0", "--force"]);
    assert_eq!(code(&out), 1);
    assert!(stderr(&out).contains("output is the input"));
    ok(&["rotate", s(&i), s(&o), "--quat", "1,0,0,0", "--force"]);
    assert_eq!(read_xyz(&o), PTS.to_vec());
}

/// Rotates `input` to `mid` and back with --inverse to `back`.
fn there_and_back(input: &Path, mid: &Path, back: &Path) {
    let rot = ["--euler", "zyx:33,-61,140", "--translate", "100,-200,5"];
    let mut a = vec!["rotate", s(input), s(mid)];
    a.extend_from_slice(&rot);
    ok(&a);
    let mut b = vec!["rotate", s(mid), s(back), "--inverse"];
    b.extend_from_slice(&rot);
    ok(&b);
}

#[test]
fn round_trips_through_every_format_preserve_every_property() {
    let d = dir();
    // PLY in each encoding: everything but the coordinates is byte-identical, and the
    // coordinates come back to f32 rounding.
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        let (i, m, b) = (d.path().join("i.ply"), d.path().join("m.ply"), d.path().join("b.ply"));
        std::fs::write(&i, ply_bytes(enc, 40)).unwrap();
        there_and_back(&i, &m, &b);
        let ia = rotbatch::io::read_info(&i).unwrap();
        let ib = rotbatch::io::read_info(&b).unwrap();
        assert_eq!(ia.properties, ib.properties);
        assert_eq!(ia.points, ib.points);
        let (x, y) = (ia.bounds.unwrap(), ib.bounds.unwrap());
        for k in 0..3 {
            assert!((x.0[k] - y.0[k]).abs() < 1e-3 && (x.1[k] - y.1[k]).abs() < 1e-3, "{enc:?}");
        }
        let (sa, sb) = (std::fs::read(&i).unwrap(), std::fs::read(&b).unwrap());
        if enc != Enc::Ascii {
            // Faces are at the end, after all vertices.
            assert_eq!(sa[sa.len() - 34..], sb[sb.len() - 34..], "{enc:?} faces");
        }
        for f in [&i, &m, &b] {
            std::fs::remove_file(f).unwrap();
        }
    }
    // Text: extra columns and comments verbatim.
    let (i, m, b) = (d.path().join("i.xyz"), d.path().join("m.xyz"), d.path().join("b.xyz"));
    std::fs::write(&i, "# scan 1\n1 2 3 200 100 50\n-4 5.5 6 0 0 0\n").unwrap();
    there_and_back(&i, &m, &b);
    let back = std::fs::read_to_string(&b).unwrap();
    let lines: Vec<&str> = back.lines().collect();
    assert_eq!(lines[0], "# scan 1");
    assert!(lines[1].ends_with(" 200 100 50") && lines[2].ends_with(" 0 0 0"), "{back}");
    assert_maps_text(&b, &[[1.0, 2.0, 3.0], [-4.0, 5.5, 6.0]]);
    let (i, m, b) = (d.path().join("i.csv"), d.path().join("m.csv"), d.path().join("b.csv"));
    std::fs::write(&i, "label,X,Y,Z\n\"a,1\",1,2,3\nb,-4,5.5,6\n").unwrap();
    there_and_back(&i, &m, &b);
    let back = std::fs::read_to_string(&b).unwrap();
    assert!(back.starts_with("label,X,Y,Z\n\"a,1\",") && back.contains("\nb,"), "{back}");
    // LAS and LAZ: every field but x y z identical; x y z back within the grid step.
    #[cfg(feature = "las")]
    for ext in ["las", "laz"] {
        let (i, m, b) = (
            d.path().join(format!("i.{ext}")),
            d.path().join(format!("m.{ext}")),
            d.path().join(format!("b.{ext}")),
        );
        crate::io_formats::write_las(&i, 25);
        there_and_back(&i, &m, &b);
        let pa = las::Reader::from_path(&i).unwrap().read_all().unwrap();
        let pb = las::Reader::from_path(&b).unwrap().read_all().unwrap();
        for (p, q) in pa.points().zip(pb.points()) {
            let (mut p, mut q) = (p.unwrap(), q.unwrap());
            for (u, v) in [(p.x, q.x), (p.y, q.y), (p.z, q.z)] {
                assert!((u - v).abs() <= 0.0015, "{ext}: {u} vs {v}");
            }
            (p.x, p.y, p.z, q.x, q.y, q.z) = (0., 0., 0., 0., 0., 0.);
            assert_eq!(p, q, "{ext}");
        }
    }
}

fn assert_maps_text(p: &Path, want: &[[f64; 3]]) {
    let got = read_xyz(p);
    for (g, w) in got.iter().zip(want) {
        for k in 0..3 {
            assert!((g[k] - w[k]).abs() < 1e-12, "{g:?} vs {w:?}");
        }
    }
}

#[test]
fn conversions_print_what_was_dropped() {
    let d = dir();
    let i = d.path().join("i.ply");
    std::fs::write(&i, ply_bytes(Enc::Ascii, 10)).unwrap();
    let o = d.path().join("o.xyz");
    let out = ok(&["rotate", s(&i), s(&o), "--quat", "1,0,0,0"]);
    let e = stderr(&out);
    assert!(e.contains("warning: dropped element `face`") && e.contains("`tags`"), "{e}");
    let text = std::fs::read_to_string(&o).unwrap();
    assert!(text.starts_with("# x y z nx ny nz red green\n0 0 0 1 0 0 0 0\n"), "{text}");
    #[cfg(feature = "las")]
    {
        let l = d.path().join("o.laz");
        let out = ok(&["rotate", s(&i), s(&l), "--quat", "1,0,0,0"]);
        let e = stderr(&out);
        assert!(e.contains("dropped `nx`") && e.contains("quantized"), "{e}");
        let info = ok(&["info", s(&l)]);
        let t = String::from_utf8(info.stdout).unwrap();
        assert!(t.contains("LAZ 1.2") && t.contains("points:     10"), "{t}");
    }
}

#[test]
fn info_prints_format_count_properties_bounds_and_centroid() {
    let d = dir();
    let i = d.path().join("i.ply");
    std::fs::write(&i, ply_bytes(Enc::Le, 5)).unwrap();
    let out = ok(&["info", s(&i)]);
    // Compare with runs of spaces squeezed: column widths are presentation.
    let t: String = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" ") + "\n")
        .collect();
    for want in [
        "format: PLY binary_little_endian 1.0",
        "points: 5",
        "x float",
        "tags list uchar short",
        "face.vertex_indices list uchar int",
        "min 0 0 -1",
        "max 1 2 -0",
        "centroid: 0.5 1 -0.5",
    ] {
        assert!(t.contains(want), "missing {want:?} in\n{t}");
    }
    let out = run(&["info", s(&d.path().join("none.ply"))]);
    assert_eq!(code(&out), 1);
}

/// Where the fetch script caches third-party point clouds.
pub(crate) fn testdata() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(".cache/testdata");
    p.is_dir().then_some(p)
}

#[test]
fn thread_count_does_not_change_a_single_bit() {
    let d = dir();
    let i = d.path().join("i.ply");
    std::fs::write(&i, ply_bytes(Enc::Be, 200_000)).unwrap();
    let mut outs = Vec::new();
    for n in ["1", "2", "3"] {
        let o = d.path().join(format!("o{n}.ply"));
        ok(&[
            "rotate",
            s(&i),
            s(&o),
            "--axis-angle",
            "1,1,0,33",
            "--translate",
            "-5,0,5",
            "--threads",
            n,
        ]);
        outs.push(std::fs::read(&o).unwrap());
    }
    assert!(outs.windows(2).all(|w| w[0] == w[1]));
}

#[cfg(feature = "las")]
#[test]
fn corrupt_laz_is_a_clean_error_without_a_crash_message() {
    let d = dir();
    let src = d.path().join("src.laz");
    crate::io_formats::write_las(&src, 300);
    let full = std::fs::read(&src).unwrap();
    let (i, o) = (d.path().join("i.laz"), d.path().join("o.laz"));
    let mut seed = 0x0bad_5eed_u64;
    let mut errors = 0;
    for _ in 0..40 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let mut m = full.clone();
        // Corrupt the compressed points, past the header and VLRs.
        let at = full.len() / 2 + (seed % (full.len() as u64 / 2)) as usize;
        m[at] ^= 0xff;
        std::fs::write(&i, &m).unwrap();
        let out = run(&["rotate", s(&i), s(&o), "--quat", "1,0,0,0", "--force"]);
        let e = stderr(&out);
        assert!(matches!(code(&out), 0 | 1), "{e}");
        assert!(!e.contains("panicked"), "{e}");
        errors += usize::from(code(&out) == 1);
        if e.contains("corrupt compressed") {
            println!("decoder assertion caught: {e}");
        }
    }
    assert!(errors > 0, "some corruptions must be detected");
}
