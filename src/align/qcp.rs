//! Theobald's quaternion characteristic polynomial (QCP): the largest eigenvalue of Horn's
//! 4×4 matrix by Newton's method on its characteristic polynomial, and its eigenvector from
//! the adjugate, instead of a full eigen-decomposition.
//!
//! D. L. Theobald, "Rapid calculation of RMSDs using a quaternion-based characteristic
//! polynomial", *Acta Crystallographica* A61 (2005) 478–480; the rotation from the
//! eigenvalue: P. Liu, D. K. Agrafiotis, D. L. Theobald, "Fast determination of the optimal
//! rotational matrix for macromolecular superpositions", *J. Comput. Chem.* 31 (2010)
//! 1561–1563. This is the method MDTraj's `rmsd` and `superpose` use.
//!
//! Horn's matrix N of the cross-covariance H is symmetric and traceless, so its
//! characteristic polynomial is P(λ) = λ⁴ + c₂λ² + c₁λ + c₀ with c₂ = −2‖H‖²_F,
//! c₁ = −8·det H and c₀ = det N. Its largest root is at most (σ_s² + σ_t²)/2 (the two
//! spreads), and Newton's method from there decreases monotonically onto it. The
//! eigenvector is any non-zero column of adj(N − λ₁I) (of rank one when λ₁ is simple);
//! the largest of the four is taken. When λ₁ is nearly repeated (λ₁ − λ₂ < 10⁻⁴·λ₁, λ₂
//! the largest root of the deflated cubic) Newton's method stalls about √ε·λ₁ from the root
//! and every column is mostly rounding, so the Jacobi solver of
//! [`crate::DRotation::try_align_vectors`] takes over for that frame.
//!
//! ```
//! use rotbatch::align::qcp;
//! // H = diag(3, 2, 1): the identity rotation; Horn's matrix is diag(6, 0, −2, −4).
//! let h = [3.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0];
//! let (q, l1, l2) = qcp::largest_eigen(&h, 7.0);
//! assert!((l1 - 6.0).abs() < 1e-12 && l2.abs() < 1e-12);
//! assert!((q[0].abs() - 1.0).abs() < 1e-12);
//! ```

use super::horn_matrix;
use crate::rotation::estimate::sym_eigen;

/// Newton steps at most; a simple root needs about five from the upper bound.
const MAX_ITER: usize = 60;

/// λ₁ − λ₂ below this fraction of λ₁ hands the frame to Jacobi.
const NEAR_DOUBLE: f64 = 1e-4;

