//! "What the numbers say": the paper's Section 4 claims, answered one by one from the
//! measured figures. The sentences are fixed; every number and every verdict comes from data.

use std::fmt::Write as _;

use super::data::{Measurements, Record, TIERS};
use super::markdown::{Inputs, PAIRS, POINT_GROUPS, label, ratios, roof};

/// true for a matrix method, false for a quaternion (or rotor) method.
fn is_matrix(method: &str) -> Option<bool> {
    let m = method.to_ascii_lowercase();
    if m.contains("quat") || m.contains("rotor") || m.contains("sandwich") {
        Some(false)
    } else if m.contains("mat") || m.contains("rotation3") || m.contains("affine") {
        Some(true)
    } else {
        None
    }
}

fn span(v: &[f64], digits: usize) -> Option<String> {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lo > hi {
        None
    } else if format!("{lo:.digits$}") == format!("{hi:.digits$}") {
        Some(format!("{lo:.digits$}"))
    } else {
        Some(format!("{lo:.digits$}–{hi:.digits$}"))
    }
}

fn size(n: u64) -> String {
    match n {
        n if n >= 1_000_000 && n % 1_000_000 == 0 => format!("{}M", n / 1_000_000),
        n if n >= 1_000 && n % 1_000 == 0 => format!("{}k", n / 1_000),
        n => n.to_string(),
    }
}

const NOT_MEASURED: &str = "not measured in this run";

/// Writes the section.
pub(crate) fn write(o: &mut String, inp: &Inputs<'_>) {
    let _ = writeln!(o, "## What the numbers say\n");
    let _ = writeln!(
        o,
        "Section 4 of the paper closes that quaternions are the best choice for representing \
         rotations, citing ease of use, the gimbal lock of Euler angles and the independence \
         of the coordinate system, without figures. Point by point, with this run's figures:\n"
    );
    speed(o, inp);
    memory(o, inp);
    gimbal(o, inp);
    composition(o, inp);
    accuracy(o, inp);
}

/// (group, scenario, tier, n, matrix time ÷ quaternion time) of every one-thread pair that
/// applies one rotation to N points.
fn one_rotation_ratios(
    m: &Measurements,
) -> Vec<(&'static str, &'static str, Option<String>, u64, f64)> {
    let mut out = Vec::new();
    for (group, mat, quat, scenario) in PAIRS {
        // f64 is quoted on its own: this span is the f32 comparison.
        if !POINT_GROUPS.contains(&group) || group == "per_point" || group == "f64" {
            continue;
        }
        for r in m.group(group).filter(|r| r.method == mat && r.threads == 1) {
            if let Some(q) = m.find(group, quat, r.tier.as_deref(), 1, r.n) {
                out.push((group, scenario, r.tier.clone(), r.n, r.ns / q.ns));
            }
        }
    }
    out
}

