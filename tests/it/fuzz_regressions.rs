//! Integration tests: fuzz_regressions — every input the fuzzers (fuzz/, docs/robustness.md)
//! ever failed on, kept in fuzz/regressions/ and replayed on stable: each is transformed into
//! every format and summarized, and must give a result or a clear error, never a panic, with
//! nothing left behind on error.

use super::io_formats::{dir, leftovers, opts, tf};
use rotbatch::io::{read_info, transform_file};
use std::path::PathBuf;

fn regressions() -> Vec<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().path()).collect();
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
        for ext in ["ply", "xyz", "csv", "las", "laz"] {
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
