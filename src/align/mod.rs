//! Estimating a rotation from corresponding points: Horn / Kabsch / Umeyama absolute
//! orientation on SoA point sets, one pair of sets ([`align_points`]) or many frames against
//! one reference ([`align_frames`]); and, without correspondences, ICP registration of one
//! cloud to another ([`icp`]: [`IcpTarget::register`]).
//!
//! # Which way the transform maps
//!
//! Point `i` of `source` corresponds to point `i` of `target`. The result maps **source onto
//! target**: target ≈ s·R·source + t, minimizing Σ wᵢ‖targetᵢ − (s·R·sourceᵢ + t)‖² over
//! proper rotations R (never a reflection), translations t and, with
//! [`AlignOptions::scale`], a uniform scale s > 0 (Umeyama 1991); without it s = 1 (Horn
//! 1987, the same minimizer as Kabsch's SVD with the reflection excluded).
//! [`Alignment::to_transform`] is that map as a [`DTransform`]; apply it to the source to
//! move it onto the target.
//!
//! ```
//! use rotbatch::align::{align_points, AlignOptions, Conditioning};
//! use rotbatch::{DRotation, SoaRef};
//! use glam::DVec3;
//!
//! let r = DRotation::from_euler_degrees("ZYX".parse()?, [30.0, -10.0, 5.0])?;
//! let t = DVec3::new(500_000.0, 4_000_000.0, 120.0); // a UTM-sized offset
//! let src: Vec<DVec3> = (0..100).map(|i| {
//!     let f = i as f64;
//!     DVec3::new((f * 0.37).sin() * 20.0, (f * 0.11).cos() * 15.0, f * 0.05)
//! }).collect();
//! let dst: Vec<DVec3> = src.iter().map(|&p| r.transform_point3(p) + t).collect();
//! let (sx, sy, sz): (Vec<f64>, Vec<f64>, Vec<f64>) = (src.iter().map(|p| p.x).collect(),
//!     src.iter().map(|p| p.y).collect(), src.iter().map(|p| p.z).collect());
//! let (tx, ty, tz): (Vec<f64>, Vec<f64>, Vec<f64>) = (dst.iter().map(|p| p.x).collect(),
//!     dst.iter().map(|p| p.y).collect(), dst.iter().map(|p| p.z).collect());
//! let fit = align_points(SoaRef::new(&sx, &sy, &sz)?, SoaRef::new(&tx, &ty, &tz)?,
//!     &AlignOptions::default())?;
//! assert!(fit.rotation.angle_to(r) < 1e-9);
//! assert!((fit.translation - t).length() < 1e-6);
//! assert!(fit.rmsd < 1e-4 && fit.scale == 1.0);
//! assert_eq!(fit.conditioning, Conditioning::Unique);
//! // The transform moves the source onto the target.
//! let p = fit.to_transform().transform_point3(src[7]);
//! assert!((p - dst[7]).length() < 1e-6);
//! # Ok::<(), rotbatch::Error>(())
//! ```
//!
//! # How it is computed
//!
//! One read of both sets gives the weighted centroids, the 3×3 cross-covariance
//! H = Σ wᵢ (sourceᵢ − s̄)(targetᵢ − t̄)ᵀ and the two spreads Σ wᵢ‖· − ·̄‖²: the covariance
//! kernel of [`crate::kernel`] on the engine's SIMD tier, split across the current rayon
//! pool in blocks of [`PAR_BLOCK`] points from [`crate::dispatch::DEFAULT_PAR_THRESHOLD`] on,
//! summed in a fixed order so that the result on one tier is bit-identical whatever the
//! thread count. Coordinates are shifted by the first point of each set before the
//! products are formed, and partial sums in `T` cover at most 1024 points before they are
//! promoted to f64, so LiDAR offsets of 10⁵–10⁶ m cost no accuracy beyond the input's own
//! rounding (the bound and its measurement are in `docs/conventions.md`).
//!
//! The rotation is the eigenvector of the largest eigenvalue λ₁ of Horn's symmetric 4×4
//! matrix of H (cyclic Jacobi, the solver of [`DRotation::try_align_vectors`]); per frame in
//! [`align_frames`], λ₁ comes from Theobald's quaternion characteristic polynomial (QCP)
//! instead (see [`qcp`]). λ₁ is the sum of the singular values of H with the smallest one's
//! sign set by det H, so s = λ₁ / Σw‖source − s̄‖² and the residual follows without a second
//! pass: Σw‖e‖² = σ_t² + σ_s² − 2λ₁ (s = 1) or σ_t² − λ₁²/σ_s² (with scale).
//!
//! # Degenerate input
//!
//! | input | result |
//! |---|---|
//! | lengths differ (source, target, weights) | [`ErrorKind::LengthMismatch`] |
//! | fewer than 3 points | [`ErrorKind::InvalidArgument`] |
//! | a NaN or infinite coordinate | [`ErrorKind::NonFinite`], index of the first such point |
//! | a negative, NaN or infinite weight | [`ErrorKind::InvalidArgument`], its index |
//! | total weight 0 | [`ErrorKind::InvalidArgument`] |
//! | all (weighted) source or all target points coincide | [`ErrorKind::InvalidArgument`] |
//! | H = 0 (no rotation is preferred) | [`ErrorKind::InvalidArgument`] |
//! | source or target collinear: the turn about the line is free | `Ok`, [`Conditioning::Collinear`] |
//! | otherwise no unique best rotation (data nearer a reflection) | `Ok`, [`Conditioning::Ambiguous`] |
//!
//! Collinear and ambiguous input is not an error because the returned rotation is still a
//! minimizer (one of a family with the same residual); the flag says it is not the only
//! one, and [`Alignment::spectral_gap`] says by how much it is preferred.

