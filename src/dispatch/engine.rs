//! [`Engine`]: a tier and a store/thread policy, with the batch operations on top.

use super::{SimdReal, Tier};
use crate::kernel::ops::{AosInPlace3, InPlace2, InPlace3, OutOfPlace2, OutOfPlace3};
use crate::kernel::{Affine, Affine2, Identity, Map2, Map3, Matrix, QuatSandwich, Touch};
use crate::points::{AosPoints, Soa2Mut, Soa2Ref, SoaMut, SoaRef};
use crate::{Error, ErrorKind, Real, Result, par};

/// Which stores out-of-place kernels use for their output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StorePolicy {
    /// Streaming (non-temporal) stores once the output reaches
    /// [`Engine::stream_threshold_bytes`], ordinary stores below (streaming is ~1.8× faster
    /// out of cache, slower in it).
    #[default]
    Auto,
    /// Always ordinary stores.
    Ordinary,
    /// Always streaming stores (where the tier has them: AVX2, AVX-512).
    Streaming,
}

/// Default parallel threshold in points: below it two threads lose to one on these
/// machines (rayon costs ~0.6 µs per call inside its pool, ~2.7 µs from outside; measured
/// at 100k f32 points: 1 thread 1.63–1.65 Gpoints/s, 2 threads 1.58–1.80 — a tie).
pub const DEFAULT_PAR_THRESHOLD: usize = 1 << 17;

/// Default streaming-store threshold: bytes of output (3 MiB = 262 144 f32 points).
///
/// Measured on the 2-vCPU Sapphire Rapids box (AVX-512, f32, min of 15 runs): at 100k points
/// ordinary stores copy at 1.63 Gpoints/s and streaming at 1.38; at 250k–1M they tie on one
/// thread and streaming wins on two (250k: 2.42 vs 2.03; 1M: 2.07 vs 1.07); at 10M streaming
/// is ~1.8× faster. The output then no longer fits in one core's 2 MiB L2.
pub const DEFAULT_STREAM_THRESHOLD_BYTES: usize = 3 << 20;

/// Points per parallel chunk are a multiple of this: a multiple of every tier's lane count,
/// and 64 points × 4 bytes keeps every chunk start 64-byte aligned in an aligned cloud.
pub const CHUNK_QUANTUM: usize = 64;

/// A SIMD tier plus store and thread policy; every batch operation runs on exactly
/// [`Engine::tier`] (no silent fallback), so the tier that ran is always known.
///
/// ```
/// use rotbatch::dispatch::{Engine, Tier};
/// use rotbatch::points::PointCloud;
///
/// let mut cloud = PointCloud::from_aos(&[[1.0_f32, 0.0, 0.0], [0.0, 1.0, 0.0]]);
/// // 90° about z, row-major.
/// let m = [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
/// let engine = Engine::with_tier(Tier::Scalar)?;
/// engine.matrix_in_place(&m, &mut cloud)?;
/// assert_eq!(cloud.to_aos(), vec![[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]);
/// assert_eq!(engine.tier(), Tier::Scalar);
///
/// // Caller-owned SoA slices, no copy; the best tier; two threads from the caller's pool.
/// let (mut x, mut y, mut z) = (vec![1.0_f32; 300_000], vec![0.0; 300_000], vec![0.0; 300_000]);
/// let pts = rotbatch::SoaMut::new(&mut x, &mut y, &mut z)?;
/// let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
/// let best = Engine::best();
/// pool.install(|| best.par_matrix_in_place(&m, pts))?;
/// assert!(y.iter().all(|&v| v == 1.0) && x.iter().all(|&v| v == 0.0));
/// # Ok::<(), rotbatch::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Engine {
    tier: Tier,
    stores: StorePolicy,
    stream_threshold: usize,
    par_threshold: usize,
}

#[inline]
fn check_finite<T: SimdReal>(what: &str, c: &[T]) -> Result<()> {
    // Branch-free fast path; the position is only looked for on failure.
    if c.iter().fold(true, |ok, v| ok & v.is_finite()) {
        return Ok(());
    }
    match c.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::new(
            ErrorKind::NonFinite,
            format!("{what} coefficient {i} is {}, expected a finite number", c[i]),
        )
        .at_index(i)),
    }
}

