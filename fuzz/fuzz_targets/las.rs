//! `transform_file` on arbitrary bytes named `.las`, into las and one other format.
#![no_main]

#[path = "common.rs"]
mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| common::transform("las", data));
