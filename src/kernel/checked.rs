//! The fused check-and-apply drivers of the validated per-point functions: a branch-free
//! test per chunk (a [`Check`]) computed in the same pass as the rotation, and the
//! read-only chunk tests of the in-place pre-pass. What a failing chunk means (refuse,
//! rescale, skip) is the batch module's validation policy.

use super::per_point::{
    AnyTier, RotOp, load_k, load_k_partial, nonfinite_term, pick_axes, store3, store3_partial,
};
use super::simd::{Kernel, MAX_LANES, Simd};
use crate::Real;

/// A per-lane measure of how far an element is from what the tier op handles exactly: the
/// chunk is clean when the measures sum to at most [`Check::budget`] (a sufficient test —
/// each term is then within budget — written in adds and multiplies so it runs on every
/// tier; NaN and infinity make the sum fail).
pub(crate) trait Check<T: Real, const K: usize>: Copy {
    /// `acc` plus the measure of `v` (a multiply-add into the running sum).
    fn accumulate<S: Simd<T>>(&self, s: S, acc: S::V, v: [S::V; K]) -> S::V;
    fn budget(&self) -> T;
}

/// `(|q|² − 1)²` against `tol²`.
#[derive(Clone, Copy)]
pub(crate) struct UnitCheck<T>(pub(crate) T);

impl<T: Real> Check<T, 4> for UnitCheck<T> {
    #[inline(always)]
    fn accumulate<S: Simd<T>>(&self, s: S, acc: S::V, q: [S::V; 4]) -> S::V {
        // The same |q|² as the renormalizing op's, so the compiler computes it once.
        let n2 =
            s.mul_add(q[3], q[3], s.mul_add(q[2], q[2], s.mul_add(q[1], q[1], s.mul(q[0], q[0]))));
        let d = s.sub(n2, s.splat(T::ONE));
        s.mul_add(d, d, acc)
    }
    fn budget(&self) -> T {
        // 1% inside the tolerance, so an element at its very edge, where the tier's rounding
        // of |q|² could differ from the per-element test's, is left to the exact test.
        let t = self.0 * T::from_f64(0.99);
        t * t
    }
}

/// Sum of squared inputs against `limit²` (angles or times within the vector sine's range).
#[derive(Clone, Copy)]
pub(crate) struct RangeCheck<T>(pub(crate) T);

impl<T: Real, const K: usize> Check<T, K> for RangeCheck<T> {
    #[inline(always)]
    fn accumulate<S: Simd<T>>(&self, s: S, acc: S::V, v: [S::V; K]) -> S::V {
        v.iter().fold(acc, |acc, &x| s.mul_add(x, x, acc))
    }
    fn budget(&self) -> T {
        let t = self.0 * T::from_f64(0.99);
        t * t
    }
}

/// The running per-chunk sum of [`ChunkCheck`] and the pre-pass: the check's measure and
/// [`nonfinite_term`] of the point, in one accumulator (the term is exactly 0 while every
/// point is finite and NaN otherwise, which fails the verdict's `≤` as the measure's NaN
/// does). One sum instead of two (the measure's and `x·0` over the coordinates) took two
/// operations a vector and a compare a chunk off the fused loop.
#[inline(always)]
fn accumulate<T: Real, S: Simd<T>, C: Check<T, K>, const K: usize>(
    s: S,
    check: &C,
    acc: S::V,
    v: [S::V; K],
    p: [S::V; 3],
) -> S::V {
    s.add(check.accumulate(s, acc, v), nonfinite_term(s, p))
}

/// The verdict on a chunk's sum, lanes added in order (the same on every path, so a chunk
/// is judged alike wherever it is checked).
#[inline(always)]
fn verdict<T: Real, S: Simd<T>, C: Check<T, K>, const K: usize>(
    s: S,
    check: &C,
    acc: S::V,
) -> bool {
    lanes_ok(s, check, acc, S::LANES)
}

