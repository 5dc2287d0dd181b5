//! Rotations estimated from data (f64): the weighted mean of rotations and the rotation that
//! best aligns two sets of vectors (Wahba's problem).
//!
//! Both reduce to the dominant eigenvector of a symmetric 4×4 matrix: Markley's
//! K = Σ wᵢ qᵢqᵢᵀ for the mean (the chordal L2 mean, unaffected by the sign of each qᵢ), and
//! Horn's quaternion form of the cross-covariance for the alignment, which gives the same
//! rotation as Kabsch's SVD with the reflection case already excluded. The eigenvectors come
//! from cyclic Jacobi sweeps, accurate to rounding for these sizes.
//!
//! ```
//! use rotbatch::DRotation;
//! use glam::DVec3;
//! let r = DRotation::from_euler_degrees("xyz".parse()?, [10.0, -20.0, 30.0])?;
//! let b = [DVec3::X, DVec3::Y, DVec3::new(1.0, 2.0, 3.0)];
//! let a = b.map(|v| r.transform_vector3(v));
//! let fit = DRotation::try_align_vectors(&a, &b, None)?;
//! assert!(fit.rotation.angle_to(r) < 1e-12 && fit.rssd < 1e-12);
//! let m = DRotation::try_mean(&[r, r.powf(0.5)], None)?;
//! assert!((m.angle_to(r) - m.angle_to(r.powf(0.5))).abs() < 1e-12);
//! # Ok::<(), rotbatch::Error>(())
//! ```

use glam::DVec3;

use super::DRotation;
use crate::{Error, ErrorKind, Result};

/// What [`DRotation::try_align_vectors`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alignment {
    /// The rotation R minimizing ½ Σ wᵢ‖aᵢ − R·bᵢ‖².
    pub rotation: DRotation,
    /// The root of the weighted sum of squared distances Σ wᵢ‖aᵢ − R·bᵢ‖² (an infinitely
    /// weighted pair contributes 0).
    pub rssd: f64,
    /// The sensitivity matrix of the estimate (row-major 3×3, scipy's definition: the
    /// covariance of the rotation vector error scaled by the mean weight); `None` for the
    /// constrained cases (one pair, or one infinite weight), where it has no meaning.
    pub sensitivity: Option<[f64; 9]>,
}