#[inline]
fn check_same_len(src: usize, dst: usize) -> Result<()> {
    if src == dst {
        Ok(())
    } else {
        Err(Error::new(
            ErrorKind::LengthMismatch,
            format!("source has {src} points but destination has {dst}"),
        ))
    }
}

impl Default for Engine {
    /// [`Engine::best`].
    fn default() -> Self {
        Engine::best()
    }
}

impl Engine {
    /// The engine on the tier `ROTBATCH_TIER` names, or [`Tier::best`] if it is unset;
    /// an [`ErrorKind::Tier`] error if the variable names an unknown or unsupported tier.
    pub fn new() -> Result<Self> {
        Ok(Self::on(Tier::from_env()?))
    }

    /// The engine on [`Tier::best`], ignoring the environment.
    pub fn best() -> Self {
        Self::on(Tier::best())
    }

    /// The engine on `tier`; an [`ErrorKind::Tier`] error if this CPU cannot run it.
    pub fn with_tier(tier: Tier) -> Result<Self> {
        Ok(Self::on(tier.check()?))
    }

    fn on(tier: Tier) -> Self {
        Engine {
            tier,
            stores: StorePolicy::Auto,
            stream_threshold: DEFAULT_STREAM_THRESHOLD_BYTES,
            par_threshold: DEFAULT_PAR_THRESHOLD,
        }
    }

    /// The tier every operation of this engine runs on.
    pub fn tier(&self) -> Tier {
        self.tier
    }

    /// The same engine with store policy `p`.
    #[must_use]
    pub fn with_store_policy(mut self, p: StorePolicy) -> Self {
        self.stores = p;
        self
    }

    /// The store policy.
    pub fn store_policy(&self) -> StorePolicy {
        self.stores
    }

    /// The same engine with [`StorePolicy::Auto`] switching to streaming stores once an
    /// operation writes `bytes` bytes of output (all three coordinate arrays together).
    #[must_use]
    pub fn with_stream_threshold_bytes(mut self, bytes: usize) -> Self {
        self.stream_threshold = bytes;
        self
    }

    /// Output size in bytes from which [`StorePolicy::Auto`] uses streaming stores.
    pub fn stream_threshold_bytes(&self) -> usize {
        self.stream_threshold
    }

    /// The same engine with `par_*` operations splitting work from `n` points on.
    #[must_use]
    pub fn with_par_threshold(mut self, n: usize) -> Self {
        self.par_threshold = n;
        self
    }

    /// Points from which `par_*` operations split work across the current rayon pool.
    pub fn par_threshold(&self) -> usize {
        self.par_threshold
    }

    /// Whether an out-of-place operation over `n` 3D points of type `T` uses streaming
    /// stores.
    pub fn streams<T: Real>(&self, n: usize) -> bool {
        match self.stores {
            StorePolicy::Auto => {
                n.saturating_mul(3 * std::mem::size_of::<T>()) >= self.stream_threshold
            }
            StorePolicy::Ordinary => false,
            StorePolicy::Streaming => true,
        }
    }

    // ---- generic over the map ----

