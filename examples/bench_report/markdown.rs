//! docs/benchmarks.md: tables and prose built from the measurements. Every number in the
//! text comes from the data; a figure that was not measured is said to be missing.

use std::fmt::Write as _;

use super::accuracy::{DriftPoint, ErrorStat, Sizes};
use super::data::{Measurements, Record};
use super::system::SystemInfo;

/// Every group the report expects, and what it needs to exist.
pub(crate) const EXPECTED: [(&str, &str); 11] = [
    ("peers", "benches/peers.rs"),
    ("roof", "benches/peers.rs"),
    ("f64", "benches/peers.rs"),
    ("compose", "benches/compose.rs"),
    ("convert", "benches/compose.rs"),
    ("renormalize", "benches/compose.rs"),
    ("axis", "benches/paper.rs"),
    ("euler", "benches/paper.rs"),
    ("per_point", "benches/paper.rs"),
    ("layout", "benches/paper.rs"),
    ("affine", "benches/paper.rs"),
];

/// (group, matrix method, quaternion method, scenario) for the matrix ÷ quaternion table.
pub(crate) const PAIRS: [(&str, &str, &str, &str); 23] = [
    ("axis", "matrix", "quaternion", "about z: eq. 3 vs eq. 20"),
    ("axis", "matrix_about_x", "quaternion_about_x", "about x: eq. 5 vs eq. 22"),
    ("axis", "matrix_about_y", "quaternion_about_y", "about y: eq. 4 vs eq. 21"),
    ("euler", "fused_matrix", "quat_sandwich", "Euler: fused T (eq. 7) vs sandwich (eq. 24)"),
    ("euler", "three_axis_passes", "quat_sandwich", "Euler: three axis passes vs sandwich"),
    ("euler", "quat_to_matrix", "quat_sandwich", "Euler: eq. 26 then matrix vs sandwich"),
    ("per_point", "materialized_matrices", "sandwich", "per-point: nine matrix arrays vs sandwich"),
    ("per_point", "matrix_in_register", "sandwich", "per-point: matrix in registers vs sandwich"),
    ("peers", "rotbatch_matrix", "rotbatch_quat", "rotbatch"),
    ("peers", "scalar_soa_matrix", "scalar_soa_quat", "plain SoA loop"),
    ("peers", "glam_mat3", "glam_quat", "glam Mat3 vs Quat"),
    ("peers", "nalgebra_rotation3", "nalgebra_unit_quaternion", "nalgebra"),
    ("peers", "ultraviolet_mat3x8", "ultraviolet_rotor3x8", "ultraviolet x8"),
    ("affine", "rotbatch_matrix", "rotbatch_quat", "general rotation T: matrix vs sandwich"),
    ("f64", "rotbatch_matrix", "rotbatch_quat", "f64: rotbatch"),
    ("f64", "scalar_soa_matrix", "scalar_soa_quat", "f64: plain SoA loop"),
    ("f64", "glam_dmat3", "glam_dquat", "f64: glam DMat3 vs DQuat"),
    ("f64", "nalgebra_rotation3", "nalgebra_unit_quaternion", "f64: nalgebra"),
    ("compose", "matrix_product", "quat_product", "fold k rotations: eq. 6 vs eq. 11"),
    ("compose", "glam_mat3", "glam_quat", "fold k rotations, glam"),
    ("convert", "euler_to_matrix", "euler_to_quat", "Euler → matrix vs → quaternion"),
    ("renormalize", "matrix_gram_schmidt", "quat_normalize", "re-normalization"),
    ("renormalize", "matrix_compose_step", "quat_compose_step", "one composition step"),
];

/// The peers that rotbatch is divided by.
const PEERS: [&str; 8] = [
    "scalar_soa_matrix",
    "scalar_soa_quat",
    "glam_mat3",
    "glam_quat",
    "nalgebra_rotation3",
    "nalgebra_unit_quaternion",
    "ultraviolet_mat3x8",
    "ultraviolet_rotor3x8",
];

/// The f64 peers besides those of [`PEERS`] (which f64 shares where the names agree).
const PEERS_F64: [&str; 2] = ["glam_dmat3", "glam_dquat"];