/// Whether the first `r` lanes of `acc` sum to within the budget (NaN fails).
#[inline(always)]
fn lanes_ok<T: Real, S: Simd<T>, C: Check<T, K>, const K: usize>(
    s: S,
    check: &C,
    acc: S::V,
    r: usize,
) -> bool {
    let mut b = [T::ZERO; MAX_LANES];
    s.store(&mut b, acc);
    b[..r].iter().fold(T::ZERO, |acc, &v| acc + v) <= check.budget()
}

/// The verdict on a partial vector of `r` elements (masked-off lanes, loaded as zeros, are
/// left out of the sum): the tail is then tested and rotated like any whole vector.
#[inline(always)]
fn tail_ok<T: Real, S: Simd<T>, C: Check<T, K>, const K: usize>(
    s: S,
    check: &C,
    v: [S::V; K],
    p: [S::V; 3],
    r: usize,
) -> bool {
    lanes_ok(s, check, accumulate(s, check, s.splat(T::ZERO), v, p), r)
}

/// How far ahead of every input stream [`checked_drive`] prefetches, in bytes: the fused
/// per-point kernels read five to seven streams and compute much more per byte than a copy,
/// so fewer of their loads are in flight than the hardware prefetcher needs. Measured
/// (AVX-512, f32, 10M points, 2 threads, `Strict`, fraction of the traffic roof, two rounds
/// each on the loaded shared machine): deskew 0.61–0.71 without, 0.82–1.06 at 4 KiB,
/// 0.97–1.04 at 8 KiB; per-point quaternions 0.77–0.88 without, 0.95–1.09 at 4 KiB; Euler
/// 0.7–0.79 whatever the distance (it is bound by its three sines and cosines). On an
/// AVX2 EPYC host (same run, 4 KiB and 8 KiB binaries alternating, four rounds, medians):
/// per-point quaternions 0.89 → 0.955, Euler 0.81 → 0.825, deskew 0.815 → 0.835; in place
/// and at 1M points no change beyond the noise.
pub(crate) const CHECKED_PREFETCH_BYTES: usize = 8192;

/// Spans whose streams total less than this are in the caches, where the prefetches are
/// pure overhead (N = 1k raw sandwich, one thread: 0.27 µs without, 0.45 µs with them).
const PREFETCH_MIN_BYTES: usize = 1 << 20;

/// The prefetch distance in elements for a span of `n` elements over `streams` arrays, or
/// `None` when the span is small enough to sit in the caches.
#[inline(always)]
pub(crate) fn prefetch_distance<T>(n: usize, streams: usize) -> Option<usize> {
    let size = std::mem::size_of::<T>();
    (n.saturating_mul(streams * size) >= PREFETCH_MIN_BYTES)
        .then_some(CHECKED_PREFETCH_BYTES / size)
}

/// Prefetches every stream `at` elements on. Indexed loops over the fixed-size arrays, so
/// they unroll into one `prefetcht0` a stream: the `ins.iter().chain(src.iter())` this
/// replaces stayed a run-time iterator, ~9 instructions a stream and vector (callgrind,
/// `examples/per_point_ir.rs`: the out-of-place traffic roof 14.4 → 5.6 instructions a
/// point, AVX2, f32).
#[inline(always)]
pub(crate) fn prefetch_streams<T: Real, S: Simd<T>, const K: usize>(
    s: S,
    ins: &[&[T]; K],
    src: &[&[T]; 3],
    at: usize,
) {
    for a in ins {
        s.prefetch(a.as_ptr().wrapping_add(at));
    }
    for a in src {
        s.prefetch(a.as_ptr().wrapping_add(at));
    }
}

/// Points a streaming [`checked_drive`] rotates into an L1 stage before streaming them out
/// (a multiple of every lane count).
///
/// Streaming stores issued one vector at a time between a long kernel's arithmetic were
/// measured 2–10× slower than ordinary stores on a 2-core AMD EPYC (AVX2) VM, while the
/// traffic roof's back-to-back streaming stores were the fastest pass there: deskew, f32,
/// 10M points, 2 threads, 94–116 ms streaming vector by vector, 38–55 ms with ordinary
/// stores, the roof 14–24 ms (streaming) and 25–35 ms (ordinary). Where the time array sat
/// 0–48 bytes into its page and the outputs 64, so that the next vector's time load matched
/// the last store's address in bits 11..0, streaming took 240–430 ms. Staging gives the
/// streaming stores the roof's pattern: whole lines written back to back. Where the stage
/// sits matters the same way, so [`stage_offset`] places it (per-point strict at 10M
/// points, 2 threads, AVX2: 0.41–0.50 → 0.76–0.87 of its roof; docs/benchmarks.md).
pub(crate) const STAGE: usize = 256;

