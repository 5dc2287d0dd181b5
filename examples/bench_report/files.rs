//! The files plot: the tables `scripts/file-throughput.sh` writes between the `files` markers
//! of benchmarks.md become `files.svg` beside it: per format, rotbatch's speed as a fraction
//! of `cat IN > OUT` and its speed-up over the Python pipeline for the same format. Made from
//! the report's own text, so the plot always shows the figures printed above it.

use std::path::Path;

use super::plots::{BarRow, draw_bars};

/// Start of the block the throughput script writes.
pub(crate) const BEGIN: &str = "<!-- files:begin -->";
/// End of that block.
pub(crate) const END: &str = "<!-- files:end -->";
/// The plot's file name, beside the report.
pub(crate) const PLOT: &str = "files.svg";

/// One format's figures from the block.
#[derive(Debug, PartialEq)]
pub(crate) struct FormatRow {
    pub(crate) format: String,
    /// rotbatch speed ÷ `cat` speed (the "of cat" column).
    pub(crate) of_cat: f64,
    /// rotbatch's speed-up over a Python pipeline on the same format, when one was timed.
    pub(crate) vs_python: Option<(String, f64)>,
}

/// The cells of a markdown table row (`| a | b |` → `["a", "b"]`).
fn cells(line: &str) -> Vec<&str> {
    let t = line.trim();
    let t = t.strip_prefix('|').unwrap_or(t);
    let t = t.strip_suffix('|').unwrap_or(t);
    t.split('|').map(str::trim).collect()
}

/// The leading number of a cell such as `5.6× faster` or `0.27 s`.
fn number(cell: &str) -> Option<f64> {
    let end = cell.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(cell.len());
    cell[..end].parse().ok()
}

/// Reads the formats table and the Python table of the block in `report`.
pub(crate) fn parse(report: &str) -> Result<Vec<FormatRow>, String> {
    let (Some(a), Some(b)) = (report.find(BEGIN), report.find(END)) else {
        return Err(format!("no {BEGIN} … {END} block (run scripts/file-throughput.sh first)"));
    };
    let block = &report[a..b];
    let mut rows: Vec<FormatRow> = Vec::new();
    let mut python: Vec<(String, f64)> = Vec::new();
    let mut header: Vec<String> = Vec::new();
    for line in block.lines().map(str::trim) {
        if !line.starts_with('|') {
            header.clear();
            continue;
        }
        let c = cells(line);
        if c.iter().all(|s| s.chars().all(|ch| matches!(ch, '-' | ':'))) {
            continue;
        }
        if header.is_empty() {
            header = c.iter().map(|s| s.to_string()).collect();
            continue;
        }
        let col = |name: &str| header.iter().position(|h| h == name);
        if let (Some(f), Some(k)) = (col("format"), col("of cat")) {
            let of_cat = number(c.get(k).copied().unwrap_or(""))
                .ok_or_else(|| format!("files block: no ratio in {line:?}"))?;
            rows.push(FormatRow { format: c[f].to_string(), of_cat, vs_python: None });
        } else if let (Some(j), Some(k)) = (col("the same job in Python"), col("rotbatch is")) {
            let x = number(c.get(k).copied().unwrap_or(""))
                .ok_or_else(|| format!("files block: no speed-up in {line:?}"))?;
            python.push((c[j].to_string(), x));
        }
    }
    if rows.is_empty() {
        return Err("files block: no format table".into());
    }
    // A pipeline belongs to the format its label ends with (`laspy + numpy, LAS`); the
    // slowest peer per format is not the fair one, so the first listed (the usual script)
    // is taken.
    for r in &mut rows {
        r.vs_python = python
            .iter()
            .find(|(job, _)| job.rsplit(',').next().is_some_and(|f| f.trim() == r.format))
            .cloned();
    }
    Ok(rows)
}

/// Draws `files.svg` in `out_dir` from the block in `report`; returns the plot's path.
pub(crate) fn plot(report: &Path, out_dir: &Path) -> Result<std::path::PathBuf, String> {
    let text = std::fs::read_to_string(report)
        .map_err(|e| format!("reading {}: {e}", report.display()))?;
    let rows = parse(&text)?;
    let bars: Vec<BarRow> = rows
        .iter()
        .map(|r| BarRow {
            name: match &r.vs_python {
                Some((job, _)) => format!(
                    "{} (vs {})",
                    r.format,
                    job.rsplit_once(',').map_or(job.as_str(), |p| p.0).replace('`', "")
                ),
                None => r.format.clone(),
            },
            // `cat` copies LAZ's compressed bytes: no bar against it for a codec-bound format.
            values: vec![
                (r.format != "LAZ").then_some(r.of_cat),
                r.vs_python.as_ref().map(|p| p.1),
            ],
        })
        .collect();
    let path = out_dir.join(PLOT);
    draw_bars(
        &path,
        "Whole files, 10M points: rotbatch rotate against a copy and against Python",
        "ratio (log scale; 1 = as fast as the reference)",
        &[
            "speed ÷ speed of cat IN > OUT".to_string(),
            "speed-up over the Python pipeline".to_string(),
        ],
        &bars,
    )?;
    Ok(path)
}
