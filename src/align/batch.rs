//! Many frames of the same points aligned to one reference: a trajectory, a batch of
//! patches.

use glam::DVec3;
use rayon::prelude::*;

use super::{
    AlignOptions, Alignment, Solver, check_inputs, find_non_finite, moments, solve, solve_rmsd,
};
use crate::dispatch::{self, Tier};
use crate::kernel::covariance::{CovSums, Covariance, FrameCovariance};
use crate::{DRotation, Error, ErrorKind, Result, SimdReal, SoaRef};

/// What [`align_frames`] found: one [`Alignment`] per frame, in frame order, each mapping
/// its frame onto the reference (reference ≈ s·R·frame + t).
#[derive(Clone, Debug, PartialEq)]
pub struct FrameAlignments {
    /// The alignment of every frame.
    pub frames: Vec<Alignment>,
}

impl FrameAlignments {
    /// The number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The rotation of every frame.
    pub fn rotations(&self) -> Vec<DRotation> {
        self.frames.iter().map(|a| a.rotation).collect()
    }

    /// The translation of every frame.
    pub fn translations(&self) -> Vec<DVec3> {
        self.frames.iter().map(|a| a.translation).collect()
    }

    /// The RMSD of every frame after its alignment (MDTraj's `rmsd`, in the same units as
    /// the points).
    pub fn rmsds(&self) -> Vec<f64> {
        self.frames.iter().map(|a| a.rmsd).collect()
    }
}

/// Points per rayon work unit (whole frames, at least one): at M = 100 a unit is 160 frames,
/// enough work to hide a task's cost; the split never changes a result.
const POINTS_PER_TASK: usize = 16_384;

/// What every frame shares: the reference centred once in f64 and rounded to `T`, its sums,
/// the weights in `T`.
struct Prepared<T> {
    m: usize,
    tier: Tier,
    /// Σw.
    w: f64,
    /// The reference's weighted centroid (the target's shift, in f64).
    c: DVec3,
    centred: [Vec<T>; 3],
    weights: Option<Vec<T>>,
    ref_sums: CovSums,
}

fn prepare<T: SimdReal>(
    frames: SoaRef<'_, T>,
    reference: SoaRef<'_, T>,
    options: &AlignOptions,
) -> Result<Prepared<T>> {
    let m = check_inputs("aligning frames", reference.len(), reference.len(), options)?;
    if !frames.len().is_multiple_of(m) {
        return Err(Error::new(
            ErrorKind::LengthMismatch,
            format!(
                "aligning frames: {} points is not a whole number of {m}-point frames",
                frames.len()
            ),
        ));
    }
    let tier = match options.tier {
        Some(t) => t.check()?,
        None => Tier::from_env()?,
    };
    find_non_finite("aligning frames (reference)", reference, reference)?;
    // The reference centred once, in f64, then rounded to T: every frame's pass then works
    // on small target values, and the centroid goes back in through the f64 shift.
    let w = super::total_weight(m, options.weights);
    let mut c = DVec3::ZERO;
    for (i, p) in reference.iter().enumerate() {
        let wi = options.weights.map_or(1.0, |w| w[i]);
        c += wi * DVec3::new(p[0].to_f64(), p[1].to_f64(), p[2].to_f64());
    }
    if w.is_nan() || w <= 0.0 {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("aligning frames: the weights sum to {w}; at least one must be positive"),
        ));
    }
    let c = c / w;
    let centred: [Vec<T>; 3] = std::array::from_fn(|k| {
        reference.slices()[k].iter().map(|&v| T::from_f64(v.to_f64() - c[k])).collect()
    });
    let target = [&centred[0][..], &centred[1][..], &centred[2][..]];
    // The target's sums are the same for every frame: once, by the covariance kernel.
    let ref_sums = dispatch::run(
        tier,
        Covariance {
            source: target,
            target,
            weights: options.weights,
            shift_s: [T::ZERO; 3],
            shift_t: [T::ZERO; 3],
            target_sums: true,
        },
    )?;
    let weights = options.weights.map(|w| w.iter().map(|&v| T::from_f64(v)).collect());
    Ok(Prepared { m, tier, w, c, centred, weights, ref_sums })
}

impl<T: SimdReal> Prepared<T> {
    fn target(&self) -> [&[T]; 3] {
        [&self.centred[0][..], &self.centred[1][..], &self.centred[2][..]]
    }

