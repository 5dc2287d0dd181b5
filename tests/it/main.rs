//! The one integration-test binary (each `tests/*.rs` would be a separate link).

mod align;
#[cfg(feature = "arrow")]
mod arrow;
mod batch;
mod bench_report;
mod cli;
mod engine;
mod fuzz_regressions;
mod icp;
mod io_cloud;
mod io_files;
mod io_formats;
#[cfg(feature = "parquet")]
mod io_parquet;
mod paper;
mod rotation_props;