/// The gimbal-lock figures.
pub(crate) struct Gimbal {
    /// (pitch in degrees, Euler smallest singular value, quaternion smallest singular value).
    pub(crate) rows: Vec<(f64, f64, f64)>,
    /// Step of α and γ in the degenerate direction at β = 90°, radians.
    pub(crate) delta: f64,
    /// Largest change of any matrix entry for that step.
    pub(crate) change: f64,
}

/// Everything the report is built from.
pub(crate) struct Inputs<'a> {
    /// The criterion measurements.
    pub(crate) m: &'a Measurements,
    /// Machine and build.
    pub(crate) sys: &'a SystemInfo,
    /// Date of the measurement (newest estimate), if known.
    pub(crate) measured: Option<String>,
    /// Error of every method against f64.
    pub(crate) accuracy: &'a [ErrorStat],
    /// Drift checkpoints.
    pub(crate) drift: &'a [DriftPoint],
    /// Sizes of the computed experiments.
    pub(crate) sizes: Sizes,
    /// Gimbal lock.
    pub(crate) gimbal: &'a Gimbal,
    /// (file name, caption) of each figure written.
    pub(crate) figures: &'a [(String, String)],
    /// Bytes of one rotation: (representation, bytes).
    pub(crate) memory: &'a [(&'static str, usize)],
}

/// Display name of a method.
pub(crate) fn label(method: &str) -> String {
    let known = [
        ("scalar_soa_matrix", "plain SoA loop, matrix"),
        ("scalar_soa_quat", "plain SoA loop, quaternion"),
        ("glam_mat3", "glam Mat3"),
        ("glam_quat", "glam Quat"),
        ("nalgebra_rotation3", "nalgebra Rotation3"),
        ("nalgebra_unit_quaternion", "nalgebra UnitQuaternion"),
        ("ultraviolet_mat3x8", "ultraviolet Mat3x8"),
        ("ultraviolet_rotor3x8", "ultraviolet Rotor3x8"),
        ("rotbatch_matrix", "rotbatch matrix"),
        ("rotbatch_quat", "rotbatch quaternion"),
        ("rotbatch_affine", "rotbatch fused affine 3×4 (rotation, scale, translation)"),
        ("rotbatch_affine_t0", "rotbatch fused affine 3×4 (rotation, t = 0)"),
        ("glam_dmat3", "glam DMat3"),
        ("glam_dquat", "glam DQuat"),
        ("chain_fused", "chain Rx, Ry, Rz, translate: composed, one 3×4 pass"),
        ("chain_four_passes", "chain Rx, Ry, Rz, translate: four passes"),
        ("per_point_sandwich", "rotbatch per-point sandwich"),
        ("per_point_matrix_in_register", "rotbatch per-point matrix in registers"),
        ("copy", "memory roof: copy"),
        ("in_place", "memory roof: in place"),
        ("matrix_product", "3×3 matrix product (eq. 6)"),
        ("quat_to_matrix_eq26", "quaternion → matrix (eq. 26)"),
        ("euler_to_matrix", "Euler → matrix (eq. 7)"),
        ("euler_to_quat", "Euler → quaternion (eq. 25)"),
        ("rotbatch_from_euler", "rotbatch Rotation::from_euler (\"ZYX\")"),
        ("rotbatch_rotation", "rotbatch Rotation product (re-normalizes)"),
        ("matrix_gram_schmidt", "matrix re-normalization (Gram–Schmidt)"),
        ("quat_normalize", "quaternion re-normalization (q/‖q‖)"),
        ("matrix_compose_step", "matrix composition step"),
        ("quat_compose_step", "quaternion composition step"),
        ("quat_product", "quaternion product (eq. 11)"),
        ("quat_sandwich", "quaternion sandwich (eq. 24)"),
        ("quat_to_matrix", "quaternion → matrix (eq. 26), matrix kernel"),
        ("fused_matrix", "fused matrix T (eq. 7)"),
        ("three_axis_passes", "three axis passes (eqs. 3–5)"),
        ("matrix", "matrix about z (eq. 3)"),
        ("quaternion", "quaternion operator about z (eq. 20)"),
        ("matrix_about_x", "matrix about x (eq. 5)"),
        ("quaternion_about_x", "quaternion operator about x (eq. 22)"),
        ("matrix_about_y", "matrix about y (eq. 4)"),
        ("quaternion_about_y", "quaternion operator about y (eq. 21)"),
        ("copy_engine", "memory roof: rotbatch copy"),
        ("roof_copy", "memory roof: rotbatch copy, this group"),
        ("roof_copy_after", "memory roof: rotbatch copy, this group, after the methods"),
        ("roof_in_place", "memory roof: in place, this group"),
        (
            "roof_quat_traffic",
            "memory roof: per-point traffic (quaternion and point in, point out)",
        ),
        ("roof_quat_traffic_after", "memory roof: per-point traffic, after the methods"),
    ];
    known.iter().find(|k| k.0 == method).map_or_else(|| method.replace('_', " "), |k| k.1.into())
}