    /// `finish(f, frame, sums)` for every frame f, in parallel units of whole frames (one
    /// covariance kernel call per unit), written in place (a collected parallel iterator
    /// would build and copy per-task vectors). On failure the frames are run again in
    /// order, so the error names the first bad frame whatever the scheduling.
    fn run<R: Copy + Send>(
        &self,
        frames: SoaRef<'_, T>,
        blank: R,
        finish: impl Fn(usize, SoaRef<'_, T>, &CovSums) -> Result<R> + Sync,
    ) -> Result<Vec<R>> {
        let m = self.m;
        let per_task = (POINTS_PER_TASK / m).max(1);
        let mut out = vec![blank; frames.len() / m];
        let task = |unit: usize, slots: &mut [R]| -> Result<()> {
            let f0 = unit * per_task;
            let (_, rest) = frames.split_at(f0 * m);
            let (part, _) = rest.split_at(slots.len() * m);
            let mut sums = vec![CovSums::default(); slots.len()];
            let k = FrameCovariance {
                frames: part.slices(),
                target: self.target(),
                weights: self.weights.as_deref(),
                out: &mut sums,
            };
            dispatch::run(self.tier, k)?;
            for (i, (slot, s)) in slots.iter_mut().zip(&mut sums).enumerate() {
                s.se = self.ref_sums.se;
                s.see = self.ref_sums.see;
                let (_, rest) = part.split_at(i * m);
                let (frame, _) = rest.split_at(m);
                // Messages are built on the error path only: a format per frame would cost
                // more than the frame's eigenproblem.
                let f = f0 + i;
                *slot = finish(f, frame, s)
                    .map_err(|e| e.context(format_args!("frame {f}")).at_index(f))?;
            }
            Ok(())
        };
        let ok = out.par_chunks_mut(per_task).enumerate().try_for_each(|(u, s)| task(u, s));
        if ok.is_err() {
            for (u, s) in out.chunks_mut(per_task).enumerate() {
                task(u, s)?;
            }
        }
        Ok(out)
    }

    /// The path of a frame whose sums are not finite: an error naming the point if a
    /// coordinate is not finite, else (products that overflow `T`) the general path, which
    /// sums in f64.
    fn overflow(&self, frame: SoaRef<'_, T>, options: &AlignOptions) -> Result<Alignment> {
        find_non_finite("aligning frames", frame, frame)?;
        let t = self.target();
        let mut a = super::align_points(frame, SoaRef::new(t[0], t[1], t[2])?, options)?;
        a.translation += self.c;
        a.target_centroid += self.c;
        Ok(a)
    }
}

fn shift_of<T: SimdReal>(frame: SoaRef<'_, T>) -> DVec3 {
    let p = frame.get(0).unwrap_or([T::ZERO; 3]);
    DVec3::new(p[0].to_f64(), p[1].to_f64(), p[2].to_f64())
}

/// Aligns every frame of `frames` to `reference`: M = `reference.len()` points per frame,
/// frames stored one after the other in one SoA (frame f is points f·M .. (f+1)·M, as a
/// trajectory's `xyz` array of shape (F, M, 3) reads when split into x, y, z). Point i of
/// every frame corresponds to point i of the reference; `options.weights` has one weight
/// per point of a frame. Frames run in parallel on the current rayon pool, in units of
/// whole frames; each frame is one covariance pass (the shift is the frame's first point,
/// lane sums promoted to f64 every 64 terms as in [`super::align_points`]) and Theobald's
/// QCP for the eigenvalue and the rotation ([`super::qcp`]). The result does not depend on
/// the thread count. [`align_frames_rmsd`] gives the RMSDs alone, faster.
///
/// ```
/// use rotbatch::align::{align_frames, AlignOptions};
/// use rotbatch::{DRotation, SoaRef};
///
/// let m = 50;
/// let reference: Vec<[f64; 3]> = (0..m).map(|i| {
///     let f = i as f64;
///     [(f * 0.7).sin(), (f * 1.1).cos(), 0.1 * f]
/// }).collect();
/// // Frame f is the reference turned by f·10° about z and moved by (f, 0, 0).
/// let (mut x, mut y, mut z) = (Vec::new(), Vec::new(), Vec::new());
/// for f in 0..4 {
///     let r = DRotation::from_rotation_z((10.0 * f as f64).to_radians());
///     for p in &reference {
///         let q = r.transform_point3((*p).into());
///         x.push(q.x + f as f64); y.push(q.y); z.push(q.z);
///     }
/// }
/// let (rx, ry, rz): (Vec<f64>, Vec<f64>, Vec<f64>) = (reference.iter().map(|p| p[0]).collect(),
///     reference.iter().map(|p| p[1]).collect(), reference.iter().map(|p| p[2]).collect());
/// let fits = align_frames(SoaRef::new(&x, &y, &z)?, SoaRef::new(&rx, &ry, &rz)?,
///     &AlignOptions::default())?;
/// assert_eq!(fits.len(), 4);
/// // Frame 3 is undone by a turn of −30° about z.
/// assert!((fits.frames[3].rotation.angle() - 30f64.to_radians()).abs() < 1e-9);
/// assert!(fits.rmsds().iter().all(|&r| r < 1e-6));
/// # Ok::<(), rotbatch::Error>(())
/// ```
///
/// # Errors
/// [`ErrorKind::LengthMismatch`] when the point count of `frames` is not a multiple of M or
/// the weights are not M long; otherwise the errors of [`super::align_points`] for the
/// reference or for a frame, the frame named in the message and its index in
/// [`Error::index`] (non-finite coordinates: the frame, and the point within it in the
/// message).
pub fn align_frames<T: SimdReal>(
    frames: SoaRef<'_, T>,
    reference: SoaRef<'_, T>,
    options: &AlignOptions,
) -> Result<FrameAlignments> {
    let p = prepare(frames, reference, options)?;
    let eps = T::EPSILON.to_f64();
    let blank = Alignment {
        rotation: DRotation::IDENTITY,
        translation: DVec3::ZERO,
        scale: 1.0,
        rmsd: 0.0,
        conditioning: super::Conditioning::Unique,
        spectral_gap: 0.0,
        source_centroid: DVec3::ZERO,
        target_centroid: DVec3::ZERO,
        total_weight: 0.0,
    };
    let frames = p.run(frames, blank, |_, frame, sums| {
        if !sums.is_finite() {
            return p.overflow(frame, options);
        }
        let mo = moments(sums, p.w, shift_of(frame), p.c);
        solve("aligning frames", &mo, options.scale, eps, Solver::Qcp, sums)
    })?;
    Ok(FrameAlignments { frames })
}

/// The RMSD of every frame after its best alignment to `reference`, without the rotations:
/// what MDTraj's `md.rmsd` returns, and the `rmsd` field of [`align_frames`]'s result. The
/// same layout, options, errors and covariance pass as [`align_frames`]; per frame only λ₁ of
/// Horn's matrix, by Newton's method on Theobald's characteristic polynomial from the same
/// upper bound, with the same fallback (Jacobi when λ₁ is within 10⁻⁴ of the next root,
/// where Newton stalls: tested by the signs of the deflated cubic and its derivatives at
/// λ₁ − 10⁻⁴·λ₁ instead of solving the cubic), and neither the eigenvector, the rotation nor the translation.
/// Each RMSD equals the `rmsd` of [`align_frames`] up to the last bits of Newton's final
/// step (its eigenvalue form; see [`Alignment::rmsd`] for its accuracy).
///
/// ```
/// use rotbatch::align::{align_frames, align_frames_rmsd, AlignOptions};
/// use rotbatch::SoaRef;
///
/// let reference = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0f64]];
/// // Two frames: the reference moved by (5, 0, 0), then with one point off by 0.1 in z.
/// let mut frames: Vec<[f64; 3]> = reference.iter().map(|p| [p[0] + 5.0, p[1], p[2]]).collect();
/// frames.extend(reference.iter().map(|p| [p[0] + 5.0, p[1], p[2]]));
/// frames[7][2] += 0.1;
/// let col = |v: &[[f64; 3]], k: usize| -> Vec<f64> { v.iter().map(|p| p[k]).collect() };
/// let (fx, fy, fz) = (col(&frames, 0), col(&frames, 1), col(&frames, 2));
/// let (rx, ry, rz) = (col(&reference, 0), col(&reference, 1), col(&reference, 2));
/// let (fr, rf) = (SoaRef::new(&fx, &fy, &fz)?, SoaRef::new(&rx, &ry, &rz)?);
/// let opts = AlignOptions::default();
/// let rmsd = align_frames_rmsd(fr, rf, &opts)?;
/// assert!(rmsd[0] < 1e-7 && rmsd[1] > 0.01 && rmsd[1] < 0.05);
/// let full = align_frames(fr, rf, &opts)?;
/// assert!((full.frames[1].rmsd - rmsd[1]).abs() < 1e-12);
/// # Ok::<(), rotbatch::Error>(())
/// ```
///
/// # Errors
/// Those of [`align_frames`].
pub fn align_frames_rmsd<T: SimdReal>(
    frames: SoaRef<'_, T>,
    reference: SoaRef<'_, T>,
    options: &AlignOptions,
) -> Result<Vec<f64>> {
    let p = prepare(frames, reference, options)?;
    let eps = T::EPSILON.to_f64();
    p.run(frames, 0.0, |_, frame, sums| {
        if !sums.is_finite() {
            return Ok(p.overflow(frame, options)?.rmsd);
        }
        let mo = moments(sums, p.w, shift_of(frame), p.c);
        solve_rmsd("aligning frames", &mo, options.scale, eps, sums)
    })
}