fn speed(o: &mut String, inp: &Inputs<'_>) {
    let m = inp.m;
    // Three axis passes do three times the memory traffic of either one-pass method: they
    // are quoted on their own below, not mixed into the matrix-versus-quaternion span.
    let passes = one_rotation_ratios(m);
    let all: Vec<_> = passes.iter().filter(|r| !r.1.starts_with("Euler: three")).cloned().collect();
    let _ = write!(o, "1. **Speed (one rotation, many points).** ");
    let mut sizes: Vec<u64> = all.iter().map(|r| r.3).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let (Some(&small), Some(&large)) = (sizes.first(), sizes.last()) else {
        let _ = writeln!(o, "No matrix/quaternion pair was {NOT_MEASURED}.\n");
        return;
    };
    let at = |n: u64| all.iter().filter(|r| r.3 == n).map(|r| r.4).collect::<Vec<_>>();
    let (rs, rl) = (at(small), at(large));
    let cheaper = rs.iter().filter(|&&r| r < 1.0).count();
    let _ = write!(
        o,
        "On one thread, matrix time ÷ quaternion time is {} at N = {} over {} scenarios, \
         tiers and implementations, and {} at N = {}. ",
        span(&rs, 2).unwrap_or_default(),
        size(small),
        rs.len(),
        span(&rl, 2).unwrap_or_default(),
        size(large)
    );
    let verdict = if cheaper == rs.len() {
        "In cache the matrix is the cheaper operator in every one of them".to_string()
    } else if 2 * cheaper > rs.len() {
        format!("In cache the matrix is the cheaper operator in {cheaper} of {}", rs.len())
    } else {
        format!(
            "In cache the quaternion is the cheaper operator in {} of {}",
            rs.len() - cheaper,
            rs.len()
        )
    };
    let _ = write!(
        o,
        "{verdict}: the quaternion's advantages are as a representation (storage, composition, \
         no lock), and the fast path for bulk points converts it once (eq. 26) and runs the \
         matrix kernel. "
    );
    let pick = |group: &str, scenario_start: &str, n: u64| {
        passes
            .iter()
            .filter(|r| r.0 == group && r.1.starts_with(scenario_start) && r.3 == n)
            .max_by_key(|r| r.2.as_ref().and_then(|t| TIERS.iter().position(|x| x == t)))
            .map(|r| (r.2.clone(), r.4))
    };
    if let (Some((tier, a)), Some((_, b))) =
        (pick("axis", "about z", small), pick("axis", "about z", large))
    {
        let _ = write!(
            o,
            "rotbatch's own kernels on {}: an axis rotation as a matrix (eq. 3) takes {a:.2}× the \
             time of the quaternion operator (eq. 20) at N = {} and {b:.2}× at N = {}. ",
            tier.as_deref().unwrap_or("its tier"),
            size(small),
            size(large)
        );
    }
    if let (Some((_, f)), Some((_, t))) =
        (pick("euler", "Euler: fused", small), pick("euler", "Euler: three", small))
    {
        let _ = write!(
            o,
            "From Euler angles at N = {}, the fused T of eq. (7) takes {f:.2}× the time of the \
             compound-quaternion sandwich of eq. (24), three separate axis passes {t:.2}×. ",
            size(small)
        );
    }
    let fraction = |r: &Record| Some(r.mega_per_s()? / roof(m, r)?);
    let peers: Vec<f64> = m
        .group("peers")
        .filter(|r| r.n == large && r.threads == 1)
        .filter(|r| !r.method.starts_with("rotbatch") && !r.method.starts_with("roof_"))
        .filter_map(fraction)
        .collect();
    let ours = |method: &str| m.find("peers", method, None, 1, large).and_then(fraction);
    if let Some(s) = span(&peers.iter().map(|f| f * 100.0).collect::<Vec<_>>(), 0) {
        let _ = write!(o, "At N = {} the peers run at {s}% of the copy roof", size(large));
        if let (Some(a), Some(b)) = (ours("rotbatch_matrix"), ours("rotbatch_quat")) {
            let _ = write!(
                o,
                ", rotbatch's matrix and quaternion kernels at {:.0}% and {:.0}%",
                100.0 * a,
                100.0 * b
            );
            // 80% of the roof: from there on memory, not arithmetic, sets the time.
            if a.min(b) >= 0.8 {
                let _ = write!(
                    o,
                    ": out of cache, memory sets rotbatch's time whichever representation it \
                     applies"
                );
            }
        }
        o.push('.');
    }
    let fastest = m
        .group("peers")
        .filter(|r| r.n == small && r.threads == 1 && !r.method.starts_with("roof_"));
    if let Some(best) = best_in(fastest) {
        let _ = write!(
            o,
            " Fastest at N = {}: {} at {:.0} Mpoints/s.",
            size(small),
            label(&best.method),
            best.mega_per_s().unwrap_or(0.0)
        );
    }
    f64_roof(o, m);
    o.push_str("\n\n");
}

/// rotbatch's f64 kernels as a fraction of the f64 roof at the largest N (goal ≥ 0.9).
fn f64_roof(o: &mut String, m: &Measurements) {
    let Some(&large) = m.sizes("f64").last() else { return };
    let fractions: Vec<(String, f64)> = m
        .group("f64")
        .filter(|r| r.n == large && r.method.starts_with("rotbatch_"))
        .filter_map(|r| Some((super::markdown::row_label(r), r.mega_per_s()? / roof(m, r)?)))
        .collect();
    if fractions.is_empty() {
        return;
    }
    let low: Vec<&(String, f64)> = fractions.iter().filter(|f| f.1 < 0.9).collect();
    let v: Vec<f64> = fractions.iter().map(|f| f.1).collect();
    let _ = write!(
        o,
        " In f64 at N = {}, rotbatch's kernels run at {} of the f64 roof",
        size(large),
        span(&v, 2).unwrap_or_default()
    );
    if low.is_empty() {
        o.push_str(" (the goal is 0.9: met by all of them).");
    } else {
        let names: Vec<String> = low.iter().map(|f| format!("{} ({:.2})", f.0, f.1)).collect();
        let _ = write!(o, " (the goal is 0.9; below it: {}).", names.join(", "));
    }
}

fn best_in<'a>(it: impl Iterator<Item = &'a Record>) -> Option<&'a Record> {
    it.filter(|r| r.mega_per_s().is_some()).max_by(|a, b| {
        a.mega_per_s().partial_cmp(&b.mega_per_s()).unwrap_or(std::cmp::Ordering::Equal)
    })
}