    /// Applies `map` to every point in place, on one thread.
    pub fn map_in_place<'a, T: SimdReal, M: Map3<T>>(
        &self,
        map: M,
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        check_finite("transform", map.coeffs())?;
        self.run_in_place(map, pts.into())
    }

    pub(crate) fn run_in_place<T: SimdReal, M: Map3<T>>(
        &self,
        map: M,
        pts: SoaMut<'_, T>,
    ) -> Result<()> {
        super::run(self.tier, InPlace3 { map, xyz: pts.into_slices() })
    }

    /// Applies `map` to every point of `src`, writing `dst`, on one thread.
    pub fn map<'a, 'b, T: SimdReal, M: Map3<T>>(
        &self,
        map: M,
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        let (src, dst) = (src.into(), dst.into());
        check_finite("transform", map.coeffs())?;
        check_same_len(src.len(), dst.len())?;
        let stream = self.streams::<T>(src.len());
        self.run_out_of_place(map, src, dst, stream)
    }

    pub(crate) fn run_out_of_place<T: SimdReal, M: Map3<T>>(
        &self,
        map: M,
        src: SoaRef<'_, T>,
        dst: SoaMut<'_, T>,
        stream: bool,
    ) -> Result<()> {
        super::run(
            self.tier,
            OutOfPlace3 { map, src: src.slices(), dst: dst.into_slices(), stream },
        )
    }

    /// [`Engine::map_in_place`] split across the current rayon pool above
    /// [`Engine::par_threshold`]; bit-identical to the one-thread result.
    pub fn par_map_in_place<'a, T: SimdReal, M: Map3<T>>(
        &self,
        map: M,
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        check_finite("transform", map.coeffs())?;
        par::map3_in_place(self, map, pts.into())
    }

    /// [`Engine::map`] split across the current rayon pool above [`Engine::par_threshold`].
    pub fn par_map<'a, 'b, T: SimdReal, M: Map3<T>>(
        &self,
        map: M,
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        let (src, dst) = (src.into(), dst.into());
        check_finite("transform", map.coeffs())?;
        check_same_len(src.len(), dst.len())?;
        par::map3(self, map, src, dst)
    }

    /// Applies `map` to interleaved points in place (`[[T; 3]]`, `[Vec3]`, `[DVec3]`).
    pub fn map_aos_in_place<T: SimdReal, M: Map3<T>, P: AosPoints<T> + ?Sized>(
        &self,
        map: M,
        pts: &mut P,
    ) -> Result<()> {
        check_finite("transform", map.coeffs())?;
        self.run_aos(map, pts.as_arrays_mut())
    }

    pub(crate) fn run_aos<T: SimdReal, M: Map3<T>>(
        &self,
        map: M,
        pts: &mut [[T; 3]],
    ) -> Result<()> {
        super::run(self.tier, AosInPlace3 { map, pts })
    }

    /// [`Engine::map_aos_in_place`] split across the current rayon pool.
    pub fn par_map_aos_in_place<T: SimdReal, M: Map3<T>, P: AosPoints<T> + ?Sized>(
        &self,
        map: M,
        pts: &mut P,
    ) -> Result<()> {
        check_finite("transform", map.coeffs())?;
        par::map3_aos_in_place(self, map, pts.as_arrays_mut())
    }

    /// Applies a planar `map` to every point in place.
    pub fn map2_in_place<'a, T: SimdReal, M: Map2<T>>(
        &self,
        map: M,
        pts: impl Into<Soa2Mut<'a, T>>,
    ) -> Result<()> {
        check_finite("planar transform", map.coeffs())?;
        super::run(self.tier, InPlace2 { map, xy: pts.into().into_slices() })
    }

    /// [`Engine::map2_in_place`] split across the current rayon pool above
    /// [`Engine::par_threshold`].
    pub fn par_map2_in_place<'a, T: SimdReal, M: Map2<T>>(
        &self,
        map: M,
        pts: impl Into<Soa2Mut<'a, T>>,
    ) -> Result<()> {
        check_finite("planar transform", map.coeffs())?;
        let [x, y] = pts.into().into_slices();
        par::map2_in_place(self.par_threshold, x, y, |x: &mut [T], y: &mut [T]| {
            super::run(self.tier, InPlace2 { map, xy: [x, y] })
        })
    }

    /// Applies a planar `map` to every point of `src`, writing `dst`.
    pub fn map2<'a, 'b, T: SimdReal, M: Map2<T>>(
        &self,
        map: M,
        src: impl Into<Soa2Ref<'a, T>>,
        dst: impl Into<Soa2Mut<'b, T>>,
    ) -> Result<()> {
        let (src, dst) = (src.into(), dst.into());
        check_finite("planar transform", map.coeffs())?;
        check_same_len(src.len(), dst.len())?;
        super::run(self.tier, OutOfPlace2 { map, src: src.slices(), dst: dst.into_slices() })
    }

    // ---- named operations ----

    /// Rotates (or linearly maps) every point in place by the row-major 3×3 matrix `m`.
    pub fn matrix_in_place<'a, T: SimdReal>(
        &self,
        m: &[T; 9],
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        self.map_in_place(Matrix(*m), pts)
    }

    /// `dst = m · src` for the row-major 3×3 matrix `m`.
    pub fn matrix<'a, 'b, T: SimdReal>(
        &self,
        m: &[T; 9],
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        self.map(Matrix(*m), src, dst)
    }

    /// [`Engine::matrix_in_place`] across the current rayon pool.
    pub fn par_matrix_in_place<'a, T: SimdReal>(
        &self,
        m: &[T; 9],
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        self.par_map_in_place(Matrix(*m), pts)
    }

    /// [`Engine::matrix`] across the current rayon pool.
    pub fn par_matrix<'a, 'b, T: SimdReal>(
        &self,
        m: &[T; 9],
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        self.par_map(Matrix(*m), src, dst)
    }

    /// Applies the row-major 3×4 affine `a` (rotation, scale, translation fused) in place.
    pub fn affine_in_place<'a, T: SimdReal>(
        &self,
        a: &[T; 12],
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        self.map_in_place(Affine(*a), pts)
    }

    /// `dst = A · [src; 1]` for the row-major 3×4 affine `a`.
    pub fn affine<'a, 'b, T: SimdReal>(
        &self,
        a: &[T; 12],
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        self.map(Affine(*a), src, dst)
    }

    /// [`Engine::affine_in_place`] across the current rayon pool.
    pub fn par_affine_in_place<'a, T: SimdReal>(
        &self,
        a: &[T; 12],
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        self.par_map_in_place(Affine(*a), pts)
    }

    /// [`Engine::affine`] across the current rayon pool.
    pub fn par_affine<'a, 'b, T: SimdReal>(
        &self,
        a: &[T; 12],
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        self.par_map(Affine(*a), src, dst)
    }

    /// Rotates every point in place by the 3×3 matrix `m` about the pivot `c`, in one pass
    /// (the pivot is folded into an affine map, see [`Affine::about_pivot`]).
    pub fn matrix_about_in_place<'a, T: SimdReal>(
        &self,
        m: &[T; 9],
        c: [T; 3],
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        check_finite("pivot", &c)?;
        self.map_in_place(Affine::about_pivot(m, c), pts)
    }

    /// Quaternion sandwich `q p q̄` in place, `q = [w, x, y, z]` (unit for a rotation).
    /// Kept for comparison and per-call use: for one rotation applied to many points the
    /// matrix kernel is faster (convert once, then [`Engine::matrix_in_place`]).
    pub fn quat_in_place<'a, T: SimdReal>(
        &self,
        q: &[T; 4],
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        self.map_in_place(QuatSandwich(*q), pts)
    }

    /// Quaternion sandwich `dst = q src q̄`, `q = [w, x, y, z]`.
    pub fn quat<'a, 'b, T: SimdReal>(
        &self,
        q: &[T; 4],
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        self.map(QuatSandwich(*q), src, dst)
    }

    /// [`Engine::quat_in_place`] across the current rayon pool.
    pub fn par_quat_in_place<'a, T: SimdReal>(
        &self,
        q: &[T; 4],
        pts: impl Into<SoaMut<'a, T>>,
    ) -> Result<()> {
        self.par_map_in_place(QuatSandwich(*q), pts)
    }

    /// [`Engine::quat`] across the current rayon pool.
    pub fn par_quat<'a, 'b, T: SimdReal>(
        &self,
        q: &[T; 4],
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        self.par_map(QuatSandwich(*q), src, dst)
    }

    /// Rotates interleaved points in place by the 3×3 matrix `m`.
    pub fn aos_matrix_in_place<T: SimdReal, P: AosPoints<T> + ?Sized>(
        &self,
        m: &[T; 9],
        pts: &mut P,
    ) -> Result<()> {
        self.map_aos_in_place(Matrix(*m), pts)
    }

    /// Applies the 3×4 affine `a` to interleaved points in place.
    pub fn aos_affine_in_place<T: SimdReal, P: AosPoints<T> + ?Sized>(
        &self,
        a: &[T; 12],
        pts: &mut P,
    ) -> Result<()> {
        self.map_aos_in_place(Affine(*a), pts)
    }

    /// [`Engine::aos_matrix_in_place`] across the current rayon pool.
    pub fn par_aos_matrix_in_place<T: SimdReal, P: AosPoints<T> + ?Sized>(
        &self,
        m: &[T; 9],
        pts: &mut P,
    ) -> Result<()> {
        self.par_map_aos_in_place(Matrix(*m), pts)
    }

    /// [`Engine::aos_affine_in_place`] across the current rayon pool.
    pub fn par_aos_affine_in_place<T: SimdReal, P: AosPoints<T> + ?Sized>(
        &self,
        a: &[T; 12],
        pts: &mut P,
    ) -> Result<()> {
        self.par_map_aos_in_place(Affine(*a), pts)
    }

    /// Quaternion sandwich on interleaved points in place, `q = [w, x, y, z]`.
    pub fn aos_quat_in_place<T: SimdReal, P: AosPoints<T> + ?Sized>(
        &self,
        q: &[T; 4],
        pts: &mut P,
    ) -> Result<()> {
        self.map_aos_in_place(QuatSandwich(*q), pts)
    }

    /// Applies the planar row-major 2×3 affine `a` in place (see [`Affine2::rotation`]).
    pub fn affine2_in_place<'a, T: SimdReal>(
        &self,
        a: &[T; 6],
        pts: impl Into<Soa2Mut<'a, T>>,
    ) -> Result<()> {
        self.map2_in_place(Affine2(*a), pts)
    }

    /// [`Engine::map2`] split across the current rayon pool above [`Engine::par_threshold`].
    pub fn par_map2<'a, 'b, T: SimdReal, M: Map2<T>>(
        &self,
        map: M,
        src: impl Into<Soa2Ref<'a, T>>,
        dst: impl Into<Soa2Mut<'b, T>>,
    ) -> Result<()> {
        let (src, dst) = (src.into(), dst.into());
        check_finite("planar transform", map.coeffs())?;
        check_same_len(src.len(), dst.len())?;
        let [sx, sy] = src.slices();
        let [dx, dy] = dst.into_slices();
        par::map2(self.par_threshold, [sx, sy], [dx, dy], |s: [&[T]; 2], d: [&mut [T]; 2]| {
            super::run(self.tier, OutOfPlace2 { map, src: s, dst: d })
        })
    }

    /// [`Engine::affine2`] across the current rayon pool.
    pub fn par_affine2<'a, 'b, T: SimdReal>(
        &self,
        a: &[T; 6],
        src: impl Into<Soa2Ref<'a, T>>,
        dst: impl Into<Soa2Mut<'b, T>>,
    ) -> Result<()> {
        self.par_map2(Affine2(*a), src, dst)
    }

    /// [`Engine::affine2_in_place`] across the current rayon pool.
    pub fn par_affine2_in_place<'a, T: SimdReal>(
        &self,
        a: &[T; 6],
        pts: impl Into<Soa2Mut<'a, T>>,
    ) -> Result<()> {
        self.par_map2_in_place(Affine2(*a), pts)
    }

    /// Planar `dst = A · [src; 1]` for the row-major 2×3 affine `a`.
    pub fn affine2<'a, 'b, T: SimdReal>(
        &self,
        a: &[T; 6],
        src: impl Into<Soa2Ref<'a, T>>,
        dst: impl Into<Soa2Mut<'b, T>>,
    ) -> Result<()> {
        self.map2(Affine2(*a), src, dst)
    }

    /// The memory roof: copies x, y, z from `src` to `dst` with the same loop and store
    /// policy as the out-of-place kernels, so "fraction of roof" compares like with like.
    pub fn copy<'a, 'b, T: SimdReal>(
        &self,
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        self.map(Identity, src, dst)
    }

    /// [`Engine::copy`] across the current rayon pool.
    pub fn par_copy<'a, 'b, T: SimdReal>(
        &self,
        src: impl Into<SoaRef<'a, T>>,
        dst: impl Into<SoaMut<'b, T>>,
    ) -> Result<()> {
        self.par_map(Identity, src, dst)
    }

    /// The in-place memory roof: reads and rewrites every coordinate unchanged (see
    /// [`Touch`]), so in-place kernels can be quoted as a fraction of it.
    pub fn touch_in_place<'a, T: SimdReal>(&self, pts: impl Into<SoaMut<'a, T>>) -> Result<()> {
        self.map_in_place(Touch, pts)
    }

    /// [`Engine::touch_in_place`] across the current rayon pool.
    pub fn par_touch_in_place<'a, T: SimdReal>(&self, pts: impl Into<SoaMut<'a, T>>) -> Result<()> {
        self.par_map_in_place(Touch, pts)
    }
}
