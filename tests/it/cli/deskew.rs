//! `rotbatch deskew`: every point moved by the trajectory's pose at its own time, checked
//! against a reference written here (its own slerp and quaternion rotation, in f64), and
//! every class of bad input refused with nothing written.

use super::{ok, run, s, stderr, testdata};
use crate::io_formats::{dir, leftovers};
use std::path::{Path, PathBuf};

type Q = [f64; 4]; // w, x, y, z

/// A pose: time, position, orientation.
#[derive(Clone, Copy)]
struct Pose {
    t: f64,
    p: [f64; 3],
    q: Q,
}

fn axis_angle(axis: [f64; 3], deg: f64) -> Q {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let h = deg.to_radians() / 2.0;
    [h.cos(), h.sin() * axis[0] / n, h.sin() * axis[1] / n, h.sin() * axis[2] / n]
}

fn mul(a: Q, b: Q) -> Q {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// q·v·q̄, written out as the Hamilton product (not the crate's formula).
fn rotate(q: Q, v: [f64; 3]) -> [f64; 3] {
    let r = mul(mul(q, [0.0, v[0], v[1], v[2]]), [q[0], -q[1], -q[2], -q[3]]);
    [r[1], r[2], r[3]]
}

/// Slerp along the shorter arc, from the textbook formula.
fn slerp(a: Q, b: Q, u: f64) -> Q {
    let mut d: f64 = (0..4).map(|i| a[i] * b[i]).sum();
    let mut b = b;
    if d < 0.0 {
        d = -d;
        b = b.map(|c| -c);
    }
    if d > 0.999_999_999 {
        let q: Vec<f64> = (0..4).map(|i| a[i] + u * (b[i] - a[i])).collect();
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        return [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
    }
    let th = d.acos();
    let (sa, sb) = (((1.0 - u) * th).sin() / th.sin(), (u * th).sin() / th.sin());
    [0, 1, 2, 3].map(|i| sa * a[i] + sb * b[i])
}

/// The reference: sensor → world at time `t` (or back).
fn reference(poses: &[Pose], t: f64, p: [f64; 3], inverse: bool) -> [f64; 3] {
    let k = poses.iter().rposition(|q| q.t <= t).unwrap().min(poses.len() - 2);
    let (a, b) = (poses[k], poses[k + 1]);
    assert!(a.t <= t && t <= b.t, "the test trajectory covers {t}");
    let u = (t - a.t) / (b.t - a.t);
    let q = slerp(a.q, b.q, u);
    let tr = [0, 1, 2].map(|i| a.p[i] + u * (b.p[i] - a.p[i]));
    if inverse {
        let d = [p[0] - tr[0], p[1] - tr[1], p[2] - tr[2]];
        rotate([q[0], -q[1], -q[2], -q[3]], d)
    } else {
        let r = rotate(q, p);
        [r[0] + tr[0], r[1] + tr[1], r[2] + tr[2]]
    }
}

/// Writes the poses as CSV with the columns `time,qx,qy,qz,qw,x,y,z` (the scalar last, the
/// position after the quaternion): the header's order, not a fixed one, must be used.
fn write_traj(path: &Path, poses: &[Pose]) {
    let mut t = String::from("# poses, scalar-last quaternions\ntime,qx,qy,qz,qw,x,y,z\n");
    for p in poses {
        t += &format!(
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}\n",
            p.t, p.q[1], p.q[2], p.q[3], p.q[0], p.p[0], p.p[1], p.p[2]
        );
    }
    std::fs::write(path, t).unwrap();
}

/// Poses over `[t0, t1]`: turns about z, x and y, positions moving; the last quaternion
/// written negated (the same rotation), so the slerp must take the shorter arc.
fn poses(t0: f64, t1: f64) -> Vec<Pose> {
    let at = |f: f64| t0 + f * (t1 - t0);
    vec![
        Pose { t: at(0.0), p: [0.0, 0.0, 0.0], q: [1.0, 0.0, 0.0, 0.0] },
        Pose { t: at(0.3), p: [12.5, -4.0, 1.5], q: axis_angle([0.0, 0.0, 1.0], 30.0) },
        Pose { t: at(0.7), p: [30.0, 8.0, -2.0], q: axis_angle([1.0, 0.0, 0.0], -20.0) },
        Pose { t: at(1.0), p: [41.0, 15.0, 3.0], q: axis_angle([0.3, 1.0, 0.0], 25.0).map(|c| -c) },
    ]
}

fn laspy(name: &str) -> Option<PathBuf> {
    let f = testdata().map(|d| d.join("laspy").join(name)).filter(|f| f.is_file());
    if f.is_none() {
        println!("SKIPPED: no .cache/testdata/laspy/{name}; run scripts/fetch-test-data.sh");
    }
    f
}

fn simple_las() -> Option<PathBuf> {
    laspy("simple.las")
}

fn read_las(p: &Path) -> Vec<las::Point> {
    las::Reader::from_path(p).unwrap().read_all().unwrap().points().map(|p| p.unwrap()).collect()
}

/// The gps_time range of the points.
fn time_range(pts: &[las::Point]) -> (f64, f64) {
    let t = pts.iter().map(|p| p.gps_time.unwrap());
    (t.clone().fold(f64::INFINITY, f64::min), t.fold(f64::NEG_INFINITY, f64::max))
}

/// The point records (after the header and VLRs) with X Y Z blanked: what must not change.
fn records_without_xyz(p: &Path) -> Vec<Vec<u8>> {
    let b = std::fs::read(p).unwrap();
    let at = u32::from_le_bytes(b[96..100].try_into().unwrap()) as usize;
    let rl = u16::from_le_bytes(b[105..107].try_into().unwrap()) as usize;
    let mut n = u32::from_le_bytes(b[107..111].try_into().unwrap()) as usize;
    if n == 0 && b[25] >= 4 {
        // LAS 1.4 files may leave the legacy count 0 and give the 64-bit one.
        n = u64::from_le_bytes(b[247..255].try_into().unwrap()) as usize;
    }
    b[at..at + n * rl]
        .chunks_exact(rl)
        .map(|r| {
            let mut r = r.to_vec();
            r[..12].fill(0);
            r
        })
        .collect()
}

#[test]
fn las_deskew_matches_an_f64_reference_keeps_every_field_and_inverse_undoes_it() {
    // gps_time at byte 20 (formats 3 and 4, one with extra bytes). laspy's LAS 1.4 files
    // have zero times (simple1_4.las) or a scale of about 1e-6 that these turns take past 32
    // bits (test1_4.las), so simple.las's points are written as LAS 1.4 formats 6 and 8 here
    // for byte 22.
    let mut checked = 0;
    for name in ["simple.las", "extrabytes.las", "simple1_3.las"] {
        let Some(input) = laspy(name) else { continue };
        deskew_matches_the_reference(&input);
        checked += 1;
    }
    let Some(simple) = simple_las() else { return };
    let d = dir();
    for format in [6, 8] {
        let p = d.path().join(format!("f{format}.las"));
        write_las14(&simple, &p, format);
        deskew_matches_the_reference(&p);
        checked += 1;
    }
    println!("checked {checked} files");
}

/// `from`'s points as LAS 1.4 in `format`, through the las crate.
fn write_las14(from: &Path, to: &Path, format: u8) {
    let r = las::Reader::from_path(from).unwrap();
    let mut b = las::Builder::from((1, 4));
    b.point_format = las::point::Format::new(format).unwrap();
    b.transforms = *r.header().transforms();
    let mut w = las::Writer::from_path(to, b.into_header().unwrap()).unwrap();
    for mut p in read_las(from) {
        if format >= 8 {
            p.nir = Some(p.intensity ^ 0x5a5a);
        } else {
            p.color = None;
        }
        w.write_point(p).unwrap();
    }
    w.close().unwrap();
    let f = las::Reader::from_path(to).unwrap().header().point_format().to_u8().unwrap();
    assert_eq!(f, format);
}

fn deskew_matches_the_reference(input: &Path) {
    let input = input.to_path_buf();
    let name = input.file_name().unwrap().to_str().unwrap().to_string();
    let scale = {
        let t = *las::Reader::from_path(&input).unwrap().header().transforms();
        t.x.scale.max(t.y.scale).max(t.z.scale)
    };
    let d = dir();
    let src = read_las(&input);
    let (t0, t1) = time_range(&src);
    // The points' times lie strictly inside the trajectory.
    let poses = poses(t0 - 0.5, t1 + 0.5);
    let traj = d.path().join("traj.csv");
    write_traj(&traj, &poses);
    let (out, back) = (d.path().join("out.las"), d.path().join("back.las"));
    ok(&["deskew", s(&input), s(&out), "--trajectory", s(&traj), "--threads", "2"]);
    let got = read_las(&out);
    assert_eq!(got.len(), src.len());
    let mut moved = 0.0f64;
    for (i, (a, b)) in src.iter().zip(&got).enumerate() {
        let t = a.gps_time.unwrap();
        let want = reference(&poses, t, [a.x, a.y, a.z], false);
        let g = [b.x, b.y, b.z];
        for k in 0..3 {
            // The input is exact on the 0.01 grid; the output is rounded to it once.
            assert!(
                (g[k] - want[k]).abs() <= 0.6 * scale,
                "{name} point {i} (t {t}): {g:?}, expected {want:?}"
            );
        }
        moved = moved.max((g[0] - a.x).abs());
    }
    assert!(moved > 10.0, "{name}: the poses moved the points ({moved})");
    // Every byte of every record besides X Y Z is carried.
    assert_eq!(records_without_xyz(&input), records_without_xyz(&out));
    for (a, b) in src.iter().zip(&got) {
        let (mut a, mut b) = (a.clone(), b.clone());
        (a.x, a.y, a.z, b.x, b.y, b.z) = (0., 0., 0., 0., 0., 0.);
        assert_eq!(a, b);
    }
    // The header bounds are the points' bounds.
    let h = las::Reader::from_path(&out).unwrap().header().bounds();
    let max_x = got.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
    assert!((h.max.x - max_x).abs() < 1e-6, "{} vs {max_x}", h.max.x);

    // LAZ (compressed chunk by chunk) and a conversion to CSV (the neutral model, which
    // finds gps_time by name) give the same points.
    let laz = d.path().join("out.laz");
    ok(&["deskew", s(&input), s(&laz), "--trajectory", s(&traj)]);
    assert_eq!(read_las(&laz), got);
    let csv = d.path().join("out.csv");
    ok(&["deskew", s(&input), s(&csv), "--trajectory", s(&traj)]);
    let c = rotbatch::io::read_cloud(&csv).unwrap();
    for (i, a) in src.iter().enumerate() {
        let w = reference(&poses, a.gps_time.unwrap(), [a.x, a.y, a.z], false);
        let g = [c.x[i], c.y[i], c.z[i]];
        assert!((0..3).all(|k| (g[k] - w[k]).abs() < 1e-6), "point {i}: {g:?} vs {w:?}");
    }

    ok(&["deskew", s(&out), s(&back), "--trajectory", s(&traj), "--inverse"]);
    let back_pts = read_las(&back);
    for (i, (a, b)) in src.iter().zip(&back_pts).enumerate() {
        // Two roundings: the first's error turned onto any axis, plus half a step.
        let (u, v) = ([a.x, a.y, a.z], [b.x, b.y, b.z]);
        for k in 0..3 {
            assert!((u[k] - v[k]).abs() <= 1.4 * scale, "{name} point {i}: {v:?}, expected {u:?}");
        }
        // And --inverse is the reference's inverse of the deskewed points.
        let w = reference(&poses, a.gps_time.unwrap(), [got[i].x, got[i].y, got[i].z], true);
        for k in 0..3 {
            assert!((w[k] - v[k]).abs() <= 0.6 * scale, "{name} point {i}: {v:?}, expected {w:?}");
        }
    }
}

/// Runs deskew on `input` with `traj_text` and extra args; returns the run and whether the
/// directory holds nothing but its inputs afterwards.
fn refused(input: &Path, traj_text: &str, extra: &[&str]) -> String {
    let d = dir();
    let traj = d.path().join("traj.csv");
    std::fs::write(&traj, traj_text).unwrap();
    let out = d.path().join("out.las");
    let mut a = vec!["deskew", s(input), s(&out), "--trajectory", s(&traj)];
    a.extend_from_slice(extra);
    let o = run(&a);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{a:?} must fail as bad input: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(leftovers(d.path(), &[&traj]), Vec::<PathBuf>::new(), "nothing written: {e}");
    e
}

fn traj_text(rows: &[[f64; 8]]) -> String {
    let mut t = String::from("t,x,y,z,qw,qx,qy,qz\n");
    for r in rows {
        t += &r.map(|v| format!("{v:?}")).join(",");
        t += "\n";
    }
    t
}

#[test]
fn las_deskew_refuses_bad_trajectories_and_points_and_writes_nothing() {
    let Some(input) = simple_las() else { return };
    let (t0, t1) = time_range(&read_las(&input));
    let (a, b) = (t0 - 1.0, t1 + 1.0);
    let id = |t: f64| [t, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];

    let e = refused(&input, &traj_text(&[id(a), id(b), id(b)]), &[]);
    assert!(e.contains("line 4") && e.contains("does not increase"), "{e}");

    // The trajectory ends half-way through the points' times.
    let mid = (t0 + t1) / 2.0;
    let short = traj_text(&[id(a), [mid, 5.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]);
    let e = refused(&input, &short, &[]);
    assert!(e.contains("outside the trajectory's time range"), "{e}");
    // The point named is the file's first one past the end, numbered in the file (not in
    // its chunk), with its time.
    let first_late = read_las(&input).iter().position(|p| p.gps_time.unwrap() > mid).unwrap();
    let t_late = read_las(&input)[first_late].gps_time.unwrap();
    assert!(e.contains(&format!("point {first_late}: time {t_late}")), "{e}");
    // The same in chunks of 100 points (the library takes a chunk size).
    let tr = rotbatch::trajectory::Trajectory::from_csv(
        short.as_bytes(),
        "short",
        rotbatch::Validation::Strict,
    )
    .unwrap();
    let t = rotbatch::io::DeskewTransform::new(tr, Default::default()).unwrap();
    let opts = rotbatch::io::TransformOptions { chunk_points: 100, ..Default::default() };
    let d = dir();
    let out = d.path().join("o.las");
    let e = rotbatch::io::transform_file(&input, &out, &t, &opts).unwrap_err().to_string();
    assert!(first_late >= 100 && e.contains(&format!("point {first_late}: time {t_late}")), "{e}");
    assert!(!out.exists());
    assert!(e.contains("--clamp"), "{e}");
    // With --clamp, the late points take the last pose: moved by (5, 0, 0).
    let d = dir();
    let (traj, out) = (d.path().join("t.csv"), d.path().join("o.las"));
    std::fs::write(&traj, &short).unwrap();
    ok(&["deskew", s(&input), s(&out), "--trajectory", s(&traj), "--clamp"]);
    for (p, q) in read_las(&input).iter().zip(read_las(&out).iter()) {
        if p.gps_time.unwrap() > mid {
            assert!((q.x - p.x - 5.0).abs() < 0.006 && (q.y - p.y).abs() < 0.006);
        }
    }

    let mut zero = id(b);
    zero[4] = 0.0;
    let e = refused(&input, &traj_text(&[id(a), zero]), &[]);
    assert!(e.contains("line 3") && e.contains("is zero"), "{e}");

    let mut long = id(b);
    long[4] = 2.0;
    let e = refused(&input, &traj_text(&[id(a), long]), &[]);
    assert!(e.contains("line 3") && e.contains("not unit"), "{e}");
    let d = dir();
    let (traj, out) = (d.path().join("t.csv"), d.path().join("o.las"));
    std::fs::write(&traj, traj_text(&[id(a), long])).unwrap();
    let o =
        ok(&["deskew", s(&input), s(&out), "--trajectory", s(&traj), "--validation", "normalize"]);
    assert!(stderr(&o).contains("1 non-unit quaternion(s) normalized"), "{}", stderr(&o));
    let o = run(&[
        "deskew",
        s(&input),
        s(&out),
        "--trajectory",
        s(&traj),
        "--force",
        "--validation",
        "skip",
    ]);
    // Under skip the pose is left out: one pose is left, and no point is at its time.
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("1 pose(s) left out") && stderr(&o).contains("line(s) 3"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("outside the trajectory's time range"), "{}", stderr(&o));
    // Normalized to the identity: the points stay where they were.
    for (p, q) in read_las(&input).iter().zip(read_las(&out).iter()) {
        assert!((q.x - p.x).abs() < 0.006 && (q.z - p.z).abs() < 0.006);
    }

    let good = traj_text(&[id(a), id(b)]);
    let e = refused(&input, &good, &["--time-field", "timestamp"]);
    assert!(e.contains("`timestamp`") && e.contains("gps_time"), "{e}");
}

/// `laz` without its chunk table, as a writer that cannot seek back leaves it: the table
/// offset at the start of the point data and the last 8 bytes both -1, the table gone.
fn strip_chunk_table(laz: &Path, to: &Path) {
    let mut b = std::fs::read(laz).unwrap();
    let at = u32::from_le_bytes(b[96..100].try_into().unwrap()) as usize;
    let table = i64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize;
    assert!(table > at && table < b.len(), "{} has a chunk table", laz.display());
    b[at..at + 8].copy_from_slice(&(-1i64).to_le_bytes());
    b.truncate(table);
    b.extend_from_slice(&(-1i64).to_le_bytes());
    std::fs::write(to, b).unwrap();
}

/// A LAZ file without a chunk table deskews (and rotates) to the same bytes as the same file
/// with one: sequential chunks (point format 3) decoded as one stream, layered ones (point
/// format 6) found by walking their stated lengths.
#[test]
fn laz_without_a_chunk_table_deskews_like_one_with_it() {
    let Some(simple) = simple_las() else { return };
    let d = dir();
    let f6 = d.path().join("f6.las");
    write_las14(&simple, &f6, 6);
    let (t0, t1) = time_range(&read_las(&simple));
    let traj = d.path().join("traj.csv");
    write_traj(&traj, &poses(t0 - 0.5, t1 + 0.5));
    for (name, las) in [("f3", simple.as_path()), ("f6", f6.as_path())] {
        let (with, without) =
            (d.path().join(format!("{name}.laz")), d.path().join(format!("{name}-nt.laz")));
        ok(&["rotate", s(las), s(&with), "--quat", "1,0,0,0"]);
        strip_chunk_table(&with, &without);
        for ext in ["laz", "las"] {
            let (a, b) = (d.path().join(format!("a.{ext}")), d.path().join(format!("b.{ext}")));
            ok(&["deskew", s(&with), s(&a), "--trajectory", s(&traj), "--threads", "2", "--force"]);
            ok(&[
                "deskew",
                s(&without),
                s(&b),
                "--trajectory",
                s(&traj),
                "--threads",
                "2",
                "--force",
            ]);
            assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(), "{name} → {ext}");
            ok(&["rotate", s(&without), s(&b), "--euler", "ZYX:10,0,0", "--force"]);
            ok(&["rotate", s(&with), s(&a), "--euler", "ZYX:10,0,0", "--force"]);
            assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(), "{name} → {ext}");
        }
        // Cut short, the stream is an error naming the points, and nothing is written.
        let mut cut = std::fs::read(&without).unwrap();
        cut.truncate(cut.len() * 2 / 3);
        let short = d.path().join(format!("{name}-short.laz"));
        std::fs::write(&short, cut).unwrap();
        let e = refused(&short, &std::fs::read_to_string(&traj).unwrap(), &[]);
        assert!(e.contains("LAZ") || e.contains("point"), "{name}: {e}");
    }
}