fn memory(o: &mut String, inp: &Inputs<'_>) {
    let bytes = |name: &str| inp.memory.iter().find(|m| m.0.contains(name)).map(|m| m.1);
    let (Some(q), Some(mat), Some(e)) = (bytes("quaternion"), bytes("3×3"), bytes("Euler")) else {
        return;
    };
    let point = 3 * std::mem::size_of::<f32>();
    let _ = write!(
        o,
        "2. **Memory per rotation.** A quaternion takes {q} B, a 3×3 matrix {mat} B, three Euler \
         angles {e} B. With one rotation for a whole cloud this is noise. It matters when every \
         point carries its own rotation: out of place, a point then moves {} B with a \
         quaternion and {} B with a matrix ({:.2}× the traffic). ",
        2 * point + q,
        2 * point + mat,
        (2 * point + mat) as f64 / (2 * point + q) as f64
    );
    let per_point = |prefix: &str| -> Vec<f64> {
        ratios(inp.m)
            .into_iter()
            .filter(|r| r.0.starts_with(prefix) && !r.0.contains("threads"))
            .map(|r| r.2)
            .collect()
    };
    match (span(&per_point("per-point: nine"), 2), span(&per_point("per-point: matrix in"), 2)) {
        (Some(nine), Some(reg)) => {
            let _ = write!(
                o,
                "Measured on one thread: converting the stored quaternions to nine matrix \
                 arrays and applying those takes {nine}× the time of the sandwich, while a \
                 matrix built in registers from each quaternion takes {reg}×"
            );
            let slowest_gain =
                per_point("per-point: nine").into_iter().fold(f64::INFINITY, f64::min);
            if slowest_gain > 1.0 {
                o.push_str(": per point, the quaternion is the representation to store and move.");
            } else {
                o.push('.');
            }
        }
        _ => {
            let _ = write!(o, "The per-point benchmark is {NOT_MEASURED}.");
        }
    }
    o.push_str("\n\n");
}

fn gimbal(o: &mut String, inp: &Inputs<'_>) {
    let g = inp.gimbal;
    let (Some(first), Some(last)) = (g.rows.first(), g.rows.last()) else {
        return;
    };
    let qs: Vec<f64> = g.rows.iter().map(|r| r.2).collect();
    let _ = writeln!(
        o,
        "3. **Gimbal lock.** Confirmed, and it belongs to the angles: the smallest singular \
         value of the Euler parametrization falls from {:.3} at β = {}° to {:.1e} at β = {}° \
         (moving α and γ together by {} rad changes T by {:.1e}), while the quaternion's stays \
         at {} everywhere. The matrix T built from the angles is an exact rotation; what is \
         lost is one direction of motion in (α, β, γ). Composing and interpolating as \
         quaternions (or matrices) and converting to angles only at the user interface \
         avoids it.\n",
        first.1,
        first.0,
        last.1,
        last.0,
        g.delta,
        g.change,
        span(&qs, 3).unwrap_or_default()
    );
}

fn per_rotation(r: &Record) -> f64 {
    r.ns / r.elements.unwrap_or(1).max(1) as f64
}

