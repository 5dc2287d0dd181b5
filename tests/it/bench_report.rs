//! The report generator (examples/bench_report) on small synthetic criterion directories:
//! missing, empty, damaged and partial results must give a clear message or a partial
//! report, never a panic.

#[allow(dead_code, unreachable_pub)]
#[path = "../../examples/bench_report/main.rs"]
mod generator;

use std::fs;
use std::path::Path;

use generator::{HEADLINE_BEGIN, HEADLINE_END, Options, run};

fn tiny() -> generator::accuracy::Sizes {
    generator::accuracy::Sizes { points: 500, steps: 2_000, renorm_every: 100 }
}

/// Writes one criterion result the way criterion 0.8 lays it out.
fn bench(root: &Path, group: &str, function: &str, n: u64, median_ns: f64) {
    let dir = root.join(group).join(function.replace('/', "_")).join(n.to_string()).join("new");
    fs::create_dir_all(&dir).unwrap();
    let b = serde_json::json!({
        "group_id": group, "function_id": function, "value_str": n.to_string(),
        "throughput": {"Elements": n}, "full_id": format!("{group}/{function}/{n}"),
        "directory_name": "", "title": ""
    });
    let ci = serde_json::json!({"confidence_level": 0.95, "lower_bound": median_ns * 0.9,
        "upper_bound": median_ns * 1.1});
    let e = serde_json::json!({
        "median": {"confidence_interval": ci, "point_estimate": median_ns, "standard_error": 1.0},
        "mean": {"confidence_interval": ci, "point_estimate": median_ns, "standard_error": 1.0},
    });
    fs::write(dir.join("benchmark.json"), b.to_string()).unwrap();
    fs::write(dir.join("estimates.json"), e.to_string()).unwrap();
}

fn options(criterion: &Path, out: &Path) -> Options {
    Options {
        criterion_dir: criterion.to_path_buf(),
        out_dir: out.to_path_buf(),
        readme: None,
        sizes: tiny(),
    }
}

#[test]
fn missing_directory_is_a_clear_error_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("docs");
    let err = run(&options(&tmp.path().join("no-such-dir"), &out)).unwrap_err();
    assert!(err.contains("no criterion results") && err.contains("no-such-dir"), "{err}");
    assert!(err.contains("bench-report.sh"), "the message says what to run: {err}");
    assert!(!out.exists(), "nothing may be written without results");
}

#[test]
fn empty_or_fully_damaged_directory_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let crit = tmp.path().join("criterion");
    fs::create_dir_all(crit.join("report")).unwrap();
    let err = run(&options(&crit, &tmp.path().join("docs"))).unwrap_err();
    assert!(err.contains("no benchmark results"), "{err}");

    let bad = crit.join("peers/glam_mat3/1000/new");
    fs::create_dir_all(&bad).unwrap();
    fs::write(bad.join("benchmark.json"), "{ not json").unwrap();
    let err = run(&options(&crit, &tmp.path().join("docs"))).unwrap_err();
    assert!(err.contains("1 damaged") && err.contains("not valid JSON"), "{err}");
}

#[test]
fn partial_results_give_a_partial_report_naming_the_gaps() {
    let tmp = tempfile::tempdir().unwrap();
    let crit = tmp.path().join("criterion");
    let out = tmp.path().join("docs");
    for (n, m, q, copy) in [(1_000, 400.0, 800.0, 100.0), (64_000, 30_000.0, 50_000.0, 20_000.0)] {
        bench(&crit, "peers", "glam_mat3", n, m);
        bench(&crit, "peers", "glam_quat", n, q);
        bench(&crit, "roof", "copy/1t", n, copy);
    }
    // A result whose estimates are missing: skipped with a warning, the rest still reported.
    let half = crit.join("peers/nalgebra_rotation3/1000/new");
    fs::create_dir_all(&half).unwrap();
    fs::write(half.join("benchmark.json"), "{}").unwrap();

    let outcome = run(&options(&crit, &out)).unwrap();
    assert_eq!(outcome.results, 6);
    assert_eq!(outcome.warnings.len(), 1, "{:?}", outcome.warnings);
    let md = fs::read_to_string(out.join("benchmarks.md")).unwrap();
    // 1000 points in 400 ns = 2500 Mpoints/s; the roof is 10000, so 25%.
    assert!(md.contains("| glam Mat3 | 2500 (25%) |"), "{md}");
    // Matrix ÷ quaternion time: 400 / 800.
    assert!(md.contains("| glam Mat3 vs Quat | 0.50 |"), "{md}");
    // Groups that were not run are named, not silently dropped.
    assert!(md.contains("group `compose` has no results"), "{md}");
    assert!(md.contains("skipped a damaged result"), "{md}");
    for svg in ["throughput.svg", "ratio.svg", "drift.svg"] {
        let text = fs::read_to_string(out.join(svg)).unwrap();
        assert!(text.starts_with("<svg"), "{svg} is an SVG");
        assert!(md.contains(&format!("]({svg})")), "the report links {svg}");
    }
    assert!(!md.contains("NaN") && !md.contains("inf"), "no non-finite figure: {md}");
}

