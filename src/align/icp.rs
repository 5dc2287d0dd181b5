//! Iterative closest point (ICP) registration: the rigid transform that moves a source cloud
//! onto a target cloud when no correspondences are known, as Open3D's `registration_icp`.
//!
//! Each iteration pairs every moved source point with its nearest target point (a k-d tree
//! built once per target, queried on all cores), keeps the pairs closer than the maximum
//! correspondence distance, solves for the rigid update that best aligns them and moves the
//! source by the engine's affine kernel. Two ways to solve:
//!
//! - [`IcpMethod::PointToPoint`] minimizes Σ‖R·sᵢ + t − tᵢ‖² in closed form (Horn /
//!   Kabsch, unweighted, no scale).
//! - [`IcpMethod::PointToPlane`] minimizes Σ((R·sᵢ + t − tᵢ)·nᵢ)², the distance along the
//!   target normal, linearized for small angles (R ≈ Rz(γ)·Ry(β)·Rx(α)) and solved as one
//!   6×6 least-squares system per iteration. It needs target normals and usually converges in
//!   fewer iterations on surfaces.
//!
//! The definitions are Open3D's, so figures compare one to one:
//!
//! - a pair counts when the squared distance to the nearest target point is **strictly less**
//!   than the squared maximum distance;
//! - **fitness** is the number of pairs over the number of source points;
//! - **inlier RMSE** is √(Σ d² / pairs) over those pairs, the point-to-point distance for
//!   both methods (0 when there are none);
//! - the loop stops after `max_iterations` updates, or as soon as both the fitness and the
//!   inlier RMSE changed by less than `relative_fitness` and `relative_rmse` (absolute
//!   differences, despite the names, as in Open3D) from one iteration to the next; the
//!   figures returned are those of the last transform.
//!
//! The returned [`Registration::transform`] maps source coordinates into the target's frame:
//! target ≈ transform(source), the initial transform included.
//!
//! ```
//! use rotbatch::align::{IcpOptions, IcpTarget};
//! use rotbatch::{DRotation, DTransform, PointCloud};
//! use glam::DVec3;
//!
//! // A bumpy grid as the target, the same grid turned by 3° and shifted as the source.
//! let target = PointCloud::<f64>::from_fn(900, |i| {
//!     let (u, v) = ((i % 30) as f64 * 0.1, (i / 30) as f64 * 0.1);
//!     [u, v, 0.3 * (2.0 * u).sin() * (3.0 * v).cos()]
//! });
//! let moved = DTransform::from_rotation(DRotation::from_rotation_z(3_f64.to_radians()))
//!     .then_translate(DVec3::new(0.05, -0.03, 0.02));
//! let source = target.transformed(&moved.inverse()?)?;
//!
//! let tree = IcpTarget::try_new(&target)?;
//! let options = IcpOptions { max_correspondence_distance: 0.5, ..IcpOptions::default() };
//! let fit = tree.register(&source, &options)?;
//! assert!(fit.converged && fit.fitness == 1.0 && fit.inlier_rmse < 1e-6);
//! let p = DVec3::new(1.0, 2.0, 0.5);
//! assert!((fit.transform.transform_point3(p) - moved.transform_point3(p)).length() < 1e-5);
//! # Ok::<(), rotbatch::Error>(())
//! ```

use glam::{DMat3, DVec3};
use rayon::prelude::*;

mod kdtree;
use kdtree::{Best, KdTree, NONE, Stack};

use super::{AlignOptions, Conditioning, align_points};
use crate::apply::ToAffine3;
use crate::dispatch::{self, Engine, SimdReal, Tier};
use crate::kernel::{Kernel, Simd};
use crate::points::{PointCloud, SoaRef};
use crate::real::Real;
use crate::{DRotation, DTransform, Error, ErrorKind, Result};

/// How an ICP iteration solves for its update.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum IcpMethod {
    /// Closed-form rigid alignment of the pairs (Open3D's
    /// `TransformationEstimationPointToPoint(with_scaling=False)`).
    #[default]
    PointToPoint,
    /// Linearized least squares on the distances along the target normals (Open3D's
    /// `TransformationEstimationPointToPlane` with its default L2 loss). The target needs
    /// normals ([`IcpTarget::try_with_normals`]).
    PointToPlane,
}

