//! Criterion's saved estimates, read back: every `new/benchmark.json` beside a
//! `new/estimates.json` under the criterion directory becomes one [`Record`].
//!
//! Naming convention of the benches (so the report can group without guessing):
//! group = scenario; function id = `method[/tier][/<n>t]`; parameter = N (points, or
//! rotations for the composition groups).

use std::fs;
use std::path::{Path, PathBuf};

use serde_json::Value;

/// The SIMD tiers a function id may name.
pub(crate) const TIERS: [&str; 4] = ["scalar", "wide", "avx2", "avx512"];

/// One benchmark's typical time.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Record {
    /// Criterion group (the scenario).
    pub(crate) group: String,
    /// The method, with tier and thread suffixes removed.
    pub(crate) method: String,
    /// The SIMD tier, when the function id names one.
    pub(crate) tier: Option<String>,
    /// Threads (1 unless the id ends in `/<n>t`).
    pub(crate) threads: usize,
    /// The benchmark parameter: points, or rotations for composition groups.
    pub(crate) n: u64,
    /// Elements per iteration, from criterion's throughput setting.
    pub(crate) elements: Option<u64>,
    /// Time per iteration, nanoseconds: the fastest of criterion's samples (sample.json)
    /// when it is there, else criterion's median. On a shared machine other jobs only ever
    /// add time, so the fastest sample is the estimate they disturb least (the argument of
    /// Chen and Revels, "Robust benchmarking in noisy environments", 2016).
    pub(crate) ns: f64,
    /// Criterion's median time per iteration, nanoseconds.
    pub(crate) ns_median: f64,
    /// 95% confidence interval of the median, nanoseconds.
    pub(crate) ns_ci: (f64, f64),
}

impl Record {
    /// Elements per second in millions (Mpoints/s for the point groups).
    pub(crate) fn mega_per_s(&self) -> Option<f64> {
        self.elements.map(|e| e as f64 / self.ns * 1e3)
    }
}

/// Everything found, and what could not be read.
#[derive(Debug, Default)]
pub(crate) struct Measurements {
    /// Readable benchmarks, sorted by group, method, tier, threads, n.
    pub(crate) records: Vec<Record>,
    /// One line per benchmark directory that could not be used, and why.
    pub(crate) warnings: Vec<String>,
    /// When the newest estimate was written: the date of the measurement.
    pub(crate) newest: Option<std::time::SystemTime>,
}

impl Measurements {
    /// Records of one group.
    pub(crate) fn group<'a>(&'a self, group: &'a str) -> impl Iterator<Item = &'a Record> + 'a {
        self.records.iter().filter(move |r| r.group == group)
    }

    /// The record for an exact key.
    pub(crate) fn find(
        &self,
        group: &str,
        method: &str,
        tier: Option<&str>,
        threads: usize,
        n: u64,
    ) -> Option<&Record> {
        self.records.iter().find(|r| {
            r.group == group
                && r.method == method
                && r.tier.as_deref() == tier
                && r.threads == threads
                && r.n == n
        })
    }

    /// Sorted distinct values of the parameter in a group.
    pub(crate) fn sizes(&self, group: &str) -> Vec<u64> {
        let mut v: Vec<u64> = self.group(group).map(|r| r.n).collect();
        v.sort_unstable();
        v.dedup();
        v
    }
}

/// Splits a function id `method[/tier][/<n>t]` into its parts.
pub(crate) fn parse_function_id(id: &str) -> (String, Option<String>, usize) {
    let mut parts: Vec<&str> = id.split('/').collect();
    let mut threads = 1;
    if let Some(t) = parts.last().and_then(|l| l.strip_suffix('t')?.parse::<usize>().ok()) {
        threads = t;
        parts.pop();
    }
    let mut tier = None;
    if parts.len() > 1
        && let Some(last) = parts.last().filter(|l| TIERS.contains(l))
    {
        tier = Some(last.to_string());
        parts.pop();
    }
    (parts.join("/"), tier, threads)
}

