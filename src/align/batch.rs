//! Many frames of the same points aligned to one reference: a trajectory, a batch of
//! patches.

use glam::DVec3;
use rayon::prelude::*;

use super::{AlignOptions, Alignment, Solver, check_inputs, find_non_finite, moments, solve};
use crate::dispatch::{self, Tier};
use crate::kernel::covariance::Covariance;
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

/// Frames per rayon work unit: enough work to hide the task overhead at M = 100.
const MIN_FRAMES_PER_TASK: usize = 16;

/// Aligns every frame of `frames` to `reference`: M = `reference.len()` points per frame,
/// frames stored one after the other in one SoA (frame f is points f·M .. (f+1)·M, as a
/// trajectory's `xyz` array of shape (F, M, 3) reads when split into x, y, z). Point i of
/// every frame corresponds to point i of the reference; `options.weights` has one weight
/// per point of a frame. Frames run in parallel on the current rayon pool; each is one
/// covariance pass (the shift is the frame's first point) and Theobald's QCP for the
/// eigenvalue ([`super::qcp`]).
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
    // The target's sums are the same for every frame: once, by the same kernel.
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
    let eps = T::EPSILON.to_f64();
    let one = |f: usize| -> Result<Alignment> {
        let (_, rest) = frames.split_at(f * m);
        let (frame, _) = rest.split_at(m);
        let shift_s = frame.get(0).unwrap_or([T::ZERO; 3]);
        let k = Covariance {
            source: frame.slices(),
            target,
            weights: options.weights,
            shift_s,
            shift_t: [T::ZERO; 3],
            target_sums: false,
        };
        let mut sums = dispatch::run(tier, k)?;
        sums.se = ref_sums.se;
        sums.see = ref_sums.see;
        // Messages are built on the error path only: a format per frame would cost more
        // than the frame's eigenproblem.
        let tag = |e: Error| e.context(format_args!("frame {f}")).at_index(f);
        if !sums.is_finite() {
            find_non_finite("aligning frames", frame, frame).map_err(tag)?;
            // Finite coordinates whose products overflow T: the general path sums in f64.
            let ref_soa = SoaRef::new(target[0], target[1], target[2])?;
            let mut a = super::align_points(frame, ref_soa, options).map_err(tag)?;
            a.translation += c;
            a.target_centroid += c;
            return Ok(a);
        }
        let shift = DVec3::new(shift_s[0].to_f64(), shift_s[1].to_f64(), shift_s[2].to_f64());
        let mo = moments(&sums, w, shift, c);
        solve("aligning frames", &mo, options.scale, eps, Solver::Qcp, &sums).map_err(tag)
    };
    let n_frames = frames.len() / m;
    // Written in place (a collected parallel iterator would build and copy per-task
    // vectors); on failure the frames are searched in order, so the error names the first
    // bad frame whatever the scheduling.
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
    let mut out = vec![blank; n_frames];
    let ok = out
        .par_iter_mut()
        .enumerate()
        .with_min_len(MIN_FRAMES_PER_TASK)
        .try_for_each(|(f, slot)| one(f).map(|a| *slot = a));
    if ok.is_err() {
        for f in 0..n_frames {
            one(f)?;
        }
    }
    Ok(FrameAlignments { frames: out })
}