/// Settings of an ICP run; [`Default`] gives Open3D's convergence criteria
/// (`relative_fitness = relative_rmse = 1e-6`, `max_iteration = 30`), point-to-point, the
/// identity as initial transform and no distance limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcpOptions {
    /// Point-to-point or point-to-plane.
    pub method: IcpMethod,
    /// Pairs whose distance is not below this are left out (positive; `f64::INFINITY`, the
    /// default, keeps every nearest neighbour). Open3D has no default: pick something like a
    /// few times the point spacing, larger than the initial misalignment.
    pub max_correspondence_distance: f64,
    /// The most updates applied (0 evaluates the initial transform only).
    pub max_iterations: usize,
    /// Stop when the fitness changed by less than this in one iteration (and the RMSE by
    /// less than `relative_rmse`).
    pub relative_fitness: f64,
    /// Stop when the inlier RMSE changed by less than this in one iteration (and the fitness
    /// by less than `relative_fitness`), in the clouds' units.
    pub relative_rmse: f64,
    /// Where the source starts: the transform applied before the first search.
    pub init: DTransform,
}

impl Default for IcpOptions {
    fn default() -> Self {
        Self {
            method: IcpMethod::PointToPoint,
            max_correspondence_distance: f64::INFINITY,
            max_iterations: 30,
            relative_fitness: 1e-6,
            relative_rmse: 1e-6,
            init: DTransform::IDENTITY,
        }
    }
}

/// What an ICP run found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Registration {
    /// Source coordinates to target coordinates (the initial transform included).
    pub transform: DTransform,
    /// Pairs over source points at `transform`.
    pub fitness: f64,
    /// √(Σ d² / pairs) over the pairs at `transform`: the point-to-point distance.
    pub inlier_rmse: f64,
    /// The number of pairs (source points within the maximum distance of the target).
    pub correspondences: usize,
    /// Updates applied.
    pub iterations: usize,
    /// True when the convergence criteria stopped the loop before `max_iterations`.
    pub converged: bool,
}

impl Registration {
    /// The rotation of [`Registration::transform`] (the nearest rotation to its 3×3 part,
    /// which differs from it by rounding only unless the initial transform scaled or
    /// sheared).
    ///
    /// # Errors
    /// [`ErrorKind::NotARotation`] when the 3×3 part is singular (only a singular initial
    /// transform can make it so).
    pub fn rotation(&self) -> Result<DRotation> {
        DRotation::from_matrix_orthonormalized(self.transform.matrix3())
    }
}

/// Fitness, inlier RMSE and pairs of one transform, without iterating (Open3D's
/// `evaluate_registration`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// Pairs over source points.
    pub fitness: f64,
    /// √(Σ d² / pairs), 0 without pairs.
    pub inlier_rmse: f64,
    /// The number of pairs.
    pub correspondences: usize,
}

/// Coordinates beyond this would overflow the squared distances the search compares.
const MAX_COORD: f64 = 1e150;

/// Source points per parallel task: large enough that rayon's per-task cost (~1 µs) is
/// noise beside ~2k tree queries, small enough for both cores to stay busy on 10k points.
/// Fixed, so the sums are added in the same order whatever the thread count.
const CHUNK: usize = 2048;

/// A target cloud prepared for registration: its points (f64), optional normals and the
/// k-d tree over them. Build it once and register any number of sources against it.
pub struct IcpTarget {
    points: Vec<[f64; 3]>,
    normals: Option<Vec<[f64; 3]>>,
    tree: KdTree,
}

impl std::fmt::Debug for IcpTarget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IcpTarget")
            .field("points", &self.points.len())
            .field("normals", &self.normals.is_some())
            .finish_non_exhaustive()
    }
}