#[test]
fn function_ids_split_into_method_tier_and_threads() {
    use generator::data::parse_function_id as p;
    assert_eq!(p("glam_mat3"), ("glam_mat3".into(), None, 1));
    assert_eq!(p("copy/2t"), ("copy".into(), None, 2));
    assert_eq!(p("matrix/avx512/2t"), ("matrix".into(), Some("avx512".into()), 2));
    assert_eq!(p("matrix/wide"), ("matrix".into(), Some("wide".into()), 1));
    // A bare tier name is a method, not a tier of nothing.
    assert_eq!(p("scalar"), ("scalar".into(), None, 1));
}

#[test]
fn readme_headline_block_is_refreshed_between_markers_only() {
    let tmp = tempfile::tempdir().unwrap();
    let crit = tmp.path().join("criterion");
    bench(&crit, "peers", "glam_mat3", 1_000, 500.0);
    let readme = tmp.path().join("README.md");
    fs::write(&readme, format!("# x\n\nbefore\n{HEADLINE_BEGIN}\nold\n{HEADLINE_END}\nafter\n"))
        .unwrap();
    let mut opts = options(&crit, &tmp.path().join("docs"));
    opts.readme = Some(readme.clone());
    run(&opts).unwrap();
    let text = fs::read_to_string(&readme).unwrap();
    assert!(
        text.starts_with("# x\n\nbefore\n") && text.ends_with(&format!("{HEADLINE_END}\nafter\n"))
    );
    assert!(!text.contains("\nold\n") && text.contains("| glam Mat3 | 2000 |"), "{text}");
}

#[test]
fn tiers_and_threads_keep_their_own_rows_and_ratios() {
    let tmp = tempfile::tempdir().unwrap();
    let crit = tmp.path().join("criterion");
    let out = tmp.path().join("docs");
    bench(&crit, "axis", "matrix/scalar", 1_000, 1_000.0);
    bench(&crit, "axis", "quaternion/scalar", 1_000, 2_000.0);
    bench(&crit, "axis", "matrix/avx512", 1_000, 250.0);
    bench(&crit, "axis", "quaternion/avx512", 1_000, 200.0);
    bench(&crit, "axis", "matrix/avx512/2t", 1_000, 300.0);
    // The group's own roof is the one its fractions use (1000 points in 100 ns).
    bench(&crit, "axis", "roof_copy/1t", 1_000, 100.0);
    let outcome = run(&options(&crit, &out)).unwrap();
    assert!(outcome.warnings.is_empty(), "{:?}", outcome.warnings);
    let md = fs::read_to_string(out.join("benchmarks.md")).unwrap();
    assert!(md.contains("| matrix about z (eq. 3) [scalar] | 1000 (10%) |"), "{md}");
    assert!(md.contains("| matrix about z (eq. 3) [avx512], 2 threads | 3333 (33%) |"), "{md}");
    assert!(md.contains("| about z: eq. 3 vs eq. 20 [scalar] | 0.50 |"), "{md}");
    assert!(md.contains("| about z: eq. 3 vs eq. 20 [avx512] | 1.25 |"), "{md}");
    // No quaternion partner on two threads: no ratio row for it.
    assert!(!md.contains("eq. 20 [avx512], 2 threads"), "{md}");
    // Scalar rows come before avx512 rows (tier order, not alphabetical).
    let (s, a) = (
        md.find("matrix about z (eq. 3) [scalar]").unwrap(),
        md.find("matrix about z (eq. 3) [avx512]").unwrap(),
    );
    assert!(s < a);
    assert!(out.join("throughput_axis.svg").is_file());
}

