//! What the report says about where it was measured: CPU, SIMD features, toolchain, crate
//! versions (from Cargo.lock) and dates.

use std::path::Path;
use std::process::Command;
use std::time::{SystemTime, UNIX_EPOCH};

/// The machine and build the figures come from.
#[derive(Clone, Debug, Default)]
pub(crate) struct SystemInfo {
    /// `model name` from /proc/cpuinfo.
    pub(crate) cpu: String,
    /// Logical CPUs.
    pub(crate) cores: usize,
    /// SIMD features the host has, as the detection macro reports them.
    pub(crate) features: Vec<&'static str>,
    /// The widest tier this host can run, as the dispatch layer names it.
    pub(crate) tier: String,
    /// `rustc --version`.
    pub(crate) rustc: String,
    /// (crate, version) of the crates compared, from rotbatch's edges in Cargo.lock.
    pub(crate) crates: Vec<(String, String)>,
    /// When the report was generated, UTC.
    pub(crate) generated: String,
}

/// Gathers everything; each piece that cannot be found says "unknown" instead of failing.
pub(crate) fn gather(manifest_dir: &Path) -> SystemInfo {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let features = simd_features();
    // The tier the engine runs when nothing forces one (ROTBATCH_TIER is honoured by the
    // benches; the report says which tier that variable named, if any).
    let tier = match std::env::var(rotbatch::dispatch::TIER_ENV) {
        Ok(v) if !v.trim().is_empty() => {
            let env = rotbatch::dispatch::TIER_ENV;
            format!("{} ({env}={v} forced the benches' tier)", rotbatch::Tier::best())
        }
        _ => rotbatch::Tier::best().name().to_owned(),
    };
    let rustc = Command::new(std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into()))
        .arg("--version")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into());
    let lock = std::fs::read_to_string(manifest_dir.join("Cargo.lock")).unwrap_or_default();
    let crates = crate_versions(&lock);
    SystemInfo { cpu, cores, features, tier, rustc, crates, generated: utc_now() }
}

fn simd_features() -> Vec<&'static str> {
    #[allow(unused_mut)]
    let mut v = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("sse4.1") {
            v.push("sse4.1");
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            v.push("avx2");
        }
        if std::arch::is_x86_feature_detected!("fma") {
            v.push("fma");
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            v.push("avx512f");
        }
    }
    #[cfg(target_arch = "aarch64")]
    v.push("neon");
    v
}

/// The crates compared, at the versions the benchmarks link: rotbatch's own version and the
/// versions its dependency edges in Cargo.lock name. Other versions in the lock file are not
/// part of the figures (nalgebra locks four older glams for its optional conversions), with
/// one exception that is: ultraviolet's x8 types are built on its own `wide`, so that edge is
/// shown beside the crate.
pub(crate) fn crate_versions(lock: &str) -> Vec<(String, String)> {
    let packages = lock_packages(lock);
    let own = packages.iter().find(|p| p.0 == "rotbatch");
    let edge = |from: Option<&(String, String, Vec<String>)>, name: &str| -> Option<String> {
        let from = from?;
        from.2.iter().find_map(|d| {
            let (n, v) = d.split_once(' ').unwrap_or((d.as_str(), ""));
            if n != name {
                return None;
            }
            if !v.is_empty() {
                return Some(v.to_owned());
            }
            // An edge without a version: the lock holds exactly one package of that name.
            packages.iter().find(|p| p.0 == name).map(|p| p.1.clone())
        })
    };
    let mut out =
        vec![("rotbatch".to_owned(), own.map_or_else(|| "unknown".to_owned(), |p| p.1.clone()))];
    for name in ["glam", "nalgebra", "ultraviolet", "wide", "rayon", "criterion"] {
        let mut v = edge(own, name).unwrap_or_else(|| "unknown".into());
        if name == "ultraviolet" {
            let uv = packages.iter().find(|p| p.0 == "ultraviolet" && p.1 == v);
            if let Some(w) = edge(uv, "wide") {
                v = format!("{v} (on wide {w})");
            }
        }
        out.push((name.to_owned(), v));
    }
    out
}

/// (name, version, dependency edges) of every `[[package]]` in a Cargo.lock.
fn lock_packages(lock: &str) -> Vec<(String, String, Vec<String>)> {
    let mut out: Vec<(String, String, Vec<String>)> = Vec::new();
    let mut in_deps = false;
    for line in lock.lines().map(str::trim) {
        let quoted = |l: &str| l.split('"').nth(1).map(str::to_owned);
        if line == "[[package]]" {
            out.push(Default::default());
            in_deps = false;
        } else if let Some(p) = out.last_mut() {
            if let Some(v) = line.strip_prefix("name = ").and_then(quoted) {
                p.0 = v;
            } else if let Some(v) = line.strip_prefix("version = ").and_then(quoted) {
                p.1 = v;
            } else if line.starts_with("dependencies = [") {
                in_deps = true;
            } else if in_deps && line.starts_with(']') {
                in_deps = false;
            } else if in_deps && let Some(d) = quoted(line) {
                p.2.push(d);
            }
        }
    }
    out
}

/// `SystemTime` as `YYYY-MM-DD HH:MM UTC`.
pub(crate) fn format_utc(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Days since 1970-01-01 to a civil date (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02} UTC", rem / 3600, rem % 3600 / 60)
}

fn utc_now() -> String {
    format_utc(SystemTime::now())
}