/// `info` and conversions to other formats read a LAZ file without a chunk table as they
/// read the same file with one (sequential chunks of point format 3 and layered ones of
/// format 6, which the `las` crate's decoder cannot take without the table).
#[test]
fn laz_without_a_chunk_table_gives_info_and_converts_like_one_with_it() {
    let Some(simple) = simple_las() else { return };
    let d = dir();
    let f6 = d.path().join("f6.las");
    write_las14(&simple, &f6, 6);
    for (name, las) in [("f3", simple.as_path()), ("f6", f6.as_path())] {
        let (with, without) =
            (d.path().join(format!("{name}.laz")), d.path().join(format!("{name}-nt.laz")));
        ok(&["rotate", s(las), s(&with), "--quat", "1,0,0,0"]);
        strip_chunk_table(&with, &without);
        let info = |p: &Path| String::from_utf8(ok(&["info", s(p)]).stdout).unwrap();
        let (a, b) = (info(&with), info(&without));
        assert!(a.contains("points:     1065"), "{name}: {a}");
        assert_eq!(a, b, "{name}: info");
        for ext in ["ply", "csv", "xyz"] {
            let (a, b) = (d.path().join(format!("a.{ext}")), d.path().join(format!("b.{ext}")));
            let turn = ["--euler", "ZYX:10,0,0", "--force"];
            ok(&[&["rotate", s(&with), s(&a)], &turn[..]].concat());
            ok(&[&["rotate", s(&without), s(&b)], &turn[..]].concat());
            assert!(std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(), "{name} → {ext}");
        }
        // Cut short, the conversion is an error naming the points, and nothing is written.
        let mut cut = std::fs::read(&without).unwrap();
        cut.truncate(cut.len() * 2 / 3);
        let short = d.path().join(format!("{name}-short.laz"));
        std::fs::write(&short, cut).unwrap();
        let out = d.path().join("short.ply");
        let o = run(&["rotate", s(&short), s(&out), "--quat", "1,0,0,0"]);
        let e = stderr(&o);
        let named = e.contains("point") || e.contains("LAZ");
        assert!(!o.status.success() && named && !e.contains("panicked"), "{e}");
        assert!(!out.exists(), "{name}: nothing written");
    }
}