pub(crate) fn row_label(r: &Record) -> String {
    let mut s = label(&r.method);
    if let Some(t) = &r.tier {
        let _ = write!(s, " [{t}]");
    }
    if r.threads != 1 {
        let _ = write!(s, ", {} threads", r.threads);
    }
    s
}

/// Mpoints/s (or million rotations/s) with sensible digits.
pub(crate) fn rate(v: f64) -> String {
    if v >= 100.0 {
        format!("{v:.0}")
    } else if v >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

pub(crate) fn size(n: u64) -> String {
    match n {
        n if n >= 1_000_000 && n % 1_000_000 == 0 => format!("{}M", n / 1_000_000),
        n if n >= 1_000 && n % 1_000 == 0 => format!("{}k", n / 1_000),
        n => n.to_string(),
    }
}

fn ns(v: f64) -> String {
    if v >= 1e6 {
        format!("{:.2} ms", v / 1e6)
    } else if v >= 1e3 {
        format!("{:.2} µs", v / 1e3)
    } else {
        format!("{v:.2} ns")
    }
}

fn sci(v: f64) -> String {
    if v == 0.0 { "0".into() } else { format!("{v:.2e}") }
}

/// The memory roof for `r`: the best copy (or in-place) rate at the same N with at most as
/// many threads, Mpoints/s.
pub(crate) fn roof(m: &Measurements, r: &Record) -> Option<f64> {
    // Every copy the run measured (the plain one and the engine's, which may stream) counts:
    // the roof is the best of them.
    // A roof measured in the method's own group (`roof_*`, right before the methods) beats
    // one measured minutes earlier: on a shared machine the load changes in between.
    let in_place = r.method.contains("in_place");
    let fits = |x: &&Record| {
        x.method.contains("in_place") == in_place && x.n == r.n && x.threads <= r.threads
    };
    let best = |it: &mut dyn Iterator<Item = &Record>| {
        it.filter_map(Record::mega_per_s)
            .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.max(v))))
    };
    // Per-point methods also read a quaternion a point: their own traffic roof, when the run
    // measured it, is the one they are a fraction of.
    if r.group == "per_point" && !r.method.starts_with("roof_") {
        let own = |x: &&Record| x.method.starts_with(PER_POINT_ROOF);
        if let Some(v) = best(&mut m.group("per_point").filter(own).filter(fits)) {
            return Some(v);
        }
    }
    let copy = |x: &&Record| x.method.starts_with("roof_") && !x.method.starts_with(PER_POINT_ROOF);
    best(&mut m.group(&r.group).filter(copy).filter(fits))
        .or_else(|| best(&mut m.group("roof").filter(fits)))
}

/// Function-id prefix of the per-point traffic roof in the `per_point` group.
pub(crate) const PER_POINT_ROOF: &str = "roof_quat_traffic";

/// Every matrix ÷ quaternion time ratio: (scenario label with tier and threads, n, ratio).
pub(crate) fn ratios(m: &Measurements) -> Vec<(String, u64, f64)> {
    ratios_where(m, |_| true)
}

/// The ratios of point groups only (one rotation or many, applied to N points).
pub(crate) fn point_ratios(m: &Measurements) -> Vec<(String, u64, f64)> {
    ratios_where(m, |g| POINT_GROUPS.contains(&g))
}

/// Groups whose throughput counts points (the others count rotations).
pub(crate) const POINT_GROUPS: [&str; 8] =
    ["peers", "roof", "axis", "euler", "per_point", "layout", "affine", "f64"];