#[test]
fn crate_versions_are_the_ones_rotbatch_links_not_every_locked_one() {
    let lock = r#"
[[package]]
name = "glam"
version = "0.30.10"

[[package]]
name = "glam"
version = "0.34.3"

[[package]]
name = "nalgebra"
version = "0.35.0"
dependencies = [
 "glam 0.30.10",
]

[[package]]
name = "rotbatch"
version = "0.1.0"
dependencies = [
 "glam 0.34.3",
 "nalgebra",
 "ultraviolet",
 "wide 1.7.1",
]

[[package]]
name = "ultraviolet"
version = "0.10.0"
dependencies = [
 "wide 0.7.33",
]

[[package]]
name = "wide"
version = "0.7.33"

[[package]]
name = "wide"
version = "1.7.1"
"#;
    let v = generator::system::crate_versions(lock);
    let get = |name: &str| v.iter().find(|c| c.0 == name).map(|c| c.1.as_str());
    assert_eq!(get("rotbatch"), Some("0.1.0"));
    assert_eq!(get("glam"), Some("0.34.3"));
    assert_eq!(get("nalgebra"), Some("0.35.0"));
    assert_eq!(get("wide"), Some("1.7.1"));
    assert_eq!(get("ultraviolet"), Some("0.10.0 (on wide 0.7.33)"));
    assert_eq!(get("rayon"), Some("unknown"));
}

#[test]
fn main_job_section_is_spliced_between_its_markers() {
    use generator::main_job;
    let tmp = tempfile::tempdir().unwrap();
    let report = tmp.path().join("benchmarks.md");
    fs::write(&report, "# Report\n\nbody\n").unwrap();
    // No data file: nothing to do.
    assert!(!main_job::refresh(tmp.path(), &report).unwrap());
    let line = |m: &str, mp: f64, roof: f64| {
        format!(
            "{{\"method\":\"{m}\",\"points\":10000000,\"precision\":\"f32\",\"threads\":2,\
             \"tier\":\"avx512\",\"median_s\":1e-2,\"mpoints_per_s\":{mp},\
             \"roof_fraction\":{roof},\"max_abs_err\":1e-5,\"validation\":\"strict\"}}\n"
        )
    };
    let data = line("per-point", 450.0, 0.9) + &line("per-point-raw", 500.0, 1.0);
    fs::write(tmp.path().join(main_job::FILE), data).unwrap();
    for _ in 0..2 {
        assert!(main_job::refresh(tmp.path(), &report).unwrap());
    }
    let md = fs::read_to_string(&report).unwrap();
    assert!(md.starts_with("# Report\n\nbody\n"), "{md}");
    assert_eq!(md.matches(main_job::BEGIN).count(), 1, "refreshed, not appended twice: {md}");
    assert!(md.contains("| per-point | 450 | 0.90 |"), "{md}");
    assert!(md.contains("same roof: 0.90."), "{md}");
}

#[test]
fn files_block_gives_one_bar_pair_per_format() {
    use generator::files;
    let block = format!(
        "intro\n{}\nsome words\n\n| format | size | `cat IN > OUT` | rotbatch rotate | Mpoints/s | of cat |\n\
         |---|---:|---:|---:|---:|---:|\n| PLY | 240 MB | 0.12 s | 0.18 s | 56.6 | 0.70 |\n\
         | LAS | 340 MB | 0.15 s | 0.27 s | 37.2 | 0.57 |\n| XYZ | 653 MB | 0.31 s | 1.65 s | 6.1 | 0.19 |\n\n\
         | the same job in Python | time | rotbatch is |\n|---|---:|---:|\n\
         | laspy + numpy, LAS | 1.51 s | 5.6× faster |\n| plyfile + numpy, PLY | 0.81 s | 4.6× faster |\n\
         | Open3D, PLY | 2.94 s | 16.6× faster |\n{}\n",
        files::BEGIN,
        files::END
    );
    let rows = files::parse(&block).unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[0].format, "PLY");
    assert_eq!(rows[0].of_cat, 0.70);
    // The first pipeline listed for a format is the one compared.
    assert_eq!(rows[0].vs_python, Some(("plyfile + numpy, PLY".to_string(), 4.6)));
    assert_eq!(rows[1].vs_python.as_ref().map(|p| p.1), Some(5.6));
    assert_eq!(rows[2].vs_python, None, "no Python pipeline for XYZ");

    let tmp = tempfile::tempdir().unwrap();
    let report = tmp.path().join("benchmarks.md");
    fs::write(&report, &block).unwrap();
    let svg = files::plot(&report, tmp.path()).unwrap();
    let text = fs::read_to_string(svg).unwrap();
    assert!(text.contains("<svg") && text.contains("XYZ"), "{text}");

    fs::write(&report, "no block here").unwrap();
    let e = files::plot(&report, tmp.path()).unwrap_err();
    assert!(e.contains("file-throughput.sh"), "{e}");
}