mod batch;
pub mod icp;
pub mod qcp;

pub use batch::{FrameAlignments, align_frames, align_frames_rmsd};
pub use icp::{Evaluation, IcpMethod, IcpOptions, IcpTarget, Registration, register_icp};

use glam::DVec3;
use rayon::prelude::*;

use crate::dispatch::{self, DEFAULT_PAR_THRESHOLD, Tier};
use crate::kernel::covariance::{BLOCK, CovSums, Covariance, TERMS_PER_LANE};
use crate::kernel::residual::Residual;
use crate::rotation::estimate::sym_eigen;
use crate::{DRotation, DTransform, Error, ErrorKind, Result, SimdReal, SoaRef};

/// Points per parallel work unit of the covariance pass: a multiple of the kernel's
/// 1024-point summation block, so every split gives the same sums.
pub const PAR_BLOCK: usize = 64 * BLOCK;

/// Options of [`align_points`] and [`align_frames`]; `AlignOptions::default()` is
/// unweighted, rigid (s = 1), on the engine's tier (`ROTBATCH_TIER` or the best).
#[derive(Clone, Copy, Debug, Default)]
pub struct AlignOptions<'a> {
    /// One non-negative, finite weight per point (per point of a frame in
    /// [`align_frames`]); `None` weighs every point 1. On f32 input the weights are
    /// rounded to f32 before they multiply the coordinates.
    pub weights: Option<&'a [f64]>,
    /// Estimate a uniform scale too (Umeyama); otherwise s = 1.
    pub scale: bool,
    /// The SIMD tier of the covariance pass; `None` is [`crate::Engine::new`]'s tier.
    pub tier: Option<Tier>,
}

/// How well the data determine the rotation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Conditioning {
    /// One best rotation, preferred by a relative spectral gap above the tolerance.
    Unique,
    /// The source or the target points lie (within the tolerance) on a line: the rotation
    /// about that line is undetermined; the one returned is a minimizer among many.
    Collinear,
    /// The best proper rotation is not unique for another reason (the correspondence is
    /// close to a reflection, so two rotations fit about equally well).
    Ambiguous,
}

impl Conditioning {
    /// `unique`, `collinear` or `ambiguous` (the CLI's and JSON's spelling).
    pub fn name(self) -> &'static str {
        match self {
            Conditioning::Unique => "unique",
            Conditioning::Collinear => "collinear",
            Conditioning::Ambiguous => "ambiguous",
        }
    }
}

