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
//! // H = diag(3, 2, 1): the identity rotation, λ₁ = 3 + 2 + 1.
//! let h = [3.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0];
//! let (q, l1, l2) = qcp::largest_eigen(&h, 7.0);
//! assert!((l1 - 6.0).abs() < 1e-12 && (l2 - 2.0).abs() < 1e-12);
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

/// The 3×3 minor of `a` without row `r` and column `c`.
fn minor(a: &[[f64; 4]; 4], r: usize, c: usize) -> f64 {
    let mut m = [[0.0; 3]; 3];
    for (mi, i) in (0..4).filter(|&i| i != r).enumerate() {
        for (mj, j) in (0..4).filter(|&j| j != c).enumerate() {
            m[mi][mj] = a[i][j];
        }
    }
    det3(m)
}

fn det4(a: &[[f64; 4]; 4]) -> f64 {
    (0..4).map(|j| if j % 2 == 0 { 1.0 } else { -1.0 } * a[0][j] * minor(a, 0, j)).sum()
}

/// Newton's method on `f` (value and derivative) from `x`, which must lie right of the
/// largest root, so the steps decrease monotonically; stops when a step no longer shrinks
/// the iterate by more than rounding.
fn newton_down(mut x: f64, f: impl Fn(f64) -> (f64, f64)) -> f64 {
    for _ in 0..MAX_ITER {
        let (v, d) = f(x);
        if d <= 0.0 || v <= 0.0 {
            break;
        }
        let next = x - v / d;
        if next >= x || (x - next) <= 1e-15 * x.abs() {
            x = next.min(x);
            break;
        }
        x = next;
    }
    x
}

/// λ₁, λ₂ and the unit eigenvector (w, x, y, z) of λ₁ of Horn's matrix of the row-major
/// cross-covariance `h`, starting Newton's method at `upper` (at least λ₁: half the sum of
/// the two spreads is, and so is anything larger).
pub fn largest_eigen(h: &[f64; 9], upper: f64) -> ([f64; 4], f64, f64) {
    largest(h, &horn_matrix(h), upper)
}

pub(crate) fn largest(h: &[f64; 9], n: &[[f64; 4]; 4], upper: f64) -> ([f64; 4], f64, f64) {
    let hh: f64 = h.iter().map(|v| v * v).sum();
    let c2 = -2.0 * hh;
    let c1 = -8.0 * det3([[h[0], h[1], h[2]], [h[3], h[4], h[5]], [h[6], h[7], h[8]]]);
    let c0 = det4(n);
    // ‖H‖_F·√3 bounds λ₁ too; the smaller bound saves steps.
    let start = upper.min((3.0 * hh).sqrt());
    let l1 = newton_down(start, |x| {
        let x2 = x * x;
        ((x2 + c2) * x2 + c1 * x + c0, (4.0 * x2 + 2.0 * c2) * x + c1)
    });
    // P(λ)/(λ − λ₁) = λ³ + λ₁λ² + (c₂ + λ₁²)λ + (c₁ + c₂λ₁ + λ₁³); its largest root is λ₂.
    let (b1, b2) = (c2 + l1 * l1, c1 + c2 * l1 + l1 * l1 * l1);
    let l2 = newton_down(l1, |x| (((x + l1) * x + b1) * x + b2, (3.0 * x + 2.0 * l1) * x + b1));
    let mut a = *n;
    for (i, row) in a.iter_mut().enumerate() {
        row[i] -= l1;
    }
    // Column c of adj(A): (−1)^(i+c)·minor(c, i); A is symmetric.
    let mut best = [0.0; 4];
    let mut best_norm = 0.0;
    for c in 0..4 {
        let v: [f64; 4] = std::array::from_fn(|i| {
            let sign = if (i + c) % 2 == 0 { 1.0 } else { -1.0 };
            sign * minor(&a, c, i)
        });
        let norm: f64 = v.iter().map(|x| x * x).sum();
        if norm > best_norm {
            best = v;
            best_norm = norm;
        }
    }
    let scale = l1.abs().max(hh.sqrt());
    // Near a repeated root P is flat: rounding of P(λ) (ε·λ⁴) stalls Newton √ε·λ away, and
    // |adj column| = Π(λ₁ − λₖ)·|vᵢ| is mostly rounding. Jacobi then, for both.
    if l1 - l2 <= NEAR_DOUBLE * scale
        || best_norm.is_nan()
        || best_norm.sqrt() <= 1e-6 * scale * scale * scale
    {
        let (d, v) = sym_eigen(*n);
        let mut idx = [0, 1, 2, 3];
        idx.sort_by(|&x, &y| d[y].total_cmp(&d[x]));
        let b = idx[0];
        return ([v[0][b], v[1][b], v[2][b], v[3][b]], d[b], d[idx[1]]);
    }
    let inv = 1.0 / best_norm.sqrt();
    (best.map(|x| x * inv), l1, l2.min(l1))
}