fn ratios_where(m: &Measurements, keep: impl Fn(&str) -> bool) -> Vec<(String, u64, f64)> {
    let mut out = Vec::new();
    for (group, mat, quat, scenario) in PAIRS.into_iter().filter(|p| keep(p.0)) {
        for r in m.group(group).filter(|r| r.method == mat) {
            if let Some(q) = m.find(group, quat, r.tier.as_deref(), r.threads, r.n) {
                let mut name = scenario.to_string();
                if let Some(t) = &r.tier {
                    let _ = write!(name, " [{t}]");
                }
                if r.threads != 1 {
                    let _ = write!(name, ", {} threads", r.threads);
                }
                out.push((name, r.n, r.ns / q.ns));
            }
        }
    }
    out
}

fn table(out: &mut String, head: &[String], rows: &[Vec<String>]) {
    let _ = writeln!(out, "| {} |", head.join(" | "));
    let _ = writeln!(
        out,
        "|{}",
        head.iter()
            .enumerate()
            .map(|(i, _)| if i == 0 { "---|" } else { "---:|" })
            .collect::<String>()
    );
    for r in rows {
        let _ = writeln!(out, "| {} |", r.join(" | "));
    }
    out.push('\n');
}

/// A table of one group: one row per method/tier/threads, one column per N.
fn group_table(out: &mut String, m: &Measurements, group: &str, points: bool) {
    let sizes = m.sizes(group);
    let mut keys: Vec<(String, Option<String>, usize)> = Vec::new();
    for r in m.group(group) {
        let k = (r.method.clone(), r.tier.clone(), r.threads);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    // rotbatch first, the roofs last, everything else in between (stable: tiers stay in order).
    keys.sort_by_key(|k| match &k.0 {
        m if m.starts_with("rotbatch") => 0,
        m if m.starts_with("roof_") => 2,
        _ => 1,
    });
    let unit = if points { "N" } else { "k / count" };
    let mut head = vec![format!("method \\ {unit}")];
    head.extend(sizes.iter().map(|&n| size(n)));
    let mut rows = Vec::new();
    for (method, tier, threads) in keys {
        let mut row = Vec::new();
        for &n in &sizes {
            let cell = m.find(group, &method, tier.as_deref(), threads, n).map(|r| {
                let v = r.mega_per_s();
                match (points, v, roof(m, r)) {
                    (true, Some(v), Some(roof))
                        if group != "roof" && !r.method.starts_with("roof_") =>
                    {
                        format!("{} ({:.0}%)", rate(v), 100.0 * v / roof)
                    }
                    (true, Some(v), _) => rate(v),
                    // Rotation groups: time per rotation reads better than a rate.
                    (false, _, _) => ns(r.ns / r.elements.unwrap_or(1).max(1) as f64),
                    (true, None, _) => ns(r.ns),
                }
            });
            row.push(cell.unwrap_or_else(|| "–".into()));
        }
        if let Some(r) = m.find(group, &method, tier.as_deref(), threads, sizes[0]).or_else(|| {
            m.group(group).find(|r| r.method == method && r.tier == tier && r.threads == threads)
        }) {
            row.insert(0, row_label(r));
        }
        rows.push(row);
    }
    table(out, &head, &rows);
}

/// The whole report.
pub(crate) fn render(inp: &Inputs<'_>) -> String {
    let m = inp.m;
    let mut o = String::new();
    let _ = writeln!(o, "# Benchmarks: rotation matrices versus quaternions\n");
    let _ = writeln!(
        o,
        "Regenerate with `scripts/bench-report.sh` (all benches, then this report; \
         `ROTBATCH_BENCH_QUICK=1` for a quick subset). Every number below is read from \
         criterion's saved estimates or computed by `examples/bench_report`; none is typed in.\n"
    );
    machine(&mut o, inp);
    present_and_missing(&mut o, m);

    let _ = writeln!(o, "## Throughput, one rotation applied to N points\n");
    let _ = writeln!(
        o,
        "Mpoints/s (f32, out of place unless the method says in place), from the fastest of \
         criterion's samples; in parentheses the fraction of the memory roof: the best copy \
         (or, for in-place methods, read-modify-write) of the same x, y, z arrays at the same \
         N with at most as many threads, measured in the same group right before the \
         methods (and again after them) when the group has one, else in the `roof` group. \
         The roof is timed at other moments than the methods on a shared machine, so a \
         fraction above 100% means the roof's own timing was disturbed: read it as \
         \"at the roof\".\n"
    );
    tier_policy(&mut o, m);
    for group in ["peers", "roof", "axis", "euler", "per_point", "layout", "affine"] {
        if m.group(group).next().is_some() {
            let _ = writeln!(o, "### `{group}`\n");
            let file = if group == "peers" {
                "throughput.svg".into()
            } else {
                format!("throughput_{group}.svg")
            };
            for (f, caption) in inp.figures.iter().filter(|f| f.0 == file) {
                let _ = writeln!(o, "![{caption}]({f})\n");
            }
            group_table(&mut o, m, group, true);
            if group == "per_point" {
                per_point_note(&mut o, m);
            }
            if group == "affine" {
                chain_note(&mut o, m);
            }
        }
    }
    f64_section(&mut o, inp);

    let _ = writeln!(o, "## Matrix ÷ quaternion cost\n");
    let _ = writeln!(
        o,
        "Time of the matrix method divided by the time of the quaternion method on the same \
         work: below 1 the matrix is cheaper.\n"
    );
    for (file, caption) in inp.figures.iter().filter(|f| f.0.starts_with("ratio")) {
        let _ = writeln!(o, "![{caption}]({file})\n");
    }
    let _ = writeln!(o, "### Applying rotations to N points\n");
    ratio_table(&mut o, &point_ratios(m), "scenario \\ N");
    let _ = writeln!(o, "### Composing, converting, re-normalizing (k rotations)\n");
    let rotation_ratios = ratios_where(m, |g| !POINT_GROUPS.contains(&g));
    ratio_table(&mut o, &rotation_ratios, "scenario \\ k or count");
    peer_ratio_table(&mut o, m, "peers");
    if m.group("f64").next().is_some() {
        peer_ratio_table(&mut o, m, "f64");
    }

    let _ = writeln!(o, "## Composition, conversion and re-normalization\n");
    let _ = writeln!(o, "Time per rotation (per composed rotation, per converted triple).\n");
    for group in ["compose", "convert", "renormalize"] {
        if m.group(group).next().is_some() {
            let _ = writeln!(o, "### `{group}`\n");
            group_table(&mut o, m, group, false);
        }
    }

    accuracy_section(&mut o, inp);
    drift_section(&mut o, inp);
    gimbal_section(&mut o, inp);
    memory_section(&mut o, inp);
    super::claims::write(&mut o, inp);
    o
}

fn machine(o: &mut String, inp: &Inputs<'_>) {
    let s = inp.sys;
    let _ = writeln!(o, "## Where and when\n");
    let _ = writeln!(o, "| | |\n|---|---|");
    let _ = writeln!(o, "| CPU | {} ({} logical CPUs) |", s.cpu, s.cores);
    let _ = writeln!(o, "| SIMD features | {} |", s.features.join(", "));
    let _ = writeln!(o, "| widest tier on this host | `{}` |", s.tier);
    let _ = writeln!(o, "| compiler | {} |", s.rustc);
    let crates: Vec<String> = s.crates.iter().map(|(n, v)| format!("{n} {v}")).collect();
    let _ = writeln!(o, "| crates | {} |", crates.join(", "));
    let _ = writeln!(o, "| measured | {} |", inp.measured.as_deref().unwrap_or("unknown"));
    let _ = writeln!(o, "| report generated | {} |\n", s.generated);
    let _ = writeln!(
        o,
        "Default build, no RUSTFLAGS. The machine is shared with other work, so absolute times \
         move by tens of percent between runs; the ratios (to the roof, to a peer, matrix to \
         quaternion) are taken within one run and are the figures to quote.\n"
    );
}

fn present_and_missing(o: &mut String, m: &Measurements) {
    let missing: Vec<_> = EXPECTED.iter().filter(|(g, _)| m.group(g).next().is_none()).collect();
    if missing.is_empty() && m.warnings.is_empty() {
        return;
    }
    let _ = writeln!(o, "## Not in this run\n");
    for (g, src) in missing {
        let _ = writeln!(o, "- group `{g}` has no results (written in {src}).");
    }
    for w in &m.warnings {
        let _ = writeln!(o, "- skipped a damaged result: {w}");
    }
    o.push('\n');
}

fn ratio_table(o: &mut String, all: &[(String, u64, f64)], corner: &str) {
    if all.is_empty() {
        let _ = writeln!(o, "(No pair of matrix and quaternion results in this run.)\n");
        return;
    }
    let mut names: Vec<String> = Vec::new();
    let mut sizes: Vec<u64> = Vec::new();
    for (n, s, _) in all {
        if !names.contains(n) {
            names.push(n.clone());
        }
        if !sizes.contains(s) {
            sizes.push(*s);
        }
    }
    sizes.sort_unstable();
    let mut head = vec![corner.to_string()];
    head.extend(sizes.iter().map(|&n| size(n)));
    let rows: Vec<Vec<String>> = names
        .iter()
        .map(|name| {
            let mut row = vec![name.clone()];
            for s in &sizes {
                let v = all.iter().find(|(n, k, _)| n == name && k == s);
                row.push(v.map_or_else(|| "–".into(), |v| format!("{:.2}", v.2)));
            }
            row
        })
        .collect();
    table(o, &head, &rows);
}

fn peer_ratio_table(o: &mut String, m: &Measurements, group: &str) {
    let title = if group == "peers" { String::new() } else { format!(", `{group}`") };
    let _ = writeln!(o, "### rotbatch ÷ each peer{title}\n");
    let ours: Vec<&Record> =
        m.group(group).filter(|r| r.method.starts_with("rotbatch_") && r.threads == 1).collect();
    if ours.is_empty() {
        let _ = writeln!(
            o,
            "Not measured in this run: the rotbatch entries of the `{group}` group need the \
             engine (`PointCloud`, the dispatched kernels).\n"
        );
        return;
    }
    let sizes = m.sizes(group);
    let mut head = vec!["rotbatch speed-up over".to_string()];
    head.extend(sizes.iter().map(|&n| size(n)));
    let mut rows = Vec::new();
    for mine in ["rotbatch_matrix", "rotbatch_quat"] {
        for peer in PEERS.iter().chain(&PEERS_F64) {
            let mut row = vec![format!("{} ÷ {}", label(mine), label(peer))];
            let mut any = false;
            for &n in &sizes {
                let a = m.find(group, mine, None, 1, n);
                let b = m.find(group, peer, None, 1, n);
                row.push(match (a, b) {
                    (Some(a), Some(b)) => {
                        any = true;
                        format!("{:.2}×", b.ns / a.ns)
                    }
                    _ => "–".into(),
                });
            }
            if any {
                rows.push(row);
            }
        }
    }
    table(o, &head, &rows);
}

fn accuracy_section(o: &mut String, inp: &Inputs<'_>) {
    let _ = writeln!(o, "## Accuracy against f64\n");
    let _ = writeln!(
        o,
        "Error |p′ − p′₆₄| of each f32 method over {} points with magnitudes from 10⁻³ to 10³, \
         in units of |p|·ε (ε = 2⁻²³ ≈ 1.19e-7). The reference rotates the same f32 inputs in \
         f64 with the exact rotation, so rounding the rotation's coefficients to f32 counts.\n",
        inp.sizes.points
    );
    let rows: Vec<Vec<String>> = inp
        .accuracy
        .iter()
        .map(|e| {
            let name = match &e.tier {
                Some(t) => format!("{} [{t}]", label(&e.method)),
                None => label(&e.method),
            };
            vec![name, format!("{:.2}", e.max), format!("{:.2}", e.rms)]
        })
        .collect();
    table(o, &["method".into(), "max".into(), "RMS".into()], &rows);
}

fn drift_section(o: &mut String, inp: &Inputs<'_>) {
    let _ = writeln!(o, "## Drift over many compositions\n");
    let _ = writeln!(
        o,
        "{} small rotations (about 1 mrad each, varied axes) composed one after another in \
         f32 with glam, as a `Mat3` and as a `Quat`, against an f64 composition of the same \
         increments. “Defect” is ‖RᵀR − I‖ for the matrix and |‖q‖ − 1| for the quaternion; \
         “point error” is the largest error of a unit vector rotated by the result. The \
         re-normalized runs apply Gram–Schmidt or q/‖q‖ every {} compositions.\n",
        inp.sizes.steps, inp.sizes.renorm_every
    );
    for (file, caption) in inp.figures.iter().filter(|f| f.0.starts_with("drift")) {
        let _ = writeln!(o, "![{caption}]({file})\n");
    }
    let head: Vec<String> = [
        "compositions",
        "matrix defect",
        "quaternion defect",
        "matrix point error",
        "quaternion point error",
        "matrix defect, re-norm.",
        "quaternion defect, re-norm.",
        "matrix point error, re-norm.",
        "quaternion point error, re-norm.",
    ]
    .map(String::from)
    .to_vec();
    let rows: Vec<Vec<String>> = inp
        .drift
        .iter()
        .filter(|d| {
            let mut k = d.steps;
            while k % 10 == 0 {
                k /= 10;
            }
            k == 1 || d.steps == inp.sizes.steps
        })
        .map(|d| {
            vec![
                d.steps.to_string(),
                sci(d.mat_defect),
                sci(d.quat_defect),
                sci(d.mat_point_err),
                sci(d.quat_point_err),
                sci(d.mat_defect_renorm),
                sci(d.quat_defect_renorm),
                sci(d.mat_point_err_renorm),
                sci(d.quat_point_err_renorm),
            ]
        })
        .collect();
    table(o, &head, &rows);
}

fn gimbal_section(o: &mut String, inp: &Inputs<'_>) {
    let g = inp.gimbal;
    let _ = writeln!(o, "## Gimbal lock\n");
    let _ = writeln!(
        o,
        "Smallest singular value of the Jacobian of the rotation with respect to its three \
         parameters: the Z-Y-X Euler angles of eq. (7) (d vec(T)/d(α, β, γ)), and a unit \
         quaternion moved by a small rotation vector (dq/dω). Zero means a direction of motion \
         is lost. At β = 90°, moving α and γ together by {} rad changes no entry of T by more \
         than {}.\n",
        g.delta,
        sci(g.change)
    );
    let rows: Vec<Vec<String>> =
        g.rows.iter().map(|&(b, e, q)| vec![format!("{b}°"), sci(e), sci(q)]).collect();
    table(o, &["pitch β".into(), "Euler angles".into(), "quaternion".into()], &rows);
}

fn memory_section(o: &mut String, inp: &Inputs<'_>) {
    let _ = writeln!(o, "## Memory per rotation\n");
    let rows: Vec<Vec<String>> =
        inp.memory.iter().map(|(name, bytes)| vec![name.to_string(), bytes.to_string()]).collect();
    table(o, &["representation".into(), "bytes".into()], &rows);
}

/// Which sizes and thread counts each tier was timed at, read from the records: the
/// narrower tiers run at fewer sizes to keep the suite inside its time budget.
fn tier_policy(o: &mut String, m: &Measurements) {
    let widest = super::data::TIERS
        .iter()
        .rev()
        .find(|t| m.records.iter().any(|r| r.tier.as_deref() == Some(**t)));
    let Some(widest) = widest else { return };
    let mut narrower: Vec<String> = Vec::new();
    for t in super::data::TIERS.iter().filter(|t| *t != widest) {
        let of = |threads: usize| {
            let mut v: Vec<u64> = m
                .records
                .iter()
                .filter(|r| r.tier.as_deref() == Some(*t) && r.threads == threads)
                .map(|r| r.n)
                .collect();
            v.sort_unstable();
            v.dedup();
            v.iter().map(|&n| size(n)).collect::<Vec<_>>().join(", ")
        };
        let (one, two) = (of(1), of(2));
        if one.is_empty() {
            continue;
        }
        let two = if two.is_empty() { "none".to_string() } else { two };
        narrower.push(format!("`{t}` at N = {one} (two threads: {two})"));
    }
    let _ = writeln!(
        o,
        "Tiers: the widest tier (`{widest}`) is timed at every size on one and two threads. \
         To keep the suite inside its time budget the narrower tiers are timed at fewer sizes, \
         with half the measurement time: {}. A dash in a table is a size that was not run.\n",
        if narrower.is_empty() { "none in this run".to_string() } else { narrower.join("; ") }
    );
}

/// The chain of issue 3: fused into one pass vs four passes, time ratio per N and threads.
fn chain_note(o: &mut String, m: &Measurements) {
    let mut parts = Vec::new();
    for r in m.group("affine").filter(|r| r.method == "chain_four_passes") {
        if let Some(f) = m.find("affine", "chain_fused", r.tier.as_deref(), r.threads, r.n) {
            let threads =
                if r.threads == 1 { String::new() } else { format!(" on {} threads", r.threads) };
            parts.push(format!("{:.2}× at N = {}{threads}", r.ns / f.ns, size(r.n)));
        }
    }
    if parts.is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "The chain (rotate about x, then y, then z, then translate): four passes take this \
         multiple of the time of the same chain composed into one 3×4 and applied in one pass \
         (the composition itself is inside the fused timing): {}.\n",
        parts.join(", ")
    );
}