fn composition(o: &mut String, inp: &Inputs<'_>) {
    let m = inp.m;
    let _ = write!(o, "4. **Composition.** ");
    let mut any = false;
    let ks = m.sizes("compose");
    let fold: Vec<String> = ks
        .iter()
        .filter_map(|&k| {
            let a = m.find("compose", "matrix_product", None, 1, k)?;
            let b = m.find("compose", "quat_product", None, 1, k)?;
            Some(format!("{:.2}× at k = {k}", a.ns / b.ns))
        })
        .collect();
    if !fold.is_empty() {
        any = true;
        let _ = write!(
            o,
            "A 3×3 product costs {} multiplications, a quaternion product (eq. 11) {}; folding \
             k rotations into one, the matrix fold takes this multiple of the quaternion \
             fold's time: {}. ",
            3 * 3 * 3,
            4 * 4,
            fold.join(", ")
        );
    }
    let conv = |name: &str| {
        let n = m.sizes("convert").into_iter().max()?;
        m.find("convert", name, None, 1, n).map(per_rotation)
    };
    if let (Some(em), Some(eq)) = (conv("euler_to_matrix"), conv("euler_to_quat")) {
        any = true;
        let _ = write!(
            o,
            "From Euler angles, a matrix (eq. 7) takes {em:.1} ns and a quaternion (eq. 25) \
             {eq:.1} ns per triple"
        );
        match conv("quat_to_matrix_eq26") {
            Some(qm) => {
                let _ = write!(o, "; quaternion → matrix (eq. 26) adds {qm:.1} ns. ");
            }
            None => o.push_str(". "),
        }
    }
    let rn = |name: &str| m.find("renormalize", name, None, 1, 1000).map(per_rotation);
    if let (Some(gs), Some(qn)) = (rn("matrix_gram_schmidt"), rn("quat_normalize")) {
        any = true;
        let every = inp.sizes.renorm_every as f64;
        let _ = write!(
            o,
            "Re-normalizing costs {gs:.1} ns for a matrix (Gram–Schmidt) and {qn:.1} ns for a \
             quaternion; every {} compositions that is {:.3} ns and {:.3} ns per composition",
            inp.sizes.renorm_every,
            gs / every,
            qn / every
        );
        if let (Some(ms), Some(qs)) = (rn("matrix_compose_step"), rn("quat_compose_step")) {
            let _ = write!(o, " (a composition step itself: {ms:.1} ns and {qs:.1} ns)");
        }
        o.push_str(". ");
    }
    // Issue 3: a chain of rotations and a translation costs one pass once composed.
    let chain: Vec<String> = m
        .group("affine")
        .filter(|r| r.method == "chain_four_passes" && r.threads == 1)
        .filter_map(|r| {
            let f = m.find("affine", "chain_fused", r.tier.as_deref(), 1, r.n)?;
            Some(format!("{:.2}× at N = {}", r.ns / f.ns, size(r.n)))
        })
        .collect();
    if !chain.is_empty() {
        any = true;
        let _ = write!(
            o,
            "Applied to points, composition pays off in passes: three axis rotations and a \
             translation applied one pass each take this multiple of the time of composing \
             them into one 3×4 and applying that once: {}. ",
            chain.join(", ")
        );
    }
    if !any {
        let _ = write!(o, "The composition benchmarks are {NOT_MEASURED}.");
    }
    o.push_str("\n\n");
}

fn accuracy(o: &mut String, inp: &Inputs<'_>) {
    let _ = write!(o, "5. **Accuracy.** ");
    let pick = |matrix: bool, f: fn(&super::accuracy::ErrorStat) -> f64| -> Vec<f64> {
        inp.accuracy.iter().filter(|e| is_matrix(&e.method) == Some(matrix)).map(f).collect()
    };
    if let (Some(mm), Some(qm), Some(mr), Some(qr)) = (
        span(&pick(true, |e| e.max), 2),
        span(&pick(false, |e| e.max), 2),
        span(&pick(true, |e| e.rms), 2),
        span(&pick(false, |e| e.rms), 2),
    ) {
        let worst = |v: Vec<f64>| v.into_iter().fold(0.0, f64::max);
        let (wm, wq) = (worst(pick(true, |e| e.max)), worst(pick(false, |e| e.max)));
        let _ = write!(
            o,
            "Rotating points once, matrix methods err by at most {mm} |p|·ε (RMS {mr}), \
             quaternion methods by at most {qm} (RMS {qr}): the worst quaternion error is \
             {:.2}× the worst matrix error. ",
            wq / wm
        );
    }
    if let Some(d) = inp.drift.last() {
        let _ = write!(
            o,
            "Composed {} times without re-normalization, the matrix drifts to ‖RᵀR − I‖ = {:.1e} \
             and the quaternion to |‖q‖ − 1| = {:.1e}; a rotated unit vector is then off by \
             {:.1e} (matrix) and {:.1e} (quaternion). With re-normalization every {} steps: \
             {:.1e} and {:.1e} off.",
            d.steps,
            d.mat_defect,
            d.quat_defect,
            d.mat_point_err,
            d.quat_point_err,
            inp.sizes.renorm_every,
            d.mat_point_err_renorm,
            d.quat_point_err_renorm
        );
        let closer = |q: f64, m: f64| if q < m { "the quaternion" } else { "the matrix" };
        let _ = write!(
            o,
            " Unnormalized, {} stays closer to the true rotation; re-normalized, {} does. \
             Re-normalization repairs the norm or the orthogonality, not the orientation error \
             already accumulated from rounding each increment, which is what remains.",
            closer(d.quat_point_err, d.mat_point_err),
            closer(d.quat_point_err_renorm, d.mat_point_err_renorm)
        );
        let rn = |name: &str| inp.m.find("renormalize", name, None, 1, 1000).map(|r| r.ns);
        if let (Some(gs), Some(qn)) = (rn("matrix_gram_schmidt"), rn("quat_normalize")) {
            let cheaper = if qn < gs { "quaternion" } else { "matrix" };
            let _ = write!(
                o,
                " The {cheaper} repair is the cheaper ({:.2}× the other's time).",
                qn.min(gs) / qn.max(gs)
            );
        }
    }
    o.push_str("\n\n");
}
