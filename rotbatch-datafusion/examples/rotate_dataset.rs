//! Rotates a partitioned Parquet dataset larger than the memory the query may use, with
//! SQL, streaming the result to Parquet, then checks every output row against the rotbatch
//! engine called directly.
//!
//! ```sh
//! cargo run --release -p rotbatch-datafusion --example rotate_dataset -- \
//!     --rows 30000000 --files 12 --memory-limit 256M
//! ```
//!
//! The dataset (columns `id`, `x`, `y`, `z`, float64, the coordinates a hash of `id`) is
//! written under `--dir` (a temporary directory by default) unless it is already there;
//! the query runs with a `RuntimeEnv` memory pool of `--memory-limit` bytes. Reported:
//! rows/s of the query with its Parquet output, the dataset's size on disk, and the peak
//! resident memory of the query and check (VmHWM, reset after the dataset is written).

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use datafusion::arrow::array::{ArrayRef, AsArray, Float64Array, Int64Array, RecordBatch};
use datafusion::arrow::datatypes::{DataType, Field, Float64Type, Int64Type, Schema};
use datafusion::dataframe::DataFrameWriteOptions;
use datafusion::error::{DataFusionError, Result};
use datafusion::execution::runtime_env::RuntimeEnvBuilder;
use datafusion::parquet::arrow::ArrowWriter;
use datafusion::parquet::file::properties::WriterProperties;
use datafusion::prelude::{ParquetReadOptions, SessionConfig, SessionContext};
use futures::StreamExt;
use rotbatch::{DRotation, Engine, EulerSeq, SoaMut, SoaRef, ToMatrix3};

const SEQ: &str = "ZYX";
const ANGLES: [f64; 3] = [30.0, 20.0, 10.0];

struct Args {
    dir: Option<PathBuf>,
    rows: usize,
    files: usize,
    memory_limit: usize,
    partitions: usize,
}

fn usage() -> ! {
    eprintln!(
        "usage: rotate_dataset [--dir DIR] [--rows N] [--files K] [--memory-limit BYTES[K|M|G]] \
         [--target-partitions P]"
    );
    std::process::exit(2)
}

fn parse_bytes(s: &str) -> Option<usize> {
    let (num, mult) = match s.chars().last()? {
        'K' | 'k' => (&s[..s.len() - 1], 1 << 10),
        'M' | 'm' => (&s[..s.len() - 1], 1 << 20),
        'G' | 'g' => (&s[..s.len() - 1], 1 << 30),
        _ => (s, 1),
    };
    num.parse::<usize>().ok().map(|n| n * mult)
}

fn parse_args() -> Args {
    let mut a = Args {
        dir: None,
        rows: 30_000_000,
        files: 12,
        memory_limit: 256 << 20,
        partitions: std::thread::available_parallelism().map_or(2, |n| n.get()),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().unwrap_or_else(|| usage());
        let bad = || -> ! {
            eprintln!("{flag}: cannot read {value:?}");
            usage()
        };
        match flag.as_str() {
            "--dir" => a.dir = Some(PathBuf::from(&value)),
            "--rows" => a.rows = value.replace('_', "").parse().unwrap_or_else(|_| bad()),
            "--files" => a.files = value.parse().ok().filter(|&k| k > 0).unwrap_or_else(|| bad()),
            "--memory-limit" => a.memory_limit = parse_bytes(&value).unwrap_or_else(|| bad()),
            "--target-partitions" => {
                a.partitions = value.parse().ok().filter(|&k| k > 0).unwrap_or_else(|| bad())
            }
            _ => usage(),
        }
    }
    a
}

/// The point with this id: three splitmix64 hashes scaled to ±1000, so the check can
/// recompute any row from its id alone, in any order.
fn point(id: i64) -> [f64; 3] {
    let h = |k: u64| {
        let mut z = (id as u64).wrapping_mul(3).wrapping_add(k).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2000.0 - 1000.0
    };
    [h(0), h(1), h(2)]
}

fn columns(ids: &[i64]) -> [Vec<f64>; 3] {
    let mut out = [
        Vec::with_capacity(ids.len()),
        Vec::with_capacity(ids.len()),
        Vec::with_capacity(ids.len()),
    ];
    for &id in ids {
        let p = point(id);
        for k in 0..3 {
            out[k].push(p[k]);
        }
    }
    out
}

