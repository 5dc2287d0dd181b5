//! The rayon driver: splits a batch into chunks and runs the sequential dispatched path on
//! each, inside the caller's rayon pool (so `ThreadPool::install` controls the threads).
//!
//! Work is split only from [`Engine::par_threshold`] points on and only when the pool has
//! more than one thread. Chunks are multiples of [`CHUNK_QUANTUM`] points, so each chunk's
//! vector blocks line up and aligned clouds stay aligned; since every point goes through the
//! same instruction sequence wherever it lands (see [`crate::kernel::drive`]) the result is
//! bit-identical to the one-thread result.

use crate::Result;
use crate::dispatch::{CHUNK_QUANTUM, Engine, SimdReal};
use crate::kernel::Map3;
use crate::points::{SoaMut, SoaRef};
use rayon::prelude::*;

/// Chunks per thread: enough for rayon's work stealing to even out a slow core.
const CHUNKS_PER_THREAD: usize = 4;

/// Points per chunk for `n` points, or `None` to run on one thread.
#[inline]
pub(crate) fn chunk_len(n: usize, threshold: usize) -> Option<usize> {
    // The length test first: asking rayon for the pool size costs ~10 ns outside a pool.
    if n < threshold.max(2 * CHUNK_QUANTUM) {
        return None;
    }
    let threads = rayon::current_num_threads();
    if threads < 2 {
        return None;
    }
    let per = n.div_ceil(threads * CHUNKS_PER_THREAD);
    // Never below half the threshold: a chunk that small costs more to hand over than to run.
    let per = per.max(threshold / 2).max(CHUNK_QUANTUM);
    Some(per.div_ceil(CHUNK_QUANTUM) * CHUNK_QUANTUM)
}

pub(crate) fn map3_in_place<T: SimdReal, M: Map3<T>>(
    e: &Engine,
    map: M,
    pts: SoaMut<'_, T>,
) -> Result<()> {
    let Some(c) = chunk_len(pts.len(), e.par_threshold()) else {
        return e.run_in_place(map, pts);
    };
    let [x, y, z] = pts.into_slices();
    x.par_chunks_mut(c)
        .zip(y.par_chunks_mut(c))
        .zip(z.par_chunks_mut(c))
        .try_for_each(|((x, y), z)| e.run_in_place(map, SoaMut::from_equal_parts(x, y, z)))
}

pub(crate) fn map3<T: SimdReal, M: Map3<T>>(
    e: &Engine,
    map: M,
    src: SoaRef<'_, T>,
    dst: SoaMut<'_, T>,
) -> Result<()> {
    // The store policy follows the whole batch, not the chunk: it is the batch that does or
    // does not fit in cache.
    let stream = e.streams::<T>(src.len());
    let Some(c) = chunk_len(src.len(), e.par_threshold()) else {
        return e.run_out_of_place(map, src, dst, stream);
    };
    let [sx, sy, sz] = src.slices();
    let [dx, dy, dz] = dst.into_slices();
    sx.par_chunks(c)
        .zip(sy.par_chunks(c))
        .zip(sz.par_chunks(c))
        .zip(dx.par_chunks_mut(c))
        .zip(dy.par_chunks_mut(c))
        .zip(dz.par_chunks_mut(c))
        .try_for_each(|(((((sx, sy), sz), dx), dy), dz)| {
            e.run_out_of_place(
                map,
                SoaRef::from_equal_parts(sx, sy, sz),
                SoaMut::from_equal_parts(dx, dy, dz),
                stream,
            )
        })
}

pub(crate) fn map3_aos_in_place<T: SimdReal, M: Map3<T>>(
    e: &Engine,
    map: M,
    pts: &mut [[T; 3]],
) -> Result<()> {
    let Some(c) = chunk_len(pts.len(), e.par_threshold()) else {
        return e.run_aos(map, pts);
    };
    pts.par_chunks_mut(c).try_for_each(|p| e.run_aos(map, p))
}

pub(crate) fn map2_in_place<T: SimdReal, F>(
    threshold: usize,
    x: &mut [T],
    y: &mut [T],
    run: F,
) -> Result<()>
where
    F: Fn(&mut [T], &mut [T]) -> Result<()> + Sync,
{
    let Some(c) = chunk_len(x.len(), threshold) else {
        return run(x, y);
    };
    x.par_chunks_mut(c).zip(y.par_chunks_mut(c)).try_for_each(|(x, y)| run(x, y))
}

pub(crate) fn map2<T: SimdReal, F>(
    threshold: usize,
    src: [&[T]; 2],
    dst: [&mut [T]; 2],
    run: F,
) -> Result<()>
where
    F: Fn([&[T]; 2], [&mut [T]; 2]) -> Result<()> + Sync,
{
    let Some(c) = chunk_len(src[0].len(), threshold) else {
        return run(src, dst);
    };
    let [sx, sy] = src;
    let [dx, dy] = dst;
    sx.par_chunks(c)
        .zip(sy.par_chunks(c))
        .zip(dx.par_chunks_mut(c))
        .zip(dy.par_chunks_mut(c))
        .try_for_each(|(((sx, sy), dx), dy)| run([sx, sy], [dx, dy]))
}