/// Eigenvalues and eigenvectors (columns of `v`) of a symmetric `N`×`N` matrix by cyclic
/// Jacobi rotations.
// Index loops keep the rotation of rows p, q and columns p, q in the textbook's form.
#[allow(clippy::needless_range_loop)]
pub(crate) fn sym_eigen<const N: usize>(mut a: [[f64; N]; N]) -> ([f64; N], [[f64; N]; N]) {
    let mut v = [[0.0; N]; N];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..64 {
        let off: f64 = (0..N)
            .flat_map(|i| (0..N).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let scale: f64 = (0..N).map(|i| a[i][i] * a[i][i]).sum::<f64>() + off;
        if off <= 1e-32 * scale || off == 0.0 {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                if a[p][q] == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..N {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..N {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut d = [0.0; N];
    for (i, x) in d.iter_mut().enumerate() {
        *x = a[i][i];
    }
    (d, v)
}

/// The unit eigenvector `[w, x, y, z]` of the largest eigenvalue, and that eigenvalue.
pub(crate) fn dominant(k: [[f64; 4]; 4]) -> ([f64; 4], f64) {
    let (d, v) = sym_eigen(k);
    let mut best = 0;
    for i in 1..4 {
        if d[i] > d[best] {
            best = i;
        }
    }
    ([v[0][best], v[1][best], v[2][best], v[3][best]], d[best])
}

fn check_weights(what: &str, n: usize, weights: Option<&[f64]>, allow_inf: bool) -> Result<()> {
    let Some(w) = weights else { return Ok(()) };
    if w.len() != n {
        return Err(Error::new(
            ErrorKind::LengthMismatch,
            format!("{what}: {} weights for {n} elements", w.len()),
        ));
    }
    if let Some(i) =
        w.iter().position(|&x| x.is_nan() || x < 0.0 || (!allow_inf && x.is_infinite()))
    {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("{what}: weight {} is {}; weights must be finite and non-negative", i, w[i]),
        )
        .at_index(i));
    }
    Ok(())
}

/// The shortest rotation taking the direction of `b` to that of `a`.
fn shortest_arc(a: DVec3, b: DVec3) -> Result<DRotation> {
    let (na, nb) = (a.length(), b.length());
    if na == 0.0 || nb == 0.0 || !na.is_finite() || !nb.is_finite() {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("aligning {b} to {a}: both vectors must be finite and non-zero"),
        ));
    }
    let (ua, ub) = (a / na, b / nb);
    let c = ub.cross(ua);
    let s = c.length();
    let d = ub.dot(ua);
    if s < 1e-15 && d < 0.0 {
        // Opposite directions: any axis perpendicular to b works; take the one nearest to a
        // coordinate axis the vector is farthest from.
        return DRotation::try_from_axis_angle(ub.any_orthonormal_vector(), std::f64::consts::PI);
    }
    if s == 0.0 {
        return Ok(DRotation::IDENTITY);
    }
    DRotation::try_from_axis_angle(c / s, s.atan2(d))
}

impl DRotation {
    /// The weighted mean of `rotations` (weights default to 1): the rotation R maximizing
    /// Σ wᵢ (qᵢ·q_R)², i.e. minimizing the weighted sum of squared chordal distances of the
    /// matrices (Markley et al. 2007). The sign of each quaternion does not matter.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidArgument`] for no rotations, a negative, NaN or infinite weight, or
    /// weights that are all zero; [`ErrorKind::LengthMismatch`] when the counts differ.
    pub fn try_mean(rotations: &[DRotation], weights: Option<&[f64]>) -> Result<Self> {
        check_weights("mean of rotations", rotations.len(), weights, false)?;
        let total: f64 = weights.map_or(rotations.len() as f64, |w| w.iter().sum());
        if rotations.is_empty() || total <= 0.0 {
            return Err(Error::new(
                ErrorKind::InvalidArgument,
                "mean of rotations: no rotations, or every weight is zero",
            ));
        }
        let mut k = [[0.0; 4]; 4];
        for (i, r) in rotations.iter().enumerate() {
            let w = weights.map_or(1.0, |w| w[i]);
            let q = r.to_quat();
            let q = [q.w, q.x, q.y, q.z];
            for a in 0..4 {
                for b in 0..4 {
                    k[a][b] += w * q[a] * q[b];
                }
            }
        }
        let (q, _) = dominant(k);
        Self::try_from_wxyz(q[0], q[1], q[2], q[3])
    }

    /// The rotation R that best maps the vectors `b` onto `a` (aᵢ ≈ R·bᵢ), minimizing
    /// ½ Σ wᵢ‖aᵢ − R·bᵢ‖² (weights default to 1), as scipy's `Rotation.align_vectors`:
    /// one pair gives the shortest rotation between the two directions; one infinite weight
    /// makes its pair a constraint met exactly, the rest aligned as well as possible about it.
    ///
    /// # Errors
    /// [`ErrorKind::LengthMismatch`] for different counts; [`ErrorKind::InvalidArgument`] for
    /// no vectors, a negative or NaN weight, more than one infinite weight, or a zero
    /// vector in a constraining pair; [`ErrorKind::NonFinite`] for a non-finite component.
    // Index loops spell the 3×3 products as written in the formulas.
    #[allow(clippy::needless_range_loop)]
    pub fn try_align_vectors(
        a: &[DVec3],
        b: &[DVec3],
        weights: Option<&[f64]>,
    ) -> Result<Alignment> {
        if a.len() != b.len() {
            return Err(Error::new(
                ErrorKind::LengthMismatch,
                format!("aligning vectors: {} vectors in a, {} in b", a.len(), b.len()),
            ));
        }
        if a.is_empty() {
            return Err(Error::new(ErrorKind::InvalidArgument, "aligning vectors: no vectors"));
        }
        if let Some(i) = a.iter().zip(b).position(|(x, y)| !x.is_finite() || !y.is_finite()) {
            return Err(Error::new(
                ErrorKind::NonFinite,
                format!("aligning vectors: pair {i} has a NaN or infinite component"),
            )
            .at_index(i));
        }
        check_weights("aligning vectors", a.len(), weights, true)?;
        let w = |i: usize| weights.map_or(1.0, |w| w[i]);
        let inf: Vec<usize> = (0..a.len()).filter(|&i| w(i).is_infinite()).collect();
        if inf.len() > 1 {
            return Err(Error::new(
                ErrorKind::InvalidArgument,
                "aligning vectors: only one infinite weight is allowed",
            ));
        }
        if a.len() == 1 || inf.len() == 1 {
            let p = if a.len() == 1 { 0 } else { inf[0] };
            return Self::align_constrained(a, b, &w, p);
        }
        // Cross-covariance S = Σ w b aᵀ (S[j][k] = Σ w b_j a_k) in Horn's 4×4 form.
        let mut s = [[0.0; 3]; 3];
        let mut sum_sq = 0.0;
        let mut sum_w = 0.0;
        for i in 0..a.len() {
            let (ai, bi, wi) = (a[i].to_array(), b[i].to_array(), w(i));
            for j in 0..3 {
                for k in 0..3 {
                    s[j][k] += wi * bi[j] * ai[k];
                }
            }
            sum_sq += wi * (a[i].length_squared() + b[i].length_squared());
            sum_w += wi;
        }
        let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
        let n = [
            [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
            [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
            [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
            [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
        ];
        let (q, lambda) = dominant(n);
        let rotation = Self::try_from_wxyz(q[0], q[1], q[2], q[3])?;
        // λ_max is the sum of the (sign-corrected) singular values of the covariance, so the
        // residual needs no second pass over the vectors.
        let rssd = (sum_sq - 2.0 * lambda).max(0.0).sqrt();
        // scipy's B = Σ w a bᵀ is Sᵀ; its singular values are those of S.
        let mut btb = [[0.0; 3]; 3];
        let mut bbt = [[0.0; 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                for k in 0..3 {
                    // B = Sᵀ: BᵀB = S Sᵀ, B Bᵀ = Sᵀ S.
                    btb[r][c] += s[r][k] * s[c][k];
                    bbt[r][c] += s[k][r] * s[k][c];
                }
            }
        }
        let (ev, _) = sym_eigen(btb);
        let mut sv = ev.map(|x| x.max(0.0).sqrt());
        sv.sort_by(|x, y| y.total_cmp(x));
        let det = sxx * (syy * szz - syz * szy) - sxy * (syx * szz - syz * szx)
            + sxz * (syx * szy - syy * szx);
        if det < 0.0 {
            sv[2] = -sv[2];
        }
        let zeta = (sv[0] + sv[1]) * (sv[1] + sv[2]) * (sv[2] + sv[0]);
        let kappa = sv[0] * sv[1] + sv[1] * sv[2] + sv[2] * sv[0];
        let f = sum_w / a.len() as f64 / zeta;
        let mut sens = [0.0; 9];
        for r in 0..3 {
            for c in 0..3 {
                sens[3 * r + c] = f * (if r == c { kappa } else { 0.0 } + bbt[r][c]);
            }
        }
        Ok(Alignment { rotation, rssd, sensitivity: Some(sens) })
    }

    /// Pair `p` aligned exactly, then the best turn about `a[p]` for the others.
    fn align_constrained(
        a: &[DVec3],
        b: &[DVec3],
        w: &dyn Fn(usize) -> f64,
        p: usize,
    ) -> Result<Alignment> {
        let r1 = shortest_arc(a[p], b[p])?;
        let u = a[p].normalize();
        // θ about u maximizing Σ w a·R_u(θ)c with c = R1·b: the tangent and cosine parts.
        let (mut sin_part, mut cos_part) = (0.0, 0.0);
        for i in (0..a.len()).filter(|&i| i != p) {
            let c = r1.transform_vector3(b[i]);
            let wi = w(i);
            sin_part += wi * u.dot(c.cross(a[i]));
            cos_part += wi * (a[i].dot(c) - a[i].dot(u) * c.dot(u));
        }
        let theta = sin_part.atan2(cos_part);
        let rotation = Self::try_from_axis_angle(u, theta)? * r1;
        let mut ssd = 0.0;
        for i in (0..a.len()).filter(|&i| i != p) {
            ssd += w(i) * (a[i] - rotation.transform_vector3(b[i])).length_squared();
        }
        Ok(Alignment { rotation, rssd: ssd.sqrt(), sensitivity: None })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot(seq: &str, deg: [f64; 3]) -> DRotation {
        DRotation::from_euler_degrees(seq.parse().unwrap(), deg).unwrap()
    }

    #[test]
    fn jacobi_diagonalizes() {
        let m = [
            [4.0, 1.0, 0.5, 0.0],
            [1.0, 3.0, 0.2, 0.1],
            [0.5, 0.2, 2.0, 0.3],
            [0.0, 0.1, 0.3, 1.0],
        ];
        let (d, v) = sym_eigen(m);
        for k in 0..4 {
            for i in 0..4 {
                let mv: f64 = (0..4).map(|j| m[i][j] * v[j][k]).sum();
                assert!((mv - d[k] * v[i][k]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn mean_of_symmetric_pair_is_the_midpoint_and_sign_blind() {
        let r = rot("zyx", [80.0, 10.0, -5.0]);
        let half = r.powf(0.5);
        let flipped = DRotation::try_from_quat(-r.to_quat()).unwrap();
        let m = DRotation::try_mean(&[DRotation::IDENTITY, flipped], None).unwrap();
        assert!(m.angle_to(half) < 1e-12);
        let m = DRotation::try_mean(&[DRotation::IDENTITY, r], Some(&[0.0, 2.0])).unwrap();
        assert!(m.angle_to(r) < 1e-12);
        assert!(DRotation::try_mean(&[], None).is_err());
        assert!(DRotation::try_mean(&[r], Some(&[-1.0])).is_err());
        assert!(DRotation::try_mean(&[r], Some(&[0.0])).is_err());
        assert!(DRotation::try_mean(&[r, r], Some(&[1.0])).is_err());
    }

    #[test]
    fn alignment_recovers_a_rotation_from_noisy_pairs() {
        let r = rot("XYZ", [33.0, -71.0, 152.0]);
        let b: Vec<DVec3> = (0..20)
            .map(|i| {
                let t = i as f64;
                DVec3::new((t * 0.7).sin(), (t * 1.3).cos(), t * 0.05 - 0.4)
            })
            .collect();
        let a: Vec<DVec3> = b.iter().map(|&v| r.transform_vector3(v)).collect();
        let fit = DRotation::try_align_vectors(&a, &b, None).unwrap();
        assert!(fit.rotation.angle_to(r) < 1e-10);
        // rssd comes from Σw(|a|²+|b|²) − 2λ, so it is exact only to √ε of that sum.
        assert!(fit.rssd < 1e-6);
        assert!(fit.sensitivity.is_some());
        // Perturb one target: rssd equals the residual computed by hand.
        let mut a2 = a.clone();
        a2[3] += DVec3::new(0.1, 0.0, 0.0);
        let fit = DRotation::try_align_vectors(&a2, &b, None).unwrap();
        let ssd: f64 = a2
            .iter()
            .zip(&b)
            .map(|(x, y)| (*x - fit.rotation.transform_vector3(*y)).length_squared())
            .sum();
        assert!((fit.rssd - ssd.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn constrained_alignment_meets_the_primary_pair_exactly() {
        let a = [DVec3::new(0.0, 0.0, 2.0), DVec3::new(1.0, 0.0, 0.0)];
        let b = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.3)];
        let fit = DRotation::try_align_vectors(&a, &b, Some(&[f64::INFINITY, 1.0])).unwrap();
        let p = fit.rotation.transform_vector3(b[0]);
        assert!((p.normalize() - DVec3::Z).length() < 1e-12);
        assert!(fit.sensitivity.is_none());
        // One pair: the shortest arc, also for opposite vectors.
        let one = DRotation::try_align_vectors(&[DVec3::X], &[-DVec3::X], None).unwrap();
        assert!((one.rotation.transform_vector3(-DVec3::X) - DVec3::X).length() < 1e-12);
        assert_eq!(one.rssd, 0.0);
        assert!(DRotation::try_align_vectors(&[DVec3::ZERO], &[DVec3::X], None).is_err());
        let inf = [f64::INFINITY; 2];
        assert!(DRotation::try_align_vectors(&a, &b, Some(&inf)).is_err());
    }
}
