//! A real SIGINT / SIGTERM sent to a child `rotbatch` half-way through a large file: the
//! hidden temporary is removed, OUTPUT is left as it was, and the exit status says which
//! signal stopped the run.

use super::s;
use crate::io_formats::{dir, leftovers};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Starts `rotbatch rotate`, waits until its temporary beside OUTPUT has data (the run is
/// under way), sends `signal` and returns the exit status and stderr.
fn interrupt(input: &Path, output: &Path, signal: &str) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rotbatch"))
        .args(["rotate", s(input), s(output), "--quat", "1,0,0,0", "--force"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let dir = output.parent().unwrap();
    let start = Instant::now();
    loop {
        let temp_has_data = std::fs::read_dir(dir).unwrap().any(|e| {
            let e = e.unwrap();
            e.file_name().to_string_lossy().ends_with(".tmp")
                && e.metadata().is_ok_and(|m| m.len() > 0)
        });
        if temp_has_data {
            break;
        }
        assert!(child.try_wait().unwrap().is_none(), "rotbatch finished before it was signalled");
        assert!(start.elapsed() < Duration::from_secs(60), "no temporary appeared");
        std::thread::sleep(Duration::from_millis(2));
    }
    let kill = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn sigint_and_sigterm_remove_the_temporary_and_leave_output_untouched() {
    let d = dir();
    let input = d.path().join("big.xyz");
    // Large enough that the run lasts far longer than the signal takes to arrive.
    let mut text = String::with_capacity(40 << 20);
    for i in 0..2_000_000u32 {
        use std::fmt::Write;
        let _ = writeln!(text, "{}.5 {} -{}.25 extra", i % 1000, i / 1000, i % 77);
    }
    std::fs::write(&input, text).unwrap();
    let output = d.path().join("out.xyz");
    std::fs::write(&output, "the old output\n").unwrap();
    for (signal, code) in [("-INT", 130), ("-TERM", 143)] {
        let (status, err) = interrupt(&input, &output, signal);
        assert_eq!(status, Some(code), "{signal}: {err}");
        assert!(err.contains("interrupted") && !err.contains("panicked"), "{signal}: {err}");
        assert_eq!(std::fs::read_to_string(&output).unwrap(), "the old output\n", "{signal}");
        assert_eq!(leftovers(d.path(), &[&input, &output]), Vec::<std::path::PathBuf>::new());
    }
}
