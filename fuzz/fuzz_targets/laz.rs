//! `transform_file` on arbitrary bytes named `.laz`, into laz and one other format.
#![no_main]

#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| common::transform("laz", data));
