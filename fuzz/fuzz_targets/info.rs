//! `read_info` (what `rotbatch info` prints) on arbitrary bytes; the first byte picks the
//! extension, so one corpus exercises every reader's header path.
#![no_main]

#[path = "common.rs"]
mod common;

const EXTS: [&str; 6] = ["ply", "xyz", "csv", "las", "laz", "parquet"];

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Some((&first, rest)) = data.split_first() {
        common::info(EXTS[first as usize % EXTS.len()], rest);
    }
});