impl std::fmt::Display for Conditioning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The similarity transform that best maps a source set onto a target set:
/// target ≈ `scale`·`rotation`·source + `translation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alignment {
    /// R, a proper rotation.
    pub rotation: DRotation,
    /// t.
    pub translation: DVec3,
    /// s: 1 unless [`AlignOptions::scale`].
    pub scale: f64,
    /// The weighted root-mean-square residual √(Σwᵢ‖targetᵢ − (s·R·sourceᵢ + t)‖² / Σwᵢ),
    /// from the eigenvalue where that is accurate, else ([`align_points`] on a close fit)
    /// summed again point by point about the shift points (f64 input: residuals in f64
    /// lanes, sums of 64 terms; f32 input: in f64 throughout, so the RMSD is that of the
    /// returned map on the stored points). [`align_frames`] and [`align_frames_rmsd`] keep
    /// the eigenvalue form, whose
    /// square is accurate to about 4·64·ε·(Σwᵢ‖sourceᵢ − source₀‖² + Σwᵢ‖targetᵢ −
    /// target₀‖²)/Σwᵢ, ε the input type's epsilon (see `docs/conventions.md`).
    pub rmsd: f64,
    /// Whether the rotation is the only best one.
    pub conditioning: Conditioning,
    /// (λ₁ − λ₂)/λ₁ of Horn's 4×4 matrix: 0 when two rotations fit equally well, up to 2.
    /// [`Conditioning::Unique`] needs more than √ε of the input type (1.5·10⁻⁸ for f64,
    /// 3.5·10⁻⁴ for f32): below it the rotation is not determined better than that.
    pub spectral_gap: f64,
    /// The weighted centroid of the source.
    pub source_centroid: DVec3,
    /// The weighted centroid of the target.
    pub target_centroid: DVec3,
    /// Σwᵢ (the point count without weights).
    pub total_weight: f64,
}

impl Alignment {
    /// The map source → target, p ↦ s·R·p + t, as one affine transform.
    pub fn to_transform(&self) -> DTransform {
        DTransform::from_rotation(self.rotation)
            .then_uniform_scale(self.scale)
            .then_translate(self.translation)
    }

    /// [`Self::to_transform`] as the kernels' row-major 3×4 coefficients.
    pub fn to_affine_coeffs(&self) -> [f64; 12] {
        self.to_transform().to_affine_coeffs()
    }

    /// s·R·p + t.
    pub fn transform_point3(&self, p: DVec3) -> DVec3 {
        self.scale * self.rotation.transform_point3(p) + self.translation
    }
}

/// The best rotation, translation (and with [`AlignOptions::scale`] uniform scale) mapping
/// `source` onto `target`, point `i` to point `i`: target ≈ s·R·source + t.
///
/// # Errors
/// See the table in the [module docs](self): [`ErrorKind::LengthMismatch`],
/// [`ErrorKind::NonFinite`] (naming the first bad point), [`ErrorKind::InvalidArgument`]
/// for fewer than 3 points, bad weights, zero total weight, coincident points or a zero
/// cross-covariance; [`ErrorKind::Tier`] for an unsupported tier.
pub fn align_points<T: SimdReal>(
    source: SoaRef<'_, T>,
    target: SoaRef<'_, T>,
    options: &AlignOptions,
) -> Result<Alignment> {
    let n = check_inputs("aligning points", source.len(), target.len(), options)?;
    let tier = match options.tier {
        Some(t) => t.check()?,
        None => Tier::from_env()?,
    };
    let shift_s = first(&source);
    let shift_t = first(&target);
    let sums = par_sums(tier, source, target, options.weights, shift_s, shift_t)?;
    let eps = T::EPSILON.to_f64();
    let (mut a, m) = if sums.is_finite() {
        finish(&sums, n, options, shift_s, shift_t, eps, Solver::Jacobi)?
    } else {
        find_non_finite("aligning points", source, target)?;
        // Finite input whose products overflow T: sum it in f64 instead.
        let s64 = f64_sums(source, target, options.weights, shift_s, shift_t);
        finish(&s64, n, options, shift_s, shift_t, eps, Solver::Jacobi)?
    };
    // The residual from the eigenvalue, s²·var_s + var_t − 2·s·λ, is a difference of sums
    // carrying T's rounding over a lane's run (TERMS_PER_LANE terms in T before f64): a close fit
    // cancels most of it. Where the estimate lies within a few thousand times that noise,
    // the residual is summed again point by point (a second read of the points), by the
    // residual kernel in T about the same shifts, or in f64 where T overflows. For f32
    // input the pass stays in f64: the map itself rounded to f32 (s·R, τ) moves each point
    // by ~ε₃₂·extent, as much as the residual of a fit exact to f32 precision, and the RMSD
    // reported is that of the returned f64 map on the stored points.
    let spread = a.scale * a.scale * m.var_s + m.var_t;
    let noise = TERMS_PER_LANE as f64 * eps * spread;
    if a.rmsd * a.rmsd * m.w <= 1e4 * noise {
        let mut ssd = if size_of::<T>() < size_of::<f64>() {
            f64::NAN
        } else {
            residual_ssd(tier, source, target, options.weights, &a, shift_s, shift_t)?
        };
        if !ssd.is_finite() {
            ssd = residual_ssd_f64(source, target, options.weights, &a, shift_s, shift_t);
        }
        a.rmsd = (ssd / m.w).sqrt();
    }
    Ok(a)
}