/// Reads every benchmark under `dir`. A missing or unreadable directory is an error (there is
/// nothing to report); a damaged benchmark inside it is a warning (the rest is still good).
pub(crate) fn load(dir: &Path) -> Result<Measurements, String> {
    if !dir.is_dir() {
        return Err(format!(
            "no criterion results at {}: run `scripts/bench-report.sh` (or `cargo bench`) first",
            dir.display()
        ));
    }
    let mut found = Vec::new();
    walk(dir, &mut found).map_err(|e| format!("cannot read {}: {e}", dir.display()))?;
    let mut m = Measurements::default();
    for new_dir in found {
        match read_one(&new_dir) {
            Ok(r) => {
                let written =
                    fs::metadata(new_dir.join("estimates.json")).and_then(|md| md.modified());
                if let Ok(t) = written {
                    m.newest = Some(m.newest.map_or(t, |n| n.max(t)));
                }
                m.records.push(r);
            }
            Err(e) => m.warnings.push(format!("{}: {e}", new_dir.display())),
        }
    }
    // Tiers in their natural order (scalar → avx512), not alphabetically.
    let rank = |t: &Option<String>| t.as_ref().and_then(|t| TIERS.iter().position(|x| x == t));
    m.records.sort_by(|a, b| {
        (&a.group, &a.method, rank(&a.tier), a.threads, a.n).cmp(&(
            &b.group,
            &b.method,
            rank(&b.tier),
            b.threads,
            b.n,
        ))
    });
    m.warnings.sort();
    Ok(m)
}

/// Collects every directory named `new` that holds a `benchmark.json` (criterion keeps the
/// previous run in `base/` and a summary in `report/`; both are skipped).
fn walk(dir: &Path, found: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in fs::read_dir(dir)? {
        let path = entry?.path();
        if !path.is_dir() {
            continue;
        }
        if path.file_name().is_some_and(|n| n == "new") {
            if path.join("benchmark.json").is_file() {
                found.push(path);
            }
        } else {
            walk(&path, found)?;
        }
    }
    Ok(())
}

fn read_json(path: &Path) -> Result<Value, String> {
    let text = fs::read_to_string(path).map_err(|e| {
        format!("cannot read {}: {e}", path.file_name().unwrap_or_default().display())
    })?;
    serde_json::from_str(&text).map_err(|e| {
        format!("{} is not valid JSON: {e}", path.file_name().unwrap_or_default().display())
    })
}

fn read_one(new_dir: &Path) -> Result<Record, String> {
    let bench = read_json(&new_dir.join("benchmark.json"))?;
    let est = read_json(&new_dir.join("estimates.json"))?;
    let text = |key: &str| bench.get(key).and_then(Value::as_str).map(str::to_owned);
    let group = text("group_id").ok_or("benchmark.json has no group_id")?;
    let function = text("function_id").ok_or("benchmark.json has no function_id")?;
    let value = text("value_str").ok_or("benchmark.json has no value_str")?;
    let n =
        value.parse::<u64>().map_err(|_| format!("parameter {value:?} is not a whole number"))?;
    let elements = bench.pointer("/throughput/Elements").and_then(Value::as_u64);
    let median = est.get("median").ok_or("estimates.json has no median")?;
    let num = |p: &str| median.pointer(p).and_then(Value::as_f64);
    let ns = num("/point_estimate").ok_or("estimates.json median has no point_estimate")?;
    if !(ns.is_finite() && ns > 0.0) {
        return Err(format!("median time {ns} ns is not a positive number"));
    }
    let lo = num("/confidence_interval/lower_bound").unwrap_or(ns);
    let hi = num("/confidence_interval/upper_bound").unwrap_or(ns);
    let (method, tier, threads) = parse_function_id(&function);
    let fastest = fastest_sample(&new_dir.join("sample.json")).filter(|f| *f > 0.0);
    Ok(Record {
        group,
        method,
        tier,
        threads,
        n,
        elements,
        ns: fastest.unwrap_or(ns),
        ns_median: ns,
        ns_ci: (lo, hi),
    })
}

/// The fastest per-iteration time among criterion's samples, if sample.json is readable.
fn fastest_sample(path: &Path) -> Option<f64> {
    let v = read_json(path).ok()?;
    let iters = v.get("iters")?.as_array()?;
    let times = v.get("times")?.as_array()?;
    iters
        .iter()
        .zip(times)
        .filter_map(|(i, t)| Some(t.as_f64()? / i.as_f64().filter(|i| *i > 0.0)?))
        .filter(|t| t.is_finite())
        .reduce(f64::min)
}