/// Refuses an empty cloud, a non-finite point and a coordinate that would overflow a
/// squared distance; `keep` sees every point (as f64) that passed.
fn check_points<T: Real>(
    what: &str,
    p: SoaRef<'_, T>,
    mut keep: impl FnMut([f64; 3]),
) -> Result<()> {
    if p.is_empty() {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("ICP: the {what} has no points"),
        ));
    }
    let (x, y, z) = (p.x(), p.y(), p.z());
    for i in 0..p.len() {
        let v = [x[i].to_f64(), y[i].to_f64(), z[i].to_f64()];
        if !v.iter().all(|c| c.is_finite()) {
            return Err(Error::new(
                ErrorKind::NonFinite,
                format!("ICP: {what} point {i} ({}, {}, {}) is not finite", v[0], v[1], v[2]),
            )
            .at_index(i));
        }
        if v.iter().any(|c| c.abs() > MAX_COORD) {
            return Err(Error::new(
                ErrorKind::OutOfRange,
                format!(
                    "ICP: {what} point {i} ({}, {}, {}) is beyond ±1e150, where squared \
                     distances overflow",
                    v[0], v[1], v[2]
                ),
            )
            .at_index(i));
        }
        keep(v);
    }
    Ok(())
}

impl IcpTarget {
    /// Builds the k-d tree over `points` (f32 or f64; held as f64).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidArgument`] for no points, [`ErrorKind::NonFinite`] naming the
    /// first point with a NaN or infinite coordinate, [`ErrorKind::OutOfRange`] for a
    /// coordinate beyond ±1e150.
    pub fn try_new<'a, T: Real>(points: impl Into<SoaRef<'a, T>>) -> Result<Self> {
        let points = points.into();
        let mut kept = Vec::with_capacity(points.len());
        check_points("target", points, |v| kept.push(v))?;
        let points = kept;
        // The tree indexes points by u32, u32::MAX meaning none.
        if points.len() >= NONE as usize {
            return Err(Error::new(
                ErrorKind::OutOfRange,
                format!("ICP: {} target points, at most {} are supported", points.len(), NONE - 1),
            ));
        }
        let tree = KdTree::new(&points);
        Ok(Self { points, normals: None, tree })
    }

    /// [`IcpTarget::try_new`] with a normal per point, for [`IcpMethod::PointToPlane`].
    /// Normals are used as given (Open3D does not normalize them either); a zero normal
    /// leaves its pair out of the point-to-plane system.
    ///
    /// # Errors
    /// Those of [`IcpTarget::try_new`]; [`ErrorKind::LengthMismatch`] when the counts
    /// differ; [`ErrorKind::NonFinite`] naming the first non-finite normal.
    pub fn try_with_normals<'a, 'b, T: Real>(
        points: impl Into<SoaRef<'a, T>>,
        normals: impl Into<SoaRef<'b, T>>,
    ) -> Result<Self> {
        let (points, normals) = (points.into(), normals.into());
        if points.len() != normals.len() {
            return Err(Error::new(
                ErrorKind::LengthMismatch,
                format!("ICP: {} target points but {} normals", points.len(), normals.len()),
            ));
        }
        let mut t = Self::try_new(points)?;
        let (x, y, z) = (normals.x(), normals.y(), normals.z());
        let mut n = Vec::with_capacity(normals.len());
        for i in 0..normals.len() {
            let v = [x[i].to_f64(), y[i].to_f64(), z[i].to_f64()];
            if !v.iter().all(|c| c.is_finite()) {
                return Err(Error::new(
                    ErrorKind::NonFinite,
                    format!("ICP: target normal {i} ({}, {}, {}) is not finite", v[0], v[1], v[2]),
                )
                .at_index(i));
            }
            n.push(v);
        }
        t.normals = Some(n);
        Ok(t)
    }

    /// The number of target points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always false: a target has at least one point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// True when the target carries normals.
    pub fn has_normals(&self) -> bool {
        self.normals.is_some()
    }

    /// The index of the target point nearest to `p` and its squared distance.
    pub fn nearest(&self, p: [f64; 3]) -> (usize, f64) {
        let mut best = Best { d2: f64::INFINITY, pos: NONE };
        self.tree.nearest(p, &mut best, &mut kdtree::stack());
        (self.tree.index(best.pos) as usize, best.d2)
    }

    /// The `k` target points nearest to `p` (fewer when the target has fewer), nearest
    /// first, as (index, squared distance).
    pub fn nearest_k(&self, p: [f64; 3], k: usize) -> Vec<(usize, f64)> {
        let found = self.tree.nearest_k(p, k);
        found.into_iter().map(|(pos, d2)| (self.tree.index(pos) as usize, d2)).collect()
    }

    /// Fitness and inlier RMSE of `source` moved by `transform` (Open3D's
    /// `evaluate_registration`).
    ///
    /// # Errors
    /// Those of [`IcpTarget::register`] for the source, the distance and the transform.
    pub fn evaluate<'a, T: SimdReal>(
        &self,
        source: impl Into<SoaRef<'a, T>>,
        transform: &DTransform,
        max_correspondence_distance: f64,
    ) -> Result<Evaluation> {
        let source = source.into();
        check_points("source", source, |_| ())?;
        check_distance(max_correspondence_distance)?;
        check_transform("transform", transform)?;
        let engine = Engine::new()?;
        let mut moved = PointCloud::<T>::zeros(source.len());
        engine.par_transform_into(&Coeffs::from(transform), source, &mut moved)?;
        let mut hint = vec![NONE; source.len()];
        let m = self.match_points(
            moved.as_soa(),
            max_correspondence_distance,
            &mut hint,
            engine.tier(),
        )?;
        Ok(m.evaluation(source.len()))
    }

    /// Registers `source` to this target: the transform that moves the source onto it.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidArgument`] for an empty source, a maximum distance that is not
    /// positive (or NaN), a negative or NaN convergence criterion, point-to-plane on a
    /// target without normals, no pairs within the maximum distance (at the initial
    /// transform or after an update), or pairs that do not determine the update (fewer
    /// than 3, all on a line for point-to-point; a singular 6×6 system for point-to-plane,
    /// e.g. a planar target); [`ErrorKind::NonFinite`] naming the first non-finite source
    /// point, or a non-finite initial transform.
    pub fn register<'a, T: SimdReal>(
        &self,
        source: impl Into<SoaRef<'a, T>>,
        options: &IcpOptions,
    ) -> Result<Registration> {
        let source = source.into();
        check_points("source", source, |_| ())?;
        check_distance(options.max_correspondence_distance)?;
        for (name, v) in [
            ("relative_fitness", options.relative_fitness),
            ("relative_rmse", options.relative_rmse),
        ] {
            if v.is_nan() || v < 0.0 {
                return Err(Error::new(
                    ErrorKind::InvalidArgument,
                    format!("ICP: {name} must be zero or positive, got {v}"),
                ));
            }
        }
        check_transform("initial transform", &options.init)?;
        if options.method == IcpMethod::PointToPlane && self.normals.is_none() {
            return Err(Error::new(
                ErrorKind::InvalidArgument,
                "ICP: point-to-plane needs target normals (IcpTarget::try_with_normals; \
                 nx, ny, nz in a file)",
            ));
        }

        let engine = Engine::new()?;
        let n = source.len();
        let max_d = options.max_correspondence_distance;
        let mut transform = options.init;
        let mut moved = PointCloud::<T>::zeros(n);
        engine.par_transform_into(&Coeffs::from(&transform), source, &mut moved)?;
        let mut hint = vec![NONE; n];
        let mut pairs = self.match_points(moved.as_soa(), max_d, &mut hint, engine.tier())?;
        if pairs.source.is_empty() {
            return Err(Error::new(
                ErrorKind::InvalidArgument,
                format!(
                    "ICP: none of the {n} source points is within {max_d} of the target at the \
                     initial transform (a larger max correspondence distance or a better \
                     initial transform?)"
                ),
            ));
        }
        let mut eval = pairs.evaluation(n);
        let mut iterations = 0;
        let mut converged = false;
        while iterations < options.max_iterations {
            let update = match options.method {
                IcpMethod::PointToPoint => solve_point_to_point(&moved, self, &pairs),
                IcpMethod::PointToPlane => solve_point_to_plane(&moved, self, &pairs),
            }
            .map_err(|e| e.context(format!("ICP iteration {}", iterations + 1)))?;
            // Moving the original source by the product (not the moved copy by the update)
            // keeps f32 sources from accumulating a rounding per iteration.
            transform = update * transform;
            engine.par_transform_into(&Coeffs::from(&transform), source, &mut moved)?;
            iterations += 1;
            pairs = self.match_points(moved.as_soa(), max_d, &mut hint, engine.tier())?;
            let prev = eval;
            eval = pairs.evaluation(n);
            if pairs.source.is_empty() {
                return Err(Error::new(
                    ErrorKind::InvalidArgument,
                    format!(
                        "ICP iteration {iterations}: the update moved every source point \
                         farther than {max_d} from the target"
                    ),
                ));
            }
            if (prev.fitness - eval.fitness).abs() < options.relative_fitness
                && (prev.inlier_rmse - eval.inlier_rmse).abs() < options.relative_rmse
            {
                converged = true;
                break;
            }
        }
        Ok(Registration {
            transform,
            fitness: eval.fitness,
            inlier_rmse: eval.inlier_rmse,
            correspondences: eval.correspondences,
            iterations,
            converged,
        })
    }

    /// Nearest target point of every moved source point; pairs closer than `max_d` kept.
    /// `hint` holds each source point's nearest target point of the previous iteration (a
    /// tree position, [`NONE`] for none) and is updated: the distance to it bounds the
    /// search, which is still exact (the old neighbour is kept unless a point is strictly
    /// closer) and lets iterations where points move little skip most of the tree. Chunks
    /// are searched in parallel, each inside `tier`'s entry point ([`MatchChunk`]), and
    /// joined in order, so the pairs and the sum are the same whatever the thread count
    /// and tier.
    fn match_points<T: Real>(
        &self,
        moved: SoaRef<'_, T>,
        max_d: f64,
        hint: &mut [u32],
        tier: Tier,
    ) -> Result<Pairs> {
        let max_d2 = max_d * max_d;
        let (x, y, z) = (moved.x(), moved.y(), moved.z());
        let parts: Vec<Part> = hint
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, hint)| {
                let r = c * CHUNK..c * CHUNK + hint.len();
                let (x, y, z) = (&x[r.clone()], &y[r.clone()], &z[r]);
                let first = (c * CHUNK) as u32;
                dispatch::run::<f64, _>(
                    tier,
                    MatchChunk { tree: &self.tree, x, y, z, hint, first, max_d2 },
                )
            })
            .collect::<Result<_>>()?;
        let total: usize = parts.iter().map(|p| p.source.len()).sum();
        let mut pairs = Pairs {
            source: Vec::with_capacity(total),
            target: Vec::with_capacity(total),
            err2: 0.0,
        };
        for p in parts {
            pairs.source.extend_from_slice(&p.source);
            pairs.target.extend_from_slice(&p.target);
            pairs.err2 += p.err2;
        }
        Ok(pairs)
    }
}