/// The f64 group: its table, and how close each rotbatch kernel comes to the f64 roof at the
/// largest N (the design asks ≥ 0.9).
fn f64_section(o: &mut String, inp: &Inputs<'_>) {
    let m = inp.m;
    if m.group("f64").next().is_none() {
        return;
    }
    let _ = writeln!(
        o,
        "## f64
"
    );
    let (b64, b32) = (2 * 3 * size_of::<f64>(), 2 * 3 * size_of::<f32>());
    let _ = writeln!(
        o,
        "The same one-rotation workload in f64 ({b64} B of coordinates in and out per point, \
         {b32} B in f32), on the widest tier (rows with a tier in brackets: rotbatch on a \
         narrower one); the roof is rotbatch's copy of the same f64 \
         arrays, timed in this group before and after the methods.\n"
    );
    for (f, caption) in inp.figures.iter().filter(|f| f.0 == "throughput_f64.svg") {
        let _ = writeln!(o, "![{caption}]({f})\n");
    }
    group_table(o, m, "f64", true);
    let Some(&large) = m.sizes("f64").last() else { return };
    let mut parts = Vec::new();
    for r in m.group("f64").filter(|r| r.method.starts_with("rotbatch_") && r.n == large) {
        if let (Some(v), Some(roof)) = (r.mega_per_s(), roof(m, r)) {
            parts.push(format!("{} {:.2}", row_label(r), v / roof));
        }
    }
    if !parts.is_empty() {
        let _ = writeln!(
            o,
            "At N = {}, fraction of the f64 roof (goal ≥ 0.9): {}.\n",
            size(large),
            parts.join("; ")
        );
    }
}