/// Writes `files` Parquet files of consecutive ids, in batches of 64k rows (bounded memory).
fn write_dataset(dir: &Path, rows: usize, files: usize) -> Result<()> {
    let marker = dir.join(format!("_complete_{rows}_{files}"));
    if marker.exists() {
        return Ok(());
    }
    fs::create_dir_all(dir)?;
    let schema = Arc::new(Schema::new(vec![
        Field::new("id", DataType::Int64, false),
        Field::new("x", DataType::Float64, false),
        Field::new("y", DataType::Float64, false),
        Field::new("z", DataType::Float64, false),
    ]));
    let per_file = rows.div_ceil(files);
    for f in 0..files {
        let (start, end) = (f * per_file, ((f + 1) * per_file).min(rows));
        let props =
            WriterProperties::builder().set_max_row_group_row_count(Some(256 * 1024)).build();
        let file = File::create(dir.join(format!("part-{f:03}.parquet")))?;
        let mut w = ArrowWriter::try_new(file, schema.clone(), Some(props))?;
        let mut s = start;
        while s < end {
            let e = (s + 65_536).min(end);
            let ids: Vec<i64> = (s as i64..e as i64).collect();
            let [x, y, z] = columns(&ids);
            let cols: Vec<ArrayRef> = vec![
                Arc::new(Int64Array::from(ids)),
                Arc::new(Float64Array::from(x)),
                Arc::new(Float64Array::from(y)),
                Arc::new(Float64Array::from(z)),
            ];
            w.write(&RecordBatch::try_new(schema.clone(), cols)?)?;
            s = e;
        }
        w.close()?;
    }
    File::create(marker)?;
    Ok(())
}

fn dir_bytes(dir: &Path) -> u64 {
    let mut total = 0;
    for e in fs::read_dir(dir).into_iter().flatten().flatten() {
        let m = e.metadata().ok();
        match m {
            Some(m) if m.is_dir() => total += dir_bytes(&e.path()),
            Some(m) => total += m.len(),
            None => {}
        }
    }
    total
}

/// A `Vm…:` line of /proc/self/status (VmHWM the peak resident set, VmRSS the current), in
/// bytes.
fn status_bytes(key: &str) -> Option<u64> {
    let s = fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kb| kb * 1024)
}

fn peak_rss() -> Option<u64> {
    status_bytes("VmHWM:")
}

/// Resets VmHWM to the current resident set (Linux: `5` in /proc/self/clear_refs), so the
/// figure reported is the query's, not the dataset generation's.
fn reset_peak_rss() -> bool {
    fs::write("/proc/self/clear_refs", "5").is_ok()
}

fn mib(b: u64) -> f64 {
    b as f64 / (1u64 << 20) as f64
}

/// Reads the output back batch by batch and compares each row with the engine applied
/// directly to the point its id stands for. Returns the number of rows.
async fn check(ctx: &SessionContext, out: &Path, rows: usize, m: &[f64; 9]) -> Result<usize> {
    let engine = Engine::new().map_err(|e| DataFusionError::Execution(e.to_string()))?;
    let mut seen = vec![false; rows];
    let mut count = 0;
    let mut stream = ctx
        .read_parquet(out.to_str().unwrap(), ParquetReadOptions::default())
        .await?
        .execute_stream()
        .await?;
    while let Some(batch) = stream.next().await {
        let batch = batch?;
        let ids = batch.column_by_name("id").unwrap().as_primitive::<Int64Type>().values();
        let got =
            ["x", "y", "z"].map(|k| batch.column_by_name(k).unwrap().as_primitive::<Float64Type>());
        let src = columns(ids);
        let n = ids.len();
        let [mut x, mut y, mut z] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        engine
            .par_matrix(
                m,
                SoaRef::new(&src[0], &src[1], &src[2]).unwrap(),
                SoaMut::new(&mut x, &mut y, &mut z).unwrap(),
            )
            .map_err(|e| DataFusionError::Execution(e.to_string()))?;
        for (i, &id) in ids.iter().enumerate() {
            let want = [x[i], y[i], z[i]];
            let have = [got[0].value(i), got[1].value(i), got[2].value(i)];
            if want != have {
                return Err(DataFusionError::Execution(format!(
                    "row id {id}: got {have:?}, expected {want:?}"
                )));
            }
            let slot = usize::try_from(id).ok().and_then(|k| seen.get_mut(k));
            match slot {
                Some(s) if !*s => *s = true,
                _ => {
                    return Err(DataFusionError::Execution(format!(
                        "row id {id} unexpected or repeated"
                    )));
                }
            }
        }
        count += n;
    }
    if count != rows {
        return Err(DataFusionError::Execution(format!(
            "{count} rows in the output, expected {rows}"
        )));
    }
    Ok(count)
}