/// The pairs of one chunk of source points.
struct Part {
    source: Vec<u32>,
    target: Vec<u32>,
    err2: f64,
}

/// The correspondence search of one chunk of moved source points as a SIMD kernel: run
/// through [`dispatch::run`], the whole search (explicit stack, no recursion, all inlined)
/// is compiled inside the tier's `#[target_feature]` entry point, so the leaf scans of the
/// k-d tree, written as four-lane f64 arrays, become that tier's vectors. The arithmetic is
/// plain, unfused f64 on every tier, so every tier finds the same neighbours and distances
/// bit for bit.
struct MatchChunk<'a, T> {
    tree: &'a KdTree,
    x: &'a [T],
    y: &'a [T],
    z: &'a [T],
    /// Each point's previous neighbour (tree position), updated.
    hint: &'a mut [u32],
    /// The source index of the chunk's first point.
    first: u32,
    max_d2: f64,
}

impl<T: Real> Kernel<f64> for MatchChunk<'_, T> {
    type Output = Part;

    #[inline(always)]
    fn run<S: Simd<f64>>(self, _: S) -> Part {
        let Self { tree, x, y, z, hint, first, max_d2 } = self;
        let mut part = Part { source: Vec::new(), target: Vec::new(), err2: 0.0 };
        let stack = &mut kdtree::stack();
        for (k, h) in hint.iter_mut().enumerate() {
            let p = [x[k].to_f64(), y[k].to_f64(), z[k].to_f64()];
            let best = nearest_bounded(tree, p, *h, max_d2, stack);
            if best.pos == NONE {
                continue;
            }
            *h = best.pos;
            // Open3D's hybrid search keeps a neighbour when d² < r² (strictly).
            if best.d2 < max_d2 {
                part.source.push(first + k as u32);
                part.target.push(tree.index(best.pos));
                part.err2 += best.d2;
            }
        }
        part
    }
}