/// Streams the staged points out to `d` (whole vectors, `d` at most [`STAGE`] long), the
/// second half of a staged block.
#[inline(always)]
pub(crate) fn flush_stage<T: Real, S: Simd<T>>(s: S, stage: [&[T]; 3], d: [&mut [T]; 3]) {
    // One array at a time, its alignment tested once: the loop over the three with a test
    // per streaming store took twelve instructions a vector more (callgrind,
    // `examples/per_point_ir`; docs/benchmarks.md).
    for (d, st) in d.into_iter().zip(stage) {
        s.stream_copy(d, st);
    }
}

/// Elements of slack in the stage buffer: one block's bytes plus a cache line, so the stage
/// can start at any line of a block's span of addresses.
const STAGE_SLACK: usize = STAGE + 64;

/// Where the stage starts in its buffer (in elements): at the cache line, counted modulo a
/// block's bytes (`L = STAGE·size_of::<T>()`), farthest from every stream's own.
///
/// A load whose address matches a pending store's in bits 11..0 waits for that store (4K
/// aliasing). Block starts are `L` bytes apart, so within a block a stream and the stage
/// keep one distance modulo `L`; near zero, each stage store or load meets a store of the
/// stream, and a streaming store waits long. Which layout met that varied with the stack
/// frame of each kernel instantiation, so the stage is now placed at run time.
fn stage_offset<T>(buf: *const T, streams: impl Iterator<Item = usize> + Clone) -> usize {
    let size = std::mem::size_of::<T>();
    let l = STAGE * size;
    let base = buf as usize;
    let dist = |a: usize, b: usize| {
        let d = a.wrapping_sub(b) % l;
        d.min(l - d)
    };
    let line = |k: usize| base.div_ceil(64) * 64 + 64 * k;
    let best = (0..l / 64)
        .max_by_key(|&k| streams.clone().map(|a| dist(line(k), a)).min().unwrap_or(l))
        .unwrap_or(0);
    (line(best) - base) / size
}

/// One block of whole vectors: `op` over `ins`/`src` into `out` (all of `out`'s length, a
/// multiple of `LANES`), with the chunk sums when `CHECKED`. Every slice is cut to one
/// length and the loop bound is `j + LANES <= m`, so the compiler proves each load and
/// store in bounds: the loop over the whole span it replaces kept a length test a load and
/// a store (callgrind, `examples/per_point_ir`, see the per-point notes in
/// docs/benchmarks.md). The loop takes a cache line of every stream a step (two vectors on
/// AVX2) and prefetches each stream once a line, not once a vector.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn block<T: Real, S: Simd<T>, const K: usize, O, C, const CHECKED: bool>(
    s: S,
    op: &O,
    check: &C,
    ins: [&[T]; K],
    src: [&[T]; 3],
    out: [&mut [T]; 3],
    pf: Option<usize>,
    mut acc: S::V,
) -> S::V
where
    O: RotOp<T, S, K>,
    C: Check<T, K>,
{
    let m = out[0].len();
    let ins: [&[T]; K] = std::array::from_fn(|k| &ins[k][..m]);
    let src: [&[T]; 3] = std::array::from_fn(|k| &src[k][..m]);
    let [ox, oy, oz] = out;
    let (ox, oy, oz) = (&mut ox[..m], &mut oy[..m], &mut oz[..m]);
    // Vectors a cache line (a constant: the inner loop unrolls).
    let line = (64 / (S::LANES * std::mem::size_of::<T>())).max(1);
    let mut j = 0;
    while j + line * S::LANES <= m {
        if let Some(pf) = pf {
            prefetch_streams(s, &ins, &src, j + pf);
        }
        for _ in 0..line {
            acc = step::<T, S, K, O, C, CHECKED>(s, op, check, &ins, &src, [ox, oy, oz], j, acc);
            j += S::LANES;
        }
    }
    while j + S::LANES <= m {
        acc = step::<T, S, K, O, C, CHECKED>(s, op, check, &ins, &src, [ox, oy, oz], j, acc);
        j += S::LANES;
    }
    acc
}