fn det3(m: [[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// The six 2×2 minors of rows 0–1 (`s`) and of rows 2–3 (`c`) of a 4×4, in the order
/// [`det_adj4`] combines them.
fn minors(a: &[[f64; 4]; 4]) -> ([f64; 6], [f64; 6]) {
    let [[a00, a01, a02, a03], [a10, a11, a12, a13], [a20, a21, a22, a23], [a30, a31, a32, a33]] =
        *a;
    let s0 = a00 * a11 - a10 * a01;
    let s1 = a00 * a12 - a10 * a02;
    let s2 = a00 * a13 - a10 * a03;
    let s3 = a01 * a12 - a11 * a02;
    let s4 = a01 * a13 - a11 * a03;
    let s5 = a02 * a13 - a12 * a03;
    let c5 = a22 * a33 - a32 * a23;
    let c4 = a21 * a33 - a31 * a23;
    let c3 = a21 * a32 - a31 * a22;
    let c2 = a20 * a33 - a30 * a23;
    let c1 = a20 * a32 - a30 * a22;
    let c0 = a20 * a31 - a30 * a21;
    ([s0, s1, s2, s3, s4, s5], [c0, c1, c2, c3, c4, c5])
}

/// The determinant of a 4×4, as [`det_adj4`] forms it (the same bits) without the adjugate.
fn det4(a: &[[f64; 4]; 4]) -> f64 {
    let ([s0, s1, s2, s3, s4, s5], [c0, c1, c2, c3, c4, c5]) = minors(a);
    s0 * c5 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0
}

/// The determinant and the adjugate (row-major) of a 4×4, by Laplace expansion along the
/// first two rows: six 2×2 minors of rows 0–1 (`s`) and six of rows 2–3 (`c`), each
/// cofactor three products of them.
fn det_adj4(a: &[[f64; 4]; 4]) -> (f64, [[f64; 4]; 4]) {
    let [[a00, a01, a02, a03], [a10, a11, a12, a13], [a20, a21, a22, a23], [a30, a31, a32, a33]] =
        *a;
    let ([s0, s1, s2, s3, s4, s5], [c0, c1, c2, c3, c4, c5]) = minors(a);
    let det = s0 * c5 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0;
    let adj = [
        [
            a11 * c5 - a12 * c4 + a13 * c3,
            -a01 * c5 + a02 * c4 - a03 * c3,
            a31 * s5 - a32 * s4 + a33 * s3,
            -a21 * s5 + a22 * s4 - a23 * s3,
        ],
        [
            -a10 * c5 + a12 * c2 - a13 * c1,
            a00 * c5 - a02 * c2 + a03 * c1,
            -a30 * s5 + a32 * s2 - a33 * s1,
            a20 * s5 - a22 * s2 + a23 * s1,
        ],
        [
            a10 * c4 - a11 * c2 + a13 * c0,
            -a00 * c4 + a01 * c2 - a03 * c0,
            a30 * s4 - a31 * s2 + a33 * s0,
            -a20 * s4 + a21 * s2 - a23 * s0,
        ],
        [
            -a10 * c3 + a11 * c1 - a12 * c0,
            a00 * c3 - a01 * c1 + a02 * c0,
            -a30 * s3 + a31 * s1 - a32 * s0,
            a20 * s3 - a21 * s1 + a22 * s0,
        ],
    ];
    (det, adj)
}

/// Newton's method on `f` (value and derivative) from `x`, which must lie right of the
/// largest root, so the steps decrease monotonically; stops when a step no longer shrinks
/// the iterate by more than rounding.
fn newton_down(mut x: f64, tol: f64, f: impl Fn(f64) -> (f64, f64)) -> f64 {
    for _ in 0..MAX_ITER {
        let (v, d) = f(x);
        if d <= 0.0 || v <= 0.0 {
            break;
        }
        let next = x - v / d;
        if next >= x || (x - next) <= tol {
            x = next.min(x);
            break;
        }
        x = next;
    }
    x
}

/// The largest root of x³ + a·x² + b·x + c whose roots are all real (the deflated
/// characteristic polynomial of a symmetric matrix), by the trigonometric form: with
/// x = t − a/3, t³ + p·t + q = 0, p = −3r², t = 2r·cos(φ/3), cos φ = −q/(2r³). Absolute
/// error about ε·|a| away from a double root of the cubic, √ε·r at one.
fn largest_cubic_root(a: f64, b: f64, c: f64) -> f64 {
    let p = b - a * a / 3.0;
    let q = (2.0 * a * a / 27.0 - b / 3.0) * a + c;
    if p >= 0.0 {
        // A triple root (p = 0 up to rounding): t³ = −q.
        return (-q).cbrt() - a / 3.0;
    }
    let r = (-p / 3.0).sqrt();
    let cos_phi = (-q / (2.0 * r * r * r)).clamp(-1.0, 1.0);
    2.0 * r * (cos_phi.acos() / 3.0).cos() - a / 3.0
}

/// λ₁, λ₂ and the unit eigenvector (w, x, y, z) of λ₁ of Horn's matrix of the row-major
/// cross-covariance `h`, starting Newton's method at `upper` (at least λ₁: half the sum of
/// the two spreads is, and so is anything larger).
pub fn largest_eigen(h: &[f64; 9], upper: f64) -> ([f64; 4], f64, f64) {
    largest(h, &horn_matrix(h), upper)
}

/// ‖H‖²_F and the coefficients c₂, c₁, c₀ of P(λ) = λ⁴ + c₂λ² + c₁λ + c₀.
fn coefficients(h: &[f64; 9], n: &[[f64; 4]; 4]) -> (f64, f64, f64, f64) {
    let hh: f64 = h.iter().map(|v| v * v).sum();
    let c1 = -8.0 * det3([[h[0], h[1], h[2]], [h[3], h[4], h[5]], [h[6], h[7], h[8]]]);
    (hh, -2.0 * hh, c1, det4(n))
}

/// λ₁ by Newton's method on P from `upper`, capped by ‖H‖_F·√3 (which bounds λ₁ too; the
/// smaller bound saves steps), to rounding (Newton is quadratic: one more step than a
/// looser stop).
fn newton(upper: f64, hh: f64, c2: f64, c1: f64, c0: f64) -> f64 {
    let start = upper.min((3.0 * hh).sqrt());
    newton_down(start, 1e-15 * start.abs(), |x| {
        let x2 = x * x;
        ((x2 + c2) * x2 + c1 * x + c0, (4.0 * x2 + 2.0 * c2) * x + c1)
    })
}

/// λ₁ by Newton from `upper` (capped by ‖H‖_F·√3), λ₂ from the deflated cubic, ‖H‖²_F,
/// and whether λ₁ is too close to λ₂ for Newton (λ₁ − λ₂ ≤ 10⁻⁴·max(λ₁, ‖H‖_F), or λ₁ not
/// finite): the rule both [`largest`] and [`largest_eigenvalue`] hand over to Jacobi by.
fn eigenvalues(h: &[f64; 9], n: &[[f64; 4]; 4], upper: f64) -> (f64, f64, f64, bool) {
    let (hh, c2, c1, c0) = coefficients(h, n);
    let l1 = newton(upper, hh, c2, c1, c0);
    // P(λ)/(λ − λ₁) = λ³ + λ₁λ² + (c₂ + λ₁²)λ + (c₁ + c₂λ₁ + λ₁³); its largest root is λ₂.
    let (b1, b2) = (c2 + l1 * l1, c1 + c2 * l1 + l1 * l1 * l1);
    // λ₂ only for the gap (λ₁ − λ₂)/λ₁. Not by Newton: for well-spread 3D data the other
    // three roots nearly coincide (λ₂ ≈ λ₃ ≈ λ₄ ≈ −σ), where it converges linearly.
    let l2 = largest_cubic_root(l1, b1, b2);
    let scale = l1.abs().max(hh.sqrt());
    // Near a repeated root P is flat: rounding of P(λ) (ε·λ⁴) stalls Newton √ε·λ away.
    let near = l1 - l2 <= NEAR_DOUBLE * scale || !l1.is_finite() || l2.is_nan();
    (l1, l2, hh, near)
}

/// λ₁ and λ₂ of Horn's matrix by Jacobi, and the eigenvector of λ₁.
fn jacobi(n: &[[f64; 4]; 4]) -> ([f64; 4], f64, f64) {
    let (d, v) = sym_eigen(*n);
    let mut idx = [0, 1, 2, 3];
    idx.sort_by(|&x, &y| d[y].total_cmp(&d[x]));
    let b = idx[0];
    ([v[0][b], v[1][b], v[2][b], v[3][b]], d[b], d[idx[1]])
}

/// The largest eigenvalue λ₁ of Horn's matrix of the row-major cross-covariance `h`
/// alone, as MDTraj's `rmsd` computes it: Newton's method on the characteristic
/// polynomial from `upper` (at least λ₁), and Jacobi where λ₁ is nearly repeated, by the
/// rule of [`largest_eigen`]; no eigenvector.
///
/// ```
/// use rotbatch::align::qcp;
/// let h = [3.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0];
/// assert!((qcp::largest_eigenvalue(&h, 7.0) - 6.0).abs() < 1e-12);
/// ```
pub fn largest_eigenvalue(h: &[f64; 9], upper: f64) -> f64 {
    let n = horn_matrix(h);
    let (hh, c2, c1, c0) = coefficients(h, &n);
    let l1 = newton(upper, hh, c2, c1, c0);
    let (b1, b2) = (c2 + l1 * l1, c1 + c2 * l1 + l1 * l1 * l1);
    // The rule of `eigenvalues` without solving the cubic Q(x) = x³ + λ₁x² + b₁x + b₂: its
    // roots are real, so x lies right of the largest, λ₂, exactly when Q, Q′ and Q″ are
    // all positive at x (right of λ₂ all three are; left of it Q > 0 only between λ₄ and
    // λ₃, where Q′ > 0 puts x left of Q′'s first root, which lies left of Q″'s root).
    let x = l1 - NEAR_DOUBLE * l1.abs().max(hh.sqrt());
    let q = ((x + l1) * x + b1) * x + b2;
    let dq = (3.0 * x + 2.0 * l1) * x + b1;
    let ddq = 6.0 * x + 2.0 * l1;
    if q > 0.0 && dq > 0.0 && ddq > 0.0 && l1.is_finite() { l1 } else { jacobi(&n).1 }
}

pub(crate) fn largest(h: &[f64; 9], n: &[[f64; 4]; 4], upper: f64) -> ([f64; 4], f64, f64) {
    let (l1, l2, hh, near) = eigenvalues(h, n, upper);
    if near {
        return jacobi(n);
    }
    let mut a = *n;
    for (i, row) in a.iter_mut().enumerate() {
        row[i] -= l1;
    }
    // A is symmetric, so is adj(A): its rows are its columns.
    let (_, adj) = det_adj4(&a);
    let mut best = [0.0; 4];
    let mut best_norm = 0.0;
    for v in adj {
        let norm = v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3];
        if norm > best_norm {
            best = v;
            best_norm = norm;
        }
    }
    let scale = l1.abs().max(hh.sqrt());
    // |adj column| = Π(λ₁ − λₖ)·|vᵢ|: where it is mostly rounding, Jacobi for the vector.
    if best_norm.is_nan() || best_norm.sqrt() <= 1e-6 * scale * scale * scale {
        return jacobi(n);
    }
    let inv = 1.0 / best_norm.sqrt();
    (best.map(|x| x * inv), l1, l2.min(l1))
}