/// The nearest target point to `p` no farther than tree position `hint` (when that is
/// within `max_d2`), or else strictly within `max_d2`; `pos` is [`NONE`] only when no point
/// is within `max_d2`.
#[inline(always)]
fn nearest_bounded(tree: &KdTree, p: [f64; 3], hint: u32, max_d2: f64, stack: &mut Stack) -> Best {
    let mut best = Best { d2: max_d2, pos: NONE };
    if hint != NONE {
        let d2 = tree.dist2_to(p, hint);
        if d2 == 0.0 {
            return Best { d2, pos: hint };
        }
        if d2 <= max_d2 {
            best = Best { d2, pos: hint };
        }
    }
    tree.nearest(p, &mut best, stack);
    best
}

/// Builds the target (with normals when given) and registers `source` to it: the one-call
/// form of [`IcpTarget::register`].
///
/// # Errors
/// Those of [`IcpTarget::try_new`], [`IcpTarget::try_with_normals`] and
/// [`IcpTarget::register`].
pub fn register_icp<'a, 'b, 'c, T: SimdReal>(
    source: impl Into<SoaRef<'a, T>>,
    target: impl Into<SoaRef<'b, T>>,
    target_normals: Option<SoaRef<'c, T>>,
    options: &IcpOptions,
) -> Result<Registration> {
    let target = match target_normals {
        Some(n) => IcpTarget::try_with_normals(target, n)?,
        None => IcpTarget::try_new(target)?,
    };
    target.register(source, options)
}