/// One vector of [`block`] at `j`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn step<T: Real, S: Simd<T>, const K: usize, O, C, const CHECKED: bool>(
    s: S,
    op: &O,
    check: &C,
    ins: &[&[T]; K],
    src: &[&[T]; 3],
    out: [&mut [T]; 3],
    j: usize,
    acc: S::V,
) -> S::V
where
    O: RotOp<T, S, K>,
    C: Check<T, K>,
{
    let (v, p) = (load_k(s, ins, j), load_k(s, src, j));
    let (r, acc) =
        if CHECKED { op.apply_checked(s, check, acc, v, p) } else { (op.apply(s, v, p), acc) };
    store3(s, out, j, r);
    acc
}

/// Fused check-and-apply over a span, `chunk` elements at a time (a multiple of every lane
/// count): each vector is tested and rotated in the same pass over the inputs, so they are
/// read once from memory; a partial last vector goes through masked loads and stores and
/// the same code. A chunk that fails the test is still written (with whatever the tier op
/// gives) and its index returned: the caller must redo it element by element. Streaming
/// stores are fenced once, at the end.
///
/// Measured (AVX-512, f32, 10M points, 2 threads, back-to-back runs on the shared
/// machine): `Validation::Normalize` 22.0 → 17.7 ms and `SkipAndFlag` 22.4 → 17.9 ms, the
/// raw sandwich taking 15.5–17.9 ms; fused Euler 25.3 → 17.8 ms, deskew 15.4 → 12.8 ms.
/// Before, each 512-point chunk was checked, then rotated from L1: two dispatches and a
/// store fence per chunk.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn checked_drive<T: Real, S: Simd<T>, const K: usize, O, C>(
    s: S,
    op: O,
    check: C,
    ins: [&[T]; K],
    src: [&[T]; 3],
    dst: [&mut [T]; 3],
    stream: bool,
    chunk: usize,
) -> Vec<usize>
where
    O: RotOp<T, S, K>,
    C: Check<T, K>,
{
    drive_chunks::<T, S, K, O, C, true>(s, op, check, ins, src, dst, stream, chunk)
}

/// Elements of the stage buffer when streaming.
pub(crate) const STAGE_BUF: usize = 3 * STAGE + STAGE_SLACK;

/// The one out-of-place per-point loop: [`checked_drive`] when `CHECKED`, else the raw
/// driver (no sums, no verdicts, an empty result). The stage buffer is only made (and
/// zeroed) when streaming: zeroing it cost ~3000 instructions a call, a third of the
/// N = 1k raw sandwich (callgrind, `examples/per_point_ir raw 1000`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn drive_chunks<T: Real, S: Simd<T>, const K: usize, O, C, const CHECKED: bool>(
    s: S,
    op: O,
    check: C,
    ins: [&[T]; K],
    src: [&[T]; 3],
    dst: [&mut [T]; 3],
    stream: bool,
    chunk: usize,
) -> Vec<usize>
where
    O: RotOp<T, S, K>,
    C: Check<T, K>,
{
    if stream {
        chunks::<T, S, K, O, C, CHECKED, STAGE_BUF>(s, op, check, ins, src, dst, true, chunk)
    } else {
        chunks::<T, S, K, O, C, CHECKED, 0>(s, op, check, ins, src, dst, false, chunk)
    }
}

