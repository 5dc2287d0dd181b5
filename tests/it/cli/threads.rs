//! `--threads` on every format with parallel work: the output bytes never depend on it.

use super::s;
use crate::io_formats::dir;

/// `--threads` splits LAS units, LAZ chunks and text pieces differently; the bytes written
/// must not change.
#[test]
fn thread_count_does_not_change_las_laz_or_text_output() {
    let d = dir();
    let las = d.path().join("i.las");
    crate::io_formats::write_las(&las, 120_000);
    let xyz = d.path().join("i.xyz");
    let mut text = String::new();
    for i in 0..60_000u32 {
        text.push_str(&format!("{}.125 {} {} c{i}\n", i % 977, i / 7, f64::from(i) * 1e-3));
    }
    std::fs::write(&xyz, text).unwrap();
    for (input, ext) in [(&las, "las"), (&las, "laz"), (&xyz, "xyz")] {
        let mut outs = Vec::new();
        for n in ["1", "2", "3"] {
            let o = d.path().join(format!("o{n}.{ext}"));
            super::ok(&[
                "rotate",
                s(input),
                s(&o),
                "--euler",
                "ZYX:31,-7,12",
                "--translate",
                "5,-3,1",
                "--threads",
                n,
            ]);
            outs.push(std::fs::read(&o).unwrap());
        }
        assert!(outs.windows(2).all(|w| w[0] == w[1]), "{ext}");
    }
}
