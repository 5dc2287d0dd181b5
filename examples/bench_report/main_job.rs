//! The main job's figures in the report: `rotate_million --json` output saved beside the
//! report (`docs/rotate_million.jsonl`, one object per line) becomes a section of
//! benchmarks.md between two markers. It needs no criterion results, so it can be refreshed
//! alone (`bench_report --main-job-only`) after a `rotate_million` run.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::Value;

/// The file the section is made from, in the report's directory.
pub(crate) const FILE: &str = "rotate_million.jsonl";
/// Start marker of the section in benchmarks.md.
pub(crate) const BEGIN: &str = "<!-- main-job:begin -->";
/// End marker.
pub(crate) const END: &str = "<!-- main-job:end -->";

/// One line of `rotate_million --json`.
struct Row {
    method: String,
    points: u64,
    threads: u64,
    tier: String,
    validation: String,
    mpoints: f64,
    roof: f64,
    /// In-place `Strict`: the fraction of one in-place pass, the read before it left out.
    pass_roof: Option<f64>,
}

fn parse(text: &str) -> Result<Vec<Row>, String> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let v: Value =
            serde_json::from_str(line).map_err(|e| format!("{FILE} line {}: {e}", i + 1))?;
        let s = |k: &str| v[k].as_str().map(str::to_owned);
        let f = |k: &str| v[k].as_f64();
        let row = (|| {
            Some(Row {
                method: s("method")?,
                points: v["points"].as_u64()?,
                threads: v["threads"].as_u64()?,
                tier: s("tier")?,
                validation: s("validation").unwrap_or_else(|| "strict".into()),
                mpoints: f("mpoints_per_s")?,
                roof: f("roof_fraction")?,
                pass_roof: f("pass_roof_fraction"),
            })
        })();
        rows.push(row.ok_or_else(|| format!("{FILE} line {}: a field is missing", i + 1))?);
    }
    Ok(rows)
}

fn points(n: u64) -> String {
    if n >= 1_000_000 && n.is_multiple_of(1_000_000) {
        format!("{}M", n / 1_000_000)
    } else if n >= 1000 && n.is_multiple_of(1000) {
        format!("{}k", n / 1000)
    } else {
        n.to_string()
    }
}

/// The section, markers included.
fn render(rows: &[Row]) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "{BEGIN}");
    let _ = writeln!(o, "## The main job: `rotate_million`, default policy beside raw\n");
    let _ = writeln!(
        o,
        "From `{FILE}` (`cargo run --release --example rotate_million -- --json ...`, one \
         run per line group; regenerate this section with `cargo run --release --example \
         bench_report -- --main-job-only`). Each method is timed in alternating samples with \
         a pass that moves the same data (its own traffic roof); the fraction is of that roof, \
         so it holds across the machine's load. `per-point` is `rotate_points` under the \
         policy named (the default is `strict`); `per-point-raw` the unvalidated sandwich on \
         the same data. In place, `strict` must read every rotation and point before its first \
         write, so its roof is that read followed by the in-place pass; the fraction of the \
         in-place pass alone is given beside it (at most 40 / (28 + 40) = 0.59 in f32).\n"
    );
    let mut groups: Vec<(u64, u64, String)> = Vec::new();
    for r in rows {
        let key = (r.points, r.threads, r.validation.clone());
        if !groups.contains(&key) {
            groups.push(key);
        }
    }
    for (n, threads, validation) in groups {
        let g: Vec<&Row> = rows
            .iter()
            .filter(|r| r.points == n && r.threads == threads && r.validation == validation)
            .collect();
        let _ = writeln!(
            o,
            "N = {}, {threads} thread(s), per-point validation `{validation}`, tier `{}`:\n",
            points(n),
            g[0].tier
        );
        let _ = writeln!(o, "| method | Mpoints/s | fraction of its roof |");
        let _ = writeln!(o, "|---|---:|---:|");
        for r in &g {
            let pass =
                r.pass_roof.map_or(String::new(), |p| format!(" ({p:.2} of one in-place pass)"));
            let _ = writeln!(o, "| {} | {:.0} | {:.2}{pass} |", r.method, r.mpoints, r.roof);
        }
        let find = |m: &str| g.iter().find(|r| r.method == m);
        if let (Some(d), Some(raw)) = (find("per-point"), find("per-point-raw")) {
            // Both are divided by the same roof, each timed beside its own samples: the
            // quotient of the fractions holds across load changes between the two methods,
            // which a quotient of throughputs does not.
            let _ = writeln!(
                o,
                "\n`per-point` ÷ `per-point-raw`, from their fractions of the same roof: {:.2}.",
                d.roof / raw.roof
            );
        }
        o.push('\n');
    }
    let _ = writeln!(o, "{END}");
    o
}

/// Puts the section into `report` (replacing the one between the markers, or appended),
/// if `docs/rotate_million.jsonl` exists; `Ok(false)` when it does not.
pub(crate) fn refresh(out_dir: &Path, report: &Path) -> Result<bool, String> {
    let Ok(data) = std::fs::read_to_string(out_dir.join(FILE)) else {
        return Ok(false);
    };
    let block = render(&parse(&data)?);
    let text = std::fs::read_to_string(report)
        .map_err(|e| format!("cannot read {}: {e}", report.display()))?;
    let new = match (text.find(BEGIN), text.find(END)) {
        (Some(a), Some(b)) if a < b => {
            format!("{}{}{}", &text[..a], block.trim_end(), &text[b + END.len()..])
        }
        _ => format!("{}\n{}", text.trim_end_matches('\n').to_owned() + "\n", block),
    };
    super::write_whole(report, &new)?;
    Ok(true)
}