/// The pairs of one search: source and target indices, and the sum of squared distances.
struct Pairs {
    source: Vec<u32>,
    target: Vec<u32>,
    err2: f64,
}

impl Pairs {
    fn evaluation(&self, n: usize) -> Evaluation {
        let k = self.source.len();
        if k == 0 {
            return Evaluation { fitness: 0.0, inlier_rmse: 0.0, correspondences: 0 };
        }
        Evaluation {
            fitness: k as f64 / n as f64,
            inlier_rmse: (self.err2 / k as f64).sqrt(),
            correspondences: k,
        }
    }
}

fn check_distance(d: f64) -> Result<()> {
    // NaN fails the comparison too.
    if d > 0.0 {
        Ok(())
    } else {
        Err(Error::new(
            ErrorKind::InvalidArgument,
            format!("ICP: the max correspondence distance must be positive, got {d}"),
        ))
    }
}

fn check_transform(what: &str, t: &DTransform) -> Result<()> {
    if t.is_finite() {
        Ok(())
    } else {
        Err(Error::new(ErrorKind::NonFinite, format!("ICP: the {what} has a non-finite entry")))
    }
}

/// A [`DTransform`] lowered to the kernel's row-major 3×4 in the source's precision.
struct Coeffs<T>([T; 12]);

impl<T: Real> From<&DTransform> for Coeffs<T> {
    fn from(t: &DTransform) -> Self {
        Self(t.to_affine_coeffs().map(T::from_f64))
    }
}

impl<T: Copy> ToAffine3<T> for Coeffs<T> {
    fn to_affine3(&self) -> [T; 12] {
        self.0
    }
}

fn point<T: Real>(c: &PointCloud<T>, i: u32) -> DVec3 {
    let i = i as usize;
    DVec3::new(c.x()[i].to_f64(), c.y()[i].to_f64(), c.z()[i].to_f64())
}