/// What the per-point fractions are of, and how close the sandwich comes to its own roof.
fn per_point_note(o: &mut String, m: &Measurements) {
    let coords = 2 * 3 * size_of::<f32>();
    let quat = 4 * size_of::<f32>();
    let measured = m.group("per_point").any(|r| r.method.starts_with(PER_POINT_ROOF));
    if !measured {
        let _ = writeln!(
            o,
            "Each point here also reads its own quaternion ({quat} B besides {coords} B of \
             coordinates in and out), so these methods' own traffic roof is {:.0}% of the copy \
             roof they are divided by.\n",
            100.0 * coords as f64 / (coords + quat) as f64
        );
        return;
    }
    let _ = write!(
        o,
        "Each point here also reads its own quaternion ({quat} B besides {coords} B of \
         coordinates in and out): the fractions are of the per-point traffic roof measured in \
         this group (the quaternions and points read, the points written back unchanged, same \
         loop and thread split), not of the copy roof."
    );
    let Some(&large) = m.sizes("per_point").last() else { return };
    let widest = super::data::TIERS
        .iter()
        .rev()
        .copied()
        .find(|t| m.group("per_point").any(|x| x.n == large && x.tier.as_deref() == Some(*t)));
    let fractions = |method: &str| -> Vec<String> {
        m.group("per_point")
            .filter(|r| r.method == method && r.n == large && r.tier.as_deref() == widest)
            .filter_map(|r| {
                Some(format!(
                    "{:.2} on {} {}",
                    r.mega_per_s()? / roof(m, r)?,
                    r.threads,
                    if r.threads == 1 { "thread" } else { "threads" }
                ))
            })
            .collect()
    };
    let (raw, default) = (fractions("sandwich"), fractions("validated_default"));
    if !raw.is_empty() {
        let _ = write!(
            o,
            " At N = {}, the sandwich on the widest tier runs at this fraction of it: {} (the \
             goal is 0.9 on two threads)",
            size(large),
            raw.join(" and ")
        );
        if default.is_empty() {
            o.push('.');
        } else {
            let _ = write!(
                o,
                "; `rotate_points` under the default policy (`Validation::Strict`, checking \
                 while it rotates): {}.",
                default.join(" and ")
            );
        }
    }
    o.push_str("\n\n");
}