/// [`drive_chunks`] with a stage buffer of `BUF` elements (0 when not streaming).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn chunks<T: Real, S: Simd<T>, const K: usize, O, C, const CHECKED: bool, const BUF: usize>(
    s: S,
    op: O,
    check: C,
    ins: [&[T]; K],
    src: [&[T]; 3],
    dst: [&mut [T]; 3],
    stream: bool,
    chunk: usize,
) -> Vec<usize>
where
    O: RotOp<T, S, K>,
    C: Check<T, K>,
{
    let n = dst[0].len();
    let ins: [&[T]; K] = std::array::from_fn(|k| &ins[k][..n]);
    let ax = op.axes();
    let src: [&[T]; 3] = std::array::from_fn(|k| &src[ax[k]][..n]);
    let [dx, dy, dz] = pick_axes(dst, ax);
    let (dx, dy, dz) = (&mut dx[..n], &mut dy[..n], &mut dz[..n]);
    let mut redo = Vec::new();
    let pf = prefetch_distance::<T>(n, K + 3);
    let mut stage_buf = [T::ZERO; BUF];
    let off = if stream {
        let outs = [dx.as_ptr(), dy.as_ptr(), dz.as_ptr()].map(|a| a as usize);
        let ins = ins.iter().chain(src.iter()).map(|a| a.as_ptr() as usize);
        stage_offset(stage_buf.as_ptr(), ins.chain(outs))
    } else {
        0
    };
    // Three STAGE-long arrays when streaming, three empty ones (never used) when not.
    let stage = stage_buf.get_mut(off..off + 3 * STAGE).unwrap_or_default();
    let third = stage.len() / 3;
    let (sx, rest) = stage.split_at_mut(third);
    let (sy, sz) = rest.split_at_mut(third);
    let chunk = chunk.max(1);
    let mut a = 0;
    let mut c = 0;
    while a < n {
        let b = (a + chunk).min(n);
        let mut acc = s.splat(T::ZERO);
        let mut i = a;
        let body = b - (b - a) % S::LANES;
        while i < body {
            // Streaming: a block rotated into the stage (in L1), then streamed out in one
            // burst. Else the whole body in one block, straight to `dst`.
            let e = if stream { (i + STAGE).min(body) } else { body };
            let (bi, bs) = (ins.map(|v| &v[i..e]), src.map(|v| &v[i..e]));
            if stream {
                let m = e - i;
                let out = [&mut sx[..m], &mut sy[..m], &mut sz[..m]];
                acc = block::<T, S, K, O, C, CHECKED>(s, &op, &check, bi, bs, out, pf, acc);
                let st = [&sx[..m], &sy[..m], &sz[..m]];
                flush_stage(s, st, [&mut dx[i..e], &mut dy[i..e], &mut dz[i..e]]);
            } else {
                let out = [&mut dx[i..e], &mut dy[i..e], &mut dz[i..e]];
                acc = block::<T, S, K, O, C, CHECKED>(s, &op, &check, bi, bs, out, pf, acc);
            }
            i = e;
        }
        let mut ok = true;
        if i < b {
            let (v, p) = (load_k_partial(s, &ins, i), load_k_partial(s, &src, i));
            if CHECKED {
                ok = tail_ok(s, &check, v, p, b - i);
            }
            store3_partial(s, [&mut *dx, &mut *dy, &mut *dz], i, op.apply(s, v, p));
        }
        if CHECKED && !(ok && verdict(s, &check, acc)) {
            redo.push(c);
        }
        a = b;
        c += 1;
    }
    if stream {
        s.stream_fence();
    }
    redo
}