/// τ′ = t̄ − shift_t − s·R·(s̄ − shift_s): target − shift_t ≈ s·R·(source − shift_s) + τ′.
fn shifted_offset(a: &Alignment, ss: DVec3, st: DVec3) -> DVec3 {
    a.target_centroid - st - a.scale * a.rotation.transform_vector3(a.source_centroid - ss)
}

/// Σ wᵢ‖tᵢ − (s·R·pᵢ + τ)‖² by the residual kernel on `tier` ([`Residual`]: residuals in
/// `T` about the shifts, so LiDAR offsets cancel exactly before any product, lane sums
/// promoted to f64 every 64 terms), in [`PAR_BLOCK`] units added in block order:
/// bit-identical whatever the thread count.
fn residual_ssd<T: SimdReal>(
    tier: Tier,
    source: SoaRef<'_, T>,
    target: SoaRef<'_, T>,
    weights: Option<&[f64]>,
    a: &Alignment,
    shift_s: [T; 3],
    shift_t: [T; 3],
) -> Result<f64> {
    let matrix = a.rotation.to_matrix_coeffs().map(|v| T::from_f64(v * a.scale));
    let tau = shifted_offset(a, to_dvec(shift_s), to_dvec(shift_t));
    let offset = [T::from_f64(tau.x), T::from_f64(tau.y), T::from_f64(tau.z)];
    let n = source.len();
    let part = |b: usize| {
        let r = b * PAR_BLOCK..((b + 1) * PAR_BLOCK).min(n);
        let k = Residual {
            source: source.slices().map(|a| &a[r.clone()]),
            target: target.slices().map(|a| &a[r.clone()]),
            weights: weights.map(|w| &w[r.clone()]),
            shift_s,
            shift_t,
            matrix,
            offset,
        };
        dispatch::run(tier, k)
    };
    let parts = blocks(n, part).into_iter().collect::<Result<Vec<f64>>>()?;
    Ok(parts.iter().sum())
}

/// [`residual_ssd`] in f64 scalar arithmetic: the pass for f32 input, and the fallback
/// when `T` overflows.
fn residual_ssd_f64<T: SimdReal>(
    source: SoaRef<'_, T>,
    target: SoaRef<'_, T>,
    weights: Option<&[f64]>,
    a: &Alignment,
    shift_s: [T; 3],
    shift_t: [T; 3],
) -> f64 {
    let (ss, st) = (to_dvec(shift_s), to_dvec(shift_t));
    let r = a.rotation.to_matrix_coeffs().map(|v| v * a.scale);
    let tau = shifted_offset(a, ss, st);
    let n = source.len();
    let [sx, sy, sz] = source.slices();
    let [tx, ty, tz] = target.slices();
    let part = |b: usize| -> f64 {
        let mut sum = 0.0;
        for i in b * PAR_BLOCK..((b + 1) * PAR_BLOCK).min(n) {
            let d = [sx[i].to_f64() - ss.x, sy[i].to_f64() - ss.y, sz[i].to_f64() - ss.z];
            let e = [tx[i].to_f64() - st.x, ty[i].to_f64() - st.y, tz[i].to_f64() - st.z];
            let mut q = 0.0;
            for k in 0..3 {
                let f = r[3 * k] * d[0] + r[3 * k + 1] * d[1] + r[3 * k + 2] * d[2] + tau[k];
                q += (e[k] - f) * (e[k] - f);
            }
            sum += weights.map_or(1.0, |w| w[i]) * q;
        }
        sum
    };
    blocks(n, part).iter().sum()
}

