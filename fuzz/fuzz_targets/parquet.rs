//! `transform_file` on arbitrary bytes named `.parquet`: the same-format rewrite (footer,
//! column chunks, pages, codecs, the parallel column tasks) and a conversion to one other
//! format, then `info` (the neutral-model reader).
#![no_main]

#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| common::transform("parquet", data));