/// [`checked_drive`] in place: each chunk is tested first and rotated only if clean (its
/// second read hits L1); the indices of the other chunks, left untouched, are returned.
#[inline(always)]
pub(crate) fn checked_drive_in_place<T: Real, S: Simd<T>, const K: usize, O, C>(
    s: S,
    op: O,
    check: C,
    ins: [&[T]; K],
    pts: [&mut [T]; 3],
    chunk: usize,
) -> Vec<usize>
where
    O: RotOp<T, S, K>,
    C: Check<T, K>,
{
    let n = pts[0].len();
    let ins: [&[T]; K] = std::array::from_fn(|k| &ins[k][..n]);
    let [px, py, pz] = pick_axes(pts, op.axes());
    let (px, py, pz) = (&mut px[..n], &mut py[..n], &mut pz[..n]);
    let mut redo = Vec::new();
    let mut a = 0;
    let mut c = 0;
    while a < n {
        let b = (a + chunk).min(n);
        let mut acc = s.splat(T::ZERO);
        let mut i = a;
        while i + S::LANES <= b {
            let p = [s.load(&px[i..]), s.load(&py[i..]), s.load(&pz[i..])];
            acc = accumulate(s, &check, acc, load_k(s, &ins, i), p);
            i += S::LANES;
        }
        let tail = |px: &[T], py: &[T], pz: &[T]| {
            let p = [s.load_partial(&px[i..]), s.load_partial(&py[i..]), s.load_partial(&pz[i..])];
            (load_k_partial(s, &ins, i), p)
        };
        let ok = i == b || {
            let (v, p) = tail(px, py, pz);
            tail_ok(s, &check, v, p, b - i)
        };
        if !(ok && verdict(s, &check, acc)) {
            redo.push(c);
        } else {
            let mut j = a;
            while j + S::LANES <= b {
                let p = [s.load(&px[j..]), s.load(&py[j..]), s.load(&pz[j..])];
                let r = op.apply(s, load_k(s, &ins, j), p);
                s.store(&mut px[j..], r[0]);
                s.store(&mut py[j..], r[1]);
                s.store(&mut pz[j..], r[2]);
                j += S::LANES;
            }
            if i < b {
                let (v, p) = tail(px, py, pz);
                store3_partial(s, [&mut *px, &mut *py, &mut *pz], i, op.apply(s, v, p));
            }
        }
        a = b;
        c += 1;
    }
    redo
}

/// [`checked_drive`] / [`checked_drive_in_place`] as a [`Kernel`]: `dst` of `None` means
/// in place on `pts`.
pub(crate) struct CheckedApply<'a, T, O, C, const K: usize> {
    pub(crate) op: O,
    pub(crate) check: C,
    pub(crate) ins: [&'a [T]; K],
    pub(crate) src: [&'a [T]; 3],
    pub(crate) dst: [&'a mut [T]; 3],
    pub(crate) stream: bool,
    pub(crate) chunk: usize,
}

impl<T: Real, O, C, const K: usize> Kernel<T> for CheckedApply<'_, T, O, C, K>
where
    O: Copy + AnyTier<T, K>,
    C: Check<T, K>,
{
    type Output = Vec<usize>;
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) -> Vec<usize> {
        O::checked_out(
            self.op,
            s,
            self.check,
            self.ins,
            self.src,
            self.dst,
            self.stream,
            self.chunk,
        )
    }
}

/// In-place [`CheckedApply`].
pub(crate) struct CheckedApplyInPlace<'a, T, O, C, const K: usize> {
    pub(crate) op: O,
    pub(crate) check: C,
    pub(crate) ins: [&'a [T]; K],
    pub(crate) pts: [&'a mut [T]; 3],
    pub(crate) chunk: usize,
}

impl<T: Real, O, C, const K: usize> Kernel<T> for CheckedApplyInPlace<'_, T, O, C, K>
where
    O: Copy + AnyTier<T, K>,
    C: Check<T, K>,
{
    type Output = Vec<usize>;
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) -> Vec<usize> {
        O::checked_in(self.op, s, self.check, self.ins, self.pts, self.chunk)
    }
}

/// The chunk test alone over a span, `chunk` elements at a time: the indices of the chunks
/// that fail it (a read-only pass at memory speed).
pub(crate) struct SpanCheck<'a, T, C, const K: usize> {
    pub(crate) check: C,
    pub(crate) ins: [&'a [T]; K],
    pub(crate) src: [&'a [T]; 3],
    pub(crate) chunk: usize,
}

impl<T: Real, C: Check<T, K>, const K: usize> Kernel<T> for SpanCheck<'_, T, C, K> {
    type Output = Vec<usize>;
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) -> Vec<usize> {
        let n = self.src[0].len();
        let ins: [&[T]; K] = std::array::from_fn(|k| &self.ins[k][..n]);
        let src: [&[T]; 3] = std::array::from_fn(|k| &self.src[k][..n]);
        let mut suspects = Vec::new();
        let pf = prefetch_distance::<T>(n, K + 3);
        let (mut a, mut c) = (0, 0);
        while a < n {
            let b = (a + self.chunk).min(n);
            let mut acc = s.splat(T::ZERO);
            let mut i = a;
            while i + S::LANES <= b {
                if let Some(pf) = pf {
                    prefetch_streams(s, &ins, &src, i + pf);
                }
                acc = accumulate(s, &self.check, acc, load_k(s, &ins, i), load_k(s, &src, i));
                i += S::LANES;
            }
            let ok = i == b || {
                let (v, p) = (load_k_partial(s, &ins, i), load_k_partial(s, &src, i));
                tail_ok(s, &self.check, v, p, b - i)
            };
            if !(ok && verdict(s, &self.check, acc)) {
                suspects.push(c);
            }
            a = b;
            c += 1;
        }
        suspects
    }
}