fn first<T: SimdReal>(p: &SoaRef<'_, T>) -> [T; 3] {
    p.get(0).unwrap_or([T::ZERO; 3])
}

/// The common argument checks; returns the point count.
pub(crate) fn check_inputs(
    what: &str,
    n_source: usize,
    n_target: usize,
    options: &AlignOptions,
) -> Result<usize> {
    if n_source != n_target {
        return Err(Error::new(
            ErrorKind::LengthMismatch,
            format!(
                "{what}: source has {n_source} points, target {n_target}; point i of one \
                 corresponds to point i of the other, so the counts must be equal"
            ),
        ));
    }
    if let Some(w) = options.weights {
        if w.len() != n_source {
            return Err(Error::new(
                ErrorKind::LengthMismatch,
                format!("{what}: {} weights for {n_source} points", w.len()),
            ));
        }
        if let Some(i) = w.iter().position(|&x| !(x.is_finite() && x >= 0.0)) {
            return Err(Error::new(
                ErrorKind::InvalidArgument,
                format!("{what}: weight {i} is {}; weights must be finite and ≥ 0", w[i]),
            )
            .at_index(i));
        }
    }
    if n_source < 3 {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("{what}: {n_source} point pair(s); a rotation needs at least 3"),
        ));
    }
    Ok(n_source)
}

/// `part(b)` for every [`PAR_BLOCK`] unit `b` of `n` points, in block order; on the rayon
/// pool from [`DEFAULT_PAR_THRESHOLD`] points on. Callers add the parts in this order, so
/// the result does not depend on the thread count.
fn blocks<R: Send>(n: usize, part: impl Fn(usize) -> R + Sync + Send) -> Vec<R> {
    let count = n.div_ceil(PAR_BLOCK);
    if n >= DEFAULT_PAR_THRESHOLD {
        (0..count).into_par_iter().map(part).collect()
    } else {
        (0..count).map(part).collect()
    }
}

/// The covariance sums over all points, in [`PAR_BLOCK`] units (in parallel from
/// [`DEFAULT_PAR_THRESHOLD`] points on), added in block order.
fn par_sums<T: SimdReal>(
    tier: Tier,
    source: SoaRef<'_, T>,
    target: SoaRef<'_, T>,
    weights: Option<&[f64]>,
    shift_s: [T; 3],
    shift_t: [T; 3],
) -> Result<CovSums> {
    let n = source.len();
    let part = |b: usize| {
        let r = b * PAR_BLOCK..((b + 1) * PAR_BLOCK).min(n);
        let k = Covariance {
            source: source.slices().map(|a| &a[r.clone()]),
            target: target.slices().map(|a| &a[r.clone()]),
            weights: weights.map(|w| &w[r.clone()]),
            shift_s,
            shift_t,
            target_sums: true,
        };
        dispatch::run(tier, k)
    };
    let parts = blocks(n, part).into_iter().collect::<Result<Vec<CovSums>>>()?;
    let mut total = CovSums::default();
    for p in &parts {
        total.add(p);
    }
    Ok(total)
}