/// The rigid update (no scale) that best maps the moved source points of `pairs` onto their
/// target points: [`align_points`] (Horn) on the pairs gathered into f64 arrays. Gathering
/// the k pairs costs less than weighting all n points (0 for the unpaired) would, as the
/// unpaired would still need a target point each and pass through the covariance kernel.
fn solve_point_to_point<T: Real>(
    moved: &PointCloud<T>,
    target: &IcpTarget,
    pairs: &Pairs,
) -> Result<DTransform> {
    let k = pairs.source.len();
    let mut s = [Vec::with_capacity(k), Vec::with_capacity(k), Vec::with_capacity(k)];
    let mut t = [Vec::with_capacity(k), Vec::with_capacity(k), Vec::with_capacity(k)];
    for (&i, &j) in pairs.source.iter().zip(&pairs.target) {
        let p = point(moved, i);
        let q = target.points[j as usize];
        for a in 0..3 {
            s[a].push(p[a]);
            t[a].push(q[a]);
        }
    }
    let src = SoaRef::new(&s[0], &s[1], &s[2])?;
    let tgt = SoaRef::new(&t[0], &t[1], &t[2])?;
    let fit = align_points(src, tgt, &AlignOptions::default())
        .map_err(|e| e.context(format!("point-to-point on {k} pairs")))?;
    if fit.conditioning == Conditioning::Collinear {
        return Err(Error::new(
            ErrorKind::InvalidArgument,
            format!(
                "point-to-point: the {k} pairs lie on a line, so the turn about it is \
                 undetermined"
            ),
        ));
    }
    Ok(fit.to_transform())
}

/// One Gauss–Newton step on Σ((sᵢ − tᵢ)·nᵢ)² linearized at the identity: with
/// x = (α, β, γ, t), the residual rᵢ + Jᵢ·x, Jᵢ = (sᵢ × nᵢ, nᵢ); the normal equations
/// JᵀJ·x = −Jᵀr solved by Cholesky, then x turned into Rz(γ)·Ry(β)·Rx(α) and t (Open3D's
/// `TransformationEstimationPointToPlane` with its L2 loss).
// Index loops fill the triangle of the 6×6 as the formulas number it.
#[allow(clippy::needless_range_loop)]
fn solve_point_to_plane<T: Real>(
    moved: &PointCloud<T>,
    target: &IcpTarget,
    pairs: &Pairs,
) -> Result<DTransform> {
    let normals = target.normals.as_deref().ok_or_else(|| {
        Error::new(ErrorKind::InvalidArgument, "point-to-plane: the target has no normals")
    })?;
    // 21 entries of the upper triangle of JᵀJ, then Jᵀr; chunk sums added in order.
    let parts: Vec<[f64; 27]> = (0..pairs.source.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let range = c * CHUNK..((c + 1) * CHUNK).min(pairs.source.len());
            let mut acc = [0.0; 27];
            for k in range {
                let s = point(moved, pairs.source[k]);
                let j = pairs.target[k] as usize;
                let t = DVec3::from_array(target.points[j]);
                let n = DVec3::from_array(normals[j]);
                let r = (s - t).dot(n);
                let sxn = s.cross(n);
                let jac = [sxn.x, sxn.y, sxn.z, n.x, n.y, n.z];
                let mut e = 0;
                for a in 0..6 {
                    for b in a..6 {
                        acc[e] += jac[a] * jac[b];
                        e += 1;
                    }
                }
                for a in 0..6 {
                    acc[21 + a] += jac[a] * r;
                }
            }
            acc
        })
        .collect();
    let mut acc = [0.0; 27];
    for p in &parts {
        for (a, v) in acc.iter_mut().zip(p) {
            *a += v;
        }
    }
    let mut m = [[0.0; 6]; 6];
    let mut e = 0;
    for a in 0..6 {
        for b in a..6 {
            m[a][b] = acc[e];
            m[b][a] = acc[e];
            e += 1;
        }
    }
    let rhs: [f64; 6] = std::array::from_fn(|a| -acc[21 + a]);
    let x = solve_spd6(m, rhs).ok_or_else(|| {
        Error::new(
            ErrorKind::InvalidArgument,
            format!(
                "point-to-plane: the {} pairs do not determine all six degrees of freedom \
                 (a planar or linear target, or too few pairs)",
                pairs.source.len()
            ),
        )
    })?;
    let r =
        DMat3::from_rotation_z(x[2]) * DMat3::from_rotation_y(x[1]) * DMat3::from_rotation_x(x[0]);
    Ok(DTransform::from_mat3_translation(r, DVec3::new(x[3], x[4], x[5])))
}