/// Whether the whole-vector part of a chunk (all but the last `n % LANES` elements) is
/// clean: inputs within the check's budget and every point finite. `Some(body length)`
/// when clean, `None` when the exact per-element check must decide.
pub(crate) struct ChunkCheck<'a, T, C, const K: usize> {
    pub(crate) check: C,
    pub(crate) ins: [&'a [T]; K],
    pub(crate) src: [&'a [T]; 3],
}

impl<T: Real, C: Check<T, K>, const K: usize> Kernel<T> for ChunkCheck<'_, T, C, K> {
    type Output = Option<usize>;
    #[inline(always)]
    fn run<S: Simd<T>>(self, s: S) -> Option<usize> {
        let n = self.src[0].len();
        let ins: [&[T]; K] = std::array::from_fn(|k| &self.ins[k][..n]);
        let src: [&[T]; 3] = std::array::from_fn(|k| &self.src[k][..n]);
        let mut acc = s.splat(T::ZERO);
        let mut i = 0;
        while i + S::LANES <= n {
            acc = accumulate(s, &self.check, acc, load_k(s, &ins, i), load_k(s, &src, i));
            i += S::LANES;
        }
        verdict(s, &self.check, acc).then_some(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance modulo a block's bytes from the stage's start to the nearest stream.
    fn clearance<T>(buf: *const T, off: usize, streams: &[usize]) -> usize {
        let l = STAGE * std::mem::size_of::<T>();
        let at = buf as usize + off * std::mem::size_of::<T>();
        let d = |a: usize| {
            let d = at.wrapping_sub(a) % l;
            d.min(l - d)
        };
        streams.iter().map(|&a| d(a)).min().unwrap_or(l)
    }

    fn check<T: Copy + Default>() {
        let buf = [T::default(); 3 * STAGE + STAGE_SLACK];
        let l = STAGE * std::mem::size_of::<T>();
        let p = buf.as_ptr();
        let b = p as usize;
        // Streams all at one residue, at two, at many, and none.
        let cases: [Vec<usize>; 4] = [
            vec![b, b + l, b + 7 * l],
            vec![b + 64, b + 16, b + 3 * l + 64],
            (0..10).map(|k| b + k * 100).collect(),
            vec![],
        ];
        for streams in &cases {
            let off = stage_offset(p, streams.iter().copied());
            // The stage fits its buffer and starts on a cache line.
            assert!(off + 3 * STAGE <= buf.len(), "offset {off} overruns the buffer");
            assert_eq!((b + off * std::mem::size_of::<T>()) % 64, 0);
            // No line of the span does better.
            let got = clearance(p, off, streams);
            for k in 0..=STAGE_SLACK * std::mem::size_of::<T>() / 64 {
                let o = (b.div_ceil(64) * 64 + 64 * k - b) / std::mem::size_of::<T>();
                if o + 3 * STAGE <= buf.len() {
                    assert!(clearance(p, o, streams) <= got, "{streams:?}: {o} beats {off}");
                }
            }
        }
        // One residue: the stage lands half a block away.
        let got = clearance(p, stage_offset(p, [b + 128].into_iter()), &[b + 128]);
        assert!(got + 64 > l / 2, "clearance {got} of {l}");
    }

    #[test]
    fn stage_lands_farthest_from_the_streams() {
        check::<f32>();
        check::<f64>();
    }
}