/// The same sums in f64 scalar arithmetic: the fallback when `T` products overflow.
// Index loops spell the 3×3 product as H[3j + k].
#[allow(clippy::needless_range_loop)]
fn f64_sums<T: SimdReal>(
    source: SoaRef<'_, T>,
    target: SoaRef<'_, T>,
    weights: Option<&[f64]>,
    shift_s: [T; 3],
    shift_t: [T; 3],
) -> CovSums {
    let mut s = CovSums::default();
    for (i, (p, q)) in source.iter().zip(target.iter()).enumerate() {
        let w = weights.map_or(1.0, |w| w[i]);
        let d: [f64; 3] = std::array::from_fn(|k| p[k].to_f64() - shift_s[k].to_f64());
        let e: [f64; 3] = std::array::from_fn(|k| q[k].to_f64() - shift_t[k].to_f64());
        for j in 0..3 {
            s.sd[j] += w * d[j];
            s.se[j] += w * e[j];
            for k in 0..3 {
                s.sde[3 * j + k] += w * d[j] * e[k];
            }
            s.sdd += w * d[j] * d[j];
            s.see += w * e[j] * e[j];
        }
    }
    s
}

/// The first point with a non-finite coordinate, as an error.
pub(crate) fn find_non_finite<T: SimdReal>(
    what: &str,
    source: SoaRef<'_, T>,
    target: SoaRef<'_, T>,
) -> Result<()> {
    for (name, set) in [("source", source), ("target", target)] {
        if let Some(i) = set.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            let p = set.get(i).unwrap_or([T::ZERO; 3]);
            return Err(Error::new(
                ErrorKind::NonFinite,
                format!(
                    "{what}: {name} point {i} is ({}, {}, {}); every coordinate must be finite",
                    p[0], p[1], p[2]
                ),
            )
            .at_index(i));
        }
    }
    Ok(())
}

/// Which 4×4 eigen-solver gives λ₁ and its eigenvector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Solver {
    Jacobi,
    Qcp,
}

/// Centred moments: total weight, centroids, H (row-major, H[3j+k] = Σw d_j e_k centred)
/// and the two spreads.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Moments {
    pub(crate) w: f64,
    pub(crate) cs: DVec3,
    pub(crate) ct: DVec3,
    pub(crate) h: [f64; 9],
    pub(crate) var_s: f64,
    pub(crate) var_t: f64,
}

// Index loops spell the 3×3 product as H[3j + k].
#[allow(clippy::needless_range_loop)]
#[inline]
pub(crate) fn moments(s: &CovSums, w: f64, shift_s: DVec3, shift_t: DVec3) -> Moments {
    let d = DVec3::from_array(s.sd) / w;
    let e = DVec3::from_array(s.se) / w;
    let mut h = [0.0; 9];
    for j in 0..3 {
        for k in 0..3 {
            h[3 * j + k] = s.sde[3 * j + k] - s.sd[j] * e[k];
        }
    }
    Moments {
        w,
        cs: shift_s + d,
        ct: shift_t + e,
        h,
        var_s: (s.sdd - DVec3::from_array(s.sd).dot(d)).max(0.0),
        var_t: (s.see - DVec3::from_array(s.se).dot(e)).max(0.0),
    }
}

fn to_dvec<T: SimdReal>(p: [T; 3]) -> DVec3 {
    DVec3::new(p[0].to_f64(), p[1].to_f64(), p[2].to_f64())
}

fn finish<T: SimdReal>(
    sums: &CovSums,
    n: usize,
    options: &AlignOptions,
    shift_s: [T; 3],
    shift_t: [T; 3],
    eps: f64,
    solver: Solver,
) -> Result<(Alignment, Moments)> {
    let w = total_weight(n, options.weights);
    let m = moments(sums, w, to_dvec(shift_s), to_dvec(shift_t));
    Ok((solve("aligning points", &m, options.scale, eps, solver, sums)?, m))
}

pub(crate) fn total_weight(n: usize, weights: Option<&[f64]>) -> f64 {
    match weights {
        None => n as f64,
        // Block order, like the covariance sums.
        Some(w) => w.chunks(BLOCK).map(|c| c.iter().sum::<f64>()).sum(),
    }
}

/// λ₁, λ₂ and the eigenvector of λ₁ (w, x, y, z) of Horn's matrix of `h`.
pub(crate) fn horn_matrix(h: &[f64; 9]) -> [[f64; 4]; 4] {
    let [sxx, sxy, sxz, syx, syy, syz, szx, szy, szz] = *h;
    [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ]
}