/// Solves A·x = b for a symmetric positive definite 6×6 A by Cholesky; `None` when a pivot
/// falls below 1e-12 of the largest diagonal entry (A singular or nearly so: the normal
/// equations do not pin every degree of freedom) or anything is not finite.
// The textbook's index loops.
#[allow(clippy::needless_range_loop)]
fn solve_spd6(a: [[f64; 6]; 6], b: [f64; 6]) -> Option<[f64; 6]> {
    let scale = (0..6).map(|i| a[i][i]).fold(0.0, f64::max);
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let mut l = [[0.0; 6]; 6];
    for i in 0..6 {
        for j in 0..=i {
            let s = a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if s.is_nan() || s <= 1e-12 * scale {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0; 6];
    for i in 0..6 {
        y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = [0.0; 6];
    for i in (0..6).rev() {
        x[i] = (y[i] - (i + 1..6).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The search on every tier gives the pairs and the sum of the scalar tier, bit for
    /// bit, and both agree with a brute-force f64 search; a second pass with the hints of
    /// the first finds the same again.
    #[test]
    fn every_tier_finds_the_same_pairs_as_brute_force() {
        let target = PointCloud::<f64>::from_fn(5000, |i| {
            let (u, v) = ((i % 71) as f64 * 0.13, (i / 71) as f64 * 0.11);
            [u, v, 0.4 * (1.7 * u).sin() * (2.3 * v).cos()]
        });
        let moved = PointCloud::<f32>::from_fn(3000, |i| {
            let f = i as f64;
            [(f * 0.37).sin() * 5.0 + 4.5, (f * 0.11).cos() * 4.0 + 3.8, (f * 0.05).sin()]
                .map(|v| v as f32)
        });
        let tree = IcpTarget::try_new(&target).unwrap();
        let max_d = 0.3;
        let mut want = (Vec::new(), Vec::new(), 0.0);
        for i in 0..moved.len() {
            let q = moved.get(i).unwrap().map(f64::from);
            let (_, d2) = (0..target.len())
                .map(|j| {
                    let p = target.get(j).unwrap();
                    let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
                    (j, d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
                })
                .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
            if d2 < max_d * max_d {
                want.0.push(i as u32);
                want.1.push(d2);
                want.2 += d2;
            }
        }
        assert!(want.0.len() > 200 && want.0.len() < moved.len(), "{}", want.0.len());
        let mut scalar = None;
        for tier in Tier::available() {
            let mut hint = vec![NONE; moved.len()];
            for pass in 0..2 {
                let p = tree.match_points(moved.as_soa(), max_d, &mut hint, tier).unwrap();
                assert_eq!(p.source, want.0, "{tier} pass {pass}");
                let d2: Vec<f64> = p
                    .source
                    .iter()
                    .zip(&p.target)
                    .map(|(&i, &j)| {
                        let q = moved.get(i as usize).unwrap().map(f64::from);
                        let t = target.get(j as usize).unwrap();
                        let d = [q[0] - t[0], q[1] - t[1], q[2] - t[2]];
                        d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
                    })
                    .collect();
                assert_eq!(d2, want.1, "{tier} pass {pass}");
                assert!((p.err2 - want.2).abs() <= 1e-12 * want.2);
                let s = scalar.get_or_insert_with(|| (p.source.clone(), p.target.clone(), p.err2));
                assert_eq!((&s.0, &s.1, s.2), (&p.source, &p.target, p.err2), "{tier}");
            }
        }
    }

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn cholesky_solves_a_known_system() {
        // A = Mᵀ·M + I for an arbitrary M is SPD; check A·x = b.
        let mut a = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                a[i][j] = (0..6)
                    .map(|k| ((k * 7 + i * 3) % 5) as f64 * ((k * 7 + j * 3) % 5) as f64)
                    .sum::<f64>();
            }
            a[i][i] += 1.0;
        }
        let b = [1.0, -2.0, 3.0, 0.5, -0.25, 4.0];
        let x = solve_spd6(a, b).unwrap();
        for i in 0..6 {
            let ax: f64 = (0..6).map(|j| a[i][j] * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-9, "row {i}: {ax} vs {}", b[i]);
        }
        let mut singular = a;
        singular[5] = singular[4];
        for i in 0..6 {
            singular[i][5] = singular[i][4];
        }
        assert!(solve_spd6(singular, b).is_none());
    }
}
