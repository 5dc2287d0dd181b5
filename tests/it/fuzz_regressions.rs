//! Integration tests: fuzz_regressions — every input the fuzzers (fuzz/, docs/robustness.md)
//! ever failed on, kept in fuzz/regressions/ and replayed on stable: each is transformed into
//! every format and summarized, and must give a result or a clear error, never a panic (not
//! even one caught by the Parquet reader's guard), with nothing left behind on error.

use super::io_formats::{dir, leftovers, opts, tf};
use rotbatch::io::{read_info, transform_file};
use rotbatch::trajectory::{Deskew, Trajectory};
use rotbatch::{Engine, Validation};
use std::path::PathBuf;

fn regressions() -> Vec<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions");
    let mut v: Vec<PathBuf> =
        std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_file()).collect();
    v.sort();
    v
}

#[test]
fn every_fuzz_finding_is_an_error_or_a_result_and_leaves_nothing_behind() {
    let found = regressions();
    assert!(!found.is_empty(), "fuzz/regressions/ is empty");
    for input in found {
        let name = input.file_name().unwrap().to_string_lossy().into_owned();
        let _ = read_info(&input);
        for ext in ["ply", "xyz", "csv", "las", "laz", "parquet"] {
            let d = dir();
            let output = d.path().join(format!("out.{ext}"));
            match transform_file(&input, &output, &tf(), &opts()) {
                Ok(report) => assert!(output.exists(), "{name} → {ext}: {report:?} but no file"),
                Err(e) => {
                    let msg = e.to_string();
                    assert!(
                        msg.contains(&name),
                        "{name} → {ext}: the error does not name the file: {msg}"
                    );
                    // Prevented, not caught: the Parquet reader's panic guard is a last
                    // resort (the fuzz build aborts on any panic).
                    assert!(
                        !msg.contains("the decoder failed"),
                        "{name} → {ext}: a decoder panic, caught: {msg}"
                    );
                    assert!(
                        leftovers(d.path(), &[]).is_empty(),
                        "{name} → {ext}: failed ({msg}) but left {:?}",
                        leftovers(d.path(), &[])
                    );
                }
            }
        }
    }
}

/// Trajectory CSVs the `trajectory` target failed on (fuzz/regressions/trajectory/): read under
/// every policy and applied to points across the range; the result is finite or an error.
#[test]
fn every_trajectory_finding_gives_finite_points_or_an_error() {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions/trajectory");
    let mut found = 0;
    for f in std::fs::read_dir(&d).unwrap() {
        let path = f.unwrap().path();
        let data = std::fs::read(&path).unwrap();
        found += 1;
        for policy in [Validation::Strict, Validation::Normalize, Validation::SkipAndFlag] {
            let Ok(tr) = Trajectory::from_csv(&data[..], "regression.csv", policy) else {
                continue;
            };
            let (t0, t1) = tr.time_range();
            let times = [t0, t0 + (t1 - t0) / 2.0, t1];
            for opts in [Deskew::default(), Deskew { inverse: true, clamp: true }] {
                let (mut x, mut y, mut z) = (vec![1.0; 3], vec![-2.0; 3], vec![0.5; 3]);
                if tr.apply(&Engine::best(), &times, &mut x, &mut y, &mut z, &opts).is_ok() {
                    let all = x.iter().chain(&y).chain(&z);
                    assert!(
                        all.clone().all(|v| v.is_finite()),
                        "{}: {x:?} {y:?} {z:?}",
                        path.display()
                    );
                }
            }
        }
    }
    assert!(found > 0, "no trajectory regressions in {}", d.display());
}