/// The checks every solve makes on the centred moments (positive weight, no coincident
/// sets, a non-zero cross-covariance); returns ‖H‖²_F.
#[inline]
fn check_moments(what: &str, m: &Moments, eps: f64, raw: &CovSums) -> Result<f64> {
    if m.w.is_nan() || m.w <= 0.0 {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("{what}: the weights sum to {}; at least one must be positive", m.w),
        ));
    }
    // A spread below the input's own resolution (ε times the coordinates' size, shift
    // included) is coincident points: any rotation fits them.
    let res = |c: DVec3, ss: f64| {
        let size = c.abs().max_element().max((ss / m.w).sqrt());
        (4.0 * eps * size).powi(2) * m.w
    };
    if m.var_s <= res(m.cs, raw.sdd) {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("{what}: all source points coincide (at {}); no rotation is determined", m.cs),
        ));
    }
    if m.var_t <= res(m.ct, raw.see) {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("{what}: all target points coincide (at {}); no rotation is determined", m.ct),
        ));
    }
    let hh: f64 = m.h.iter().map(|v| v * v).sum();
    if hh == 0.0 {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("{what}: the cross-covariance is zero; no rotation is preferred"),
        ));
    }
    Ok(hh)
}

/// The residual Σw‖e‖² from λ₁ and the spreads: σ_t² + σ_s² − 2λ₁ (s = 1), or
/// σ_t² − λ₁²/σ_s² with scale.
fn ssd_of(m: &Moments, scale: bool, l1: f64) -> f64 {
    if scale { m.var_t - l1 * l1 / m.var_s } else { m.var_s + m.var_t - 2.0 * l1 }
}

/// The RMSD alone from the centred moments: [`solve`]'s checks and QCP's λ₁ (same start,
/// same fallback), no eigenvector.
#[inline]
pub(crate) fn solve_rmsd(
    what: &str,
    m: &Moments,
    scale: bool,
    eps: f64,
    raw: &CovSums,
) -> Result<f64> {
    check_moments(what, m, eps, raw)?;
    let l1 = qcp::largest_eigenvalue(&m.h, 0.5 * (m.var_s + m.var_t));
    Ok((ssd_of(m, scale, l1).max(0.0) / m.w).sqrt())
}

/// The rotation, scale, residual and conditioning from the centred moments.
pub(crate) fn solve(
    what: &str,
    m: &Moments,
    scale: bool,
    eps: f64,
    solver: Solver,
    raw: &CovSums,
) -> Result<Alignment> {
    let hh = check_moments(what, m, eps, raw)?;
    let n4 = horn_matrix(&m.h);
    let (q, l1, l2) = match solver {
        Solver::Jacobi => {
            let (d, v) = sym_eigen(n4);
            let mut idx = [0, 1, 2, 3];
            idx.sort_by(|&a, &b| d[b].total_cmp(&d[a]));
            let b = idx[0];
            ([v[0][b], v[1][b], v[2][b], v[3][b]], d[b], d[idx[1]])
        }
        Solver::Qcp => qcp::largest(&m.h, &n4, 0.5 * (m.var_s + m.var_t)),
    };
    let rotation = DRotation::try_from_wxyz(q[0], q[1], q[2], q[3])?;
    let s = if scale { l1 / m.var_s } else { 1.0 };
    let ssd = ssd_of(m, scale, l1);
    let gap = if l1 > 0.0 { (l1 - l2) / l1 } else { 0.0 };
    let tol = eps.sqrt();
    let conditioning = if gap > tol {
        Conditioning::Unique
    } else if (hh - l1 * l1) <= tol * l1 * l1 {
        // σ₂² + σ₃² = ‖H‖² − σ₁² ≈ ‖H‖² − λ₁² when only σ₁ is left.
        Conditioning::Collinear
    } else {
        Conditioning::Ambiguous
    };
    let translation = m.ct - s * rotation.transform_vector3(m.cs);
    Ok(Alignment {
        rotation,
        translation,
        scale: s,
        rmsd: (ssd.max(0.0) / m.w).sqrt(),
        conditioning,
        spectral_gap: gap,
        source_centroid: m.cs,
        target_centroid: m.ct,
        total_weight: m.w,
    })
}