#[tokio::main]
async fn main() -> Result<()> {
    let a = parse_args();
    let tmp = tempfile::tempdir()?;
    let root = a.dir.clone().unwrap_or_else(|| tmp.path().to_path_buf());
    let input = root.join("in");
    let output = root.join("out");
    let t = Instant::now();
    write_dataset(&input, a.rows, a.files)?;
    let input_bytes = dir_bytes(&input);
    println!(
        "dataset: {} rows, {} files, {:.0} MiB on disk ({:.1} s to write or find)",
        a.rows,
        a.files,
        mib(input_bytes),
        t.elapsed().as_secs_f64()
    );
    if output.exists() {
        fs::remove_dir_all(&output)?;
    }
    fs::create_dir_all(&output)?;
    let reset = reset_peak_rss();
    let base_rss = status_bytes("VmRSS:");

    let runtime = RuntimeEnvBuilder::new().with_memory_limit(a.memory_limit, 1.0).build_arc()?;
    let mut config = SessionConfig::new().with_target_partitions(a.partitions);
    // The Parquet sink holds, in the pool, the row group it is encoding for each output file
    // it writes in parallel (at least `minimum_parallel_output_files`, 4): the row groups
    // are sized so that those fit in half the limit at 32 bytes a row. Dictionary encoding
    // is off: it never pays on measured coordinates and its buffers (up to 1 MiB a column)
    // would not fit in a small limit.
    let parquet = &mut config.options_mut().execution;
    let in_flight = usize::from(parquet.minimum_parallel_output_files).max(a.partitions);
    let row_group = (a.memory_limit / 2 / in_flight / 32).clamp(1024, 1 << 20);
    parquet.parquet.max_row_group_size = row_group;
    parquet.parquet.dictionary_enabled = Some(false);
    let ctx = SessionContext::new_with_config_rt(config, runtime);
    rotbatch_datafusion::register(&ctx)?;
    ctx.register_parquet("points", input.to_str().unwrap(), ParquetReadOptions::default()).await?;

    let [a1, a2, a3] = ANGLES;
    let sql = format!(
        "SELECT id, get_field(p, 'x') AS x, get_field(p, 'y') AS y, get_field(p, 'z') AS z \
         FROM (SELECT id, rotate_xyz(x, y, z, '{SEQ}', {a1}, {a2}, {a3}) AS p FROM points)"
    );
    let t = Instant::now();
    let df = ctx.sql(&sql).await?;
    df.write_parquet(output.to_str().unwrap(), DataFrameWriteOptions::new(), None).await?;
    let query_s = t.elapsed().as_secs_f64();
    let query_peak = peak_rss();

    let seq: EulerSeq =
        SEQ.parse().map_err(|e: rotbatch::Error| DataFusionError::Execution(e.to_string()))?;
    let m = DRotation::from_euler_degrees(seq, ANGLES)
        .map_err(|e| DataFusionError::Execution(e.to_string()))?
        .to_matrix3();
    let t = Instant::now();
    let checked = check(&ctx, &output, a.rows, &m).await?;
    let check_s = t.elapsed().as_secs_f64();

    println!(
        "query: SELECT rotate_xyz(...) to Parquet, {} partitions, memory limit {:.0} MiB \
         (output row groups of {row_group} rows): {:.2} s, {:.2} Mrows/s",
        a.partitions,
        mib(a.memory_limit as u64),
        query_s,
        a.rows as f64 / query_s / 1e6
    );
    println!("check: {checked} rows equal to the engine's direct result ({check_s:.2} s)");
    match (query_peak, peak_rss()) {
        (Some(q), Some(all)) => println!(
            "peak RSS (VmHWM{}): {:.0} MiB during the query (from {:.0} MiB before it), {:.0} MiB \
             with the check; dataset {:.0} MiB on disk, {:.0} MiB as f64 columns",
            if reset {
                ", reset after writing the dataset"
            } else {
                ", including the dataset's writing"
            },
            mib(q),
            mib(base_rss.unwrap_or(0)),
            mib(all),
            mib(input_bytes),
            mib(a.rows as u64 * 32)
        ),
        _ => println!("peak RSS: /proc/self/status not readable on this system"),
    }
    Ok(())
}