#[test]
fn deskew_refuses_a_las_point_format_without_times_and_xyz() {
    let d = dir();
    let (xyz, las) = (d.path().join("p.xyz"), d.path().join("p.las"));
    std::fs::write(&xyz, "1 2 3\n4 5 6\n").unwrap();
    // A conversion without times writes point format 0.
    ok(&["rotate", s(&xyz), s(&las), "--quat", "1,0,0,0"]);
    let f = las::Reader::from_path(&las).unwrap().header().point_format().to_u8().unwrap();
    assert_eq!(f, 0);
    let good = traj_text(&[[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]);
    let e = refused(&las, &good, &[]);
    assert!(e.contains("point format 0") && e.contains("gps_time"), "{e}");
    let e = refused(&xyz, &good, &[]);
    assert!(e.contains("XYZ") && e.contains("CSV"), "{e}");
}

#[test]
fn csv_and_ply_deskew_find_the_named_time_and_rotate_normals_only() {
    let d = dir();
    let poses = poses(10.0, 20.0);
    let traj = d.path().join("traj.csv");
    write_traj(&traj, &poses);
    let pts: Vec<([f64; 3], f64, [f64; 3])> = (0..50)
        .map(|i| {
            let f = f64::from(i);
            let n = [0.6, -0.8 * (f * 0.1).cos(), 0.8 * (f * 0.1).sin()];
            ([f * 0.5 - 3.0, 2.0 - f * 0.1, 0.25 * f], 10.0 + f * 0.2, n)
        })
        .collect();
    let mut csv = String::from("x,y,z,Stamp,nx,ny,nz\n");
    for (p, t, n) in &pts {
        csv +=
            &format!("{:?},{:?},{:?},{t:?},{:?},{:?},{:?}\n", p[0], p[1], p[2], n[0], n[1], n[2]);
    }
    let input = d.path().join("in.csv");
    std::fs::write(&input, csv).unwrap();
    let check = |path: &Path, tol: f64| {
        let c = rotbatch::io::read_cloud(path).unwrap();
        let col = |name: &str| -> Vec<f64> {
            let k = c.columns.iter().position(|k| k.name == name).unwrap();
            match &c.columns[k].values {
                rotbatch::io::ColumnValues::Numbers { values, .. } => values.clone(),
                rotbatch::io::ColumnValues::Text(v) => {
                    v.iter().map(|s| s.parse().unwrap()).collect()
                }
            }
        };
        let (nx, ny, nz, st) = (col("nx"), col("ny"), col("nz"), col("Stamp"));
        assert_eq!(c.x.len(), pts.len());
        for (i, (p, t, n)) in pts.iter().enumerate() {
            assert_eq!(st[i], *t, "the time column is carried");
            let w = reference(&poses, *t, *p, false);
            let g = [c.x[i], c.y[i], c.z[i]];
            let q = {
                let k = poses.iter().rposition(|q| q.t <= *t).unwrap().min(poses.len() - 2);
                let u = (t - poses[k].t) / (poses[k + 1].t - poses[k].t);
                slerp(poses[k].q, poses[k + 1].q, u)
            };
            let wn = rotate(q, *n);
            let gn = [nx[i], ny[i], nz[i]];
            for k in 0..3 {
                assert!((g[k] - w[k]).abs() <= tol, "point {i}: {g:?}, expected {w:?}");
                assert!((gn[k] - wn[k]).abs() <= tol, "normal {i}: {gn:?}, expected {wn:?}");
            }
        }
    };
    let out = d.path().join("out.csv");
    // Small chunks are not exposed by the command; the library call takes them, so the
    // chunk seams (times sliced beside the coordinates) are crossed many times.
    let traj_v =
        rotbatch::trajectory::Trajectory::from_csv_path(&traj, rotbatch::Validation::Strict)
            .unwrap();
    let t = rotbatch::io::DeskewTransform::new(traj_v, Default::default())
        .unwrap()
        .with_time_field("STAMP");
    let opts = rotbatch::io::TransformOptions { chunk_points: 7, ..Default::default() };
    rotbatch::io::transform_file(&input, &out, &t, &opts).unwrap();
    check(&out, 1e-9);
    std::fs::remove_file(&out).unwrap();
    ok(&["deskew", s(&input), s(&out), "--trajectory", s(&traj), "--time-field", "stamp"]);
    check(&out, 1e-9);
    // To PLY (doubles), and PLY → PLY back to the sensor frame.
    let (ply, back) = (d.path().join("out.ply"), d.path().join("back.ply"));
    ok(&["deskew", s(&input), s(&ply), "--trajectory", s(&traj), "--time-field", "Stamp"]);
    check(&ply, 1e-9);
    ok(&[
        "deskew",
        s(&ply),
        s(&back),
        "--trajectory",
        s(&traj),
        "--time-field",
        "Stamp",
        "--inverse",
    ]);
    let c = rotbatch::io::read_cloud(&back).unwrap();
    for (i, (p, _, _)) in pts.iter().enumerate() {
        let g = [c.x[i], c.y[i], c.z[i]];
        assert!((0..3).all(|k| (g[k] - p[k]).abs() < 1e-9), "point {i}: {g:?} vs {p:?}");
    }
    // A time field the file does not have: the error lists the ones it has.
    let o = run(&["deskew", s(&input), s(&d.path().join("x.csv")), "--trajectory", s(&traj)]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("`gps_time`") && e.contains("Stamp, nx, ny, nz"), "{e}");
    assert!(!d.path().join("x.csv").exists());
    // A time that is not a number, and one outside the trajectory: the file's line is named.
    for (bad, want) in [("oops", "\"oops\" is not a number"), ("99", "time 99 is outside")] {
        let text = std::fs::read_to_string(&input).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut f: Vec<String> = lines[30].split(',').map(String::from).collect();
        f[3] = bad.into();
        lines[30] = f.join(",");
        let bad_in = d.path().join("bad.csv");
        std::fs::write(&bad_in, lines.join("\n") + "\n").unwrap();
        let o = run(&[
            "deskew",
            s(&bad_in),
            s(&d.path().join("x.csv")),
            "--trajectory",
            s(&traj),
            "--time-field",
            "Stamp",
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(e.contains("line 31") && e.contains(want), "{e}");
        assert!(!d.path().join("x.csv").exists());
        // In chunks of 7 the point is in the fifth chunk: still named as the file's.
        let e = rotbatch::io::transform_file(&bad_in, &d.path().join("x.csv"), &t, &opts)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 31") && e.contains("point 29") && e.contains(want), "{e}");
        assert!(!d.path().join("x.csv").exists());
    }
}

#[test]
fn binary_ply_deskew_stays_on_the_record_path_and_carries_every_other_byte() {
    let d = dir();
    let poses = poses(0.0, 4.0);
    let traj = d.path().join("traj.csv");
    write_traj(&traj, &poses);
    // Enough vertices that an untimed rewrite would split them between the workers.
    let n = 20_000usize;
    let head = format!(
        "ply\nformat binary_little_endian 1.0\ncomment scanned\nelement vertex {n}\n\
         property float x\nproperty float y\nproperty float z\nproperty uchar red\n\
         property float nx\nproperty float ny\nproperty float nz\nproperty double Time\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n"
    );
    let mut b = head.clone().into_bytes();
    let stride = 12 + 1 + 12 + 8;
    let mut pts = Vec::new();
    for i in 0..n {
        let f = i as f32;
        let p = [f * 1e-3 - 3.0, 2.0 - f * 2e-4, (f * 0.01).sin()];
        let nrm = [0.6f32, 0.0, 0.8];
        let t = 4.0 * i as f64 / (n - 1) as f64;
        for v in p {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.push((i % 251) as u8);
        for v in nrm {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&t.to_le_bytes());
        pts.push((p, nrm, t));
    }
    let faces = [3u8, 0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0];
    b.extend_from_slice(&faces);
    let (input, out) = (d.path().join("in.ply"), d.path().join("out.ply"));
    std::fs::write(&input, &b).unwrap();
    let o = ok(&[
        "deskew",
        s(&input),
        s(&out),
        "--trajectory",
        s(&traj),
        "--time-field",
        "time",
        "--threads",
        "2",
    ]);
    assert_eq!(stderr(&o), "", "nothing dropped");
    let g = std::fs::read(&out).unwrap();
    assert_eq!(g.len(), b.len());
    let h = head.len();
    assert_eq!(g[..h], b[..h], "header carried");
    assert_eq!(g[h + n * stride..], b[h + n * stride..], "faces carried");
    let f32_at = |r: &[u8], k: usize| f32::from_le_bytes(r[k..k + 4].try_into().unwrap());
    for (i, (r, (p, nrm, t))) in g[h..h + n * stride].chunks(stride).zip(&pts).enumerate() {
        let src = &b[h + i * stride..h + (i + 1) * stride];
        assert_eq!(r[12], src[12], "vertex {i}: red carried");
        assert_eq!(r[25..], src[25..], "vertex {i}: time carried");
        let want = reference(&poses, *t, p.map(f64::from), false);
        let k = poses.iter().rposition(|q| q.t <= *t).unwrap().min(poses.len() - 2);
        let u = (t - poses[k].t) / (poses[k + 1].t - poses[k].t);
        let wn = rotate(slerp(poses[k].q, poses[k + 1].q, u), nrm.map(f64::from));
        for c in 0..3 {
            let (gp, gn) = (f32_at(r, 4 * c), f32_at(r, 13 + 4 * c));
            // f32 output: rounding at the magnitude of the result (up to ~45).
            assert!((f64::from(gp) - want[c]).abs() < 1e-5, "vertex {i}: {gp} vs {}", want[c]);
            assert!((f64::from(gn) - wn[c]).abs() < 1e-6, "normal {i}: {gn} vs {}", wn[c]);
        }
    }
    // A missing property: the error lists the vertex properties; nothing is written.
    let o = run(&["deskew", s(&input), s(&d.path().join("x.ply")), "--trajectory", s(&traj)]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("`gps_time`") && e.contains("x, y, z, red, nx, ny, nz, Time"), "{e}");
    assert!(!d.path().join("x.ply").exists());
}
