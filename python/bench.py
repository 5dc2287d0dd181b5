"""rotbatch vs scipy vs numpy (and Open3D where installed) on the same points, in one run.

    python python/bench.py [--sizes 1000,1000000,10000000] [--repeat 5]

Prints Mpoints/s (best of --repeat) and the ratios the package's goals are stated in:
rotbatch / scipy, rotbatch / numpy ``points @ R.T``, and rotbatch / the Rust library's own
time for the same call (measured inside the extension on buffers it owns, no Python).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial.transform import Rotation as S

import rotbatch
from rotbatch import Rotation as R

try:
    import open3d as o3d  # noqa: F401
except ImportError:
    o3d = None


def best(fn, repeat):
    fn()  # warm: first touch of the output pages, thread pool start
    t = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t = min(t, time.perf_counter() - t0)
    return t


def reps_for(n, repeat):
    # Small calls are timed in a loop so the clock's resolution does not matter.
    return max(1, 200_000 // max(n, 1)), repeat


def timed(fn, n, repeat):
    inner, outer = reps_for(n, repeat)

    def loop():
        for _ in range(inner):
            fn()

    return best(loop, outer) / inner


def row(name, seconds, n, ref=None):
    rate = n / seconds / 1e6
    extra = f"  {ref / seconds:7.2f}x" if ref else ""
    print(f"  {name:<44} {rate:10.1f} Mpt/s  {seconds * 1e3:10.4f} ms{extra}")
    return seconds


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1000,1000000,10000000")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    tier, thr = rotbatch.engine_info()
    print(f"rotbatch tier {tier}, parallel from {thr} points; numpy {np.__version__}")
    q = np.array([0.1, -0.3, 0.7, 0.6])
    r, s = R.from_quat(q), S.from_quat(q)
    m = s.as_matrix()
    for n in sizes:
        rng = np.random.default_rng(0)
        p64 = rng.normal(size=(n, 3))
        p32 = p64.astype(np.float32)
        rep = args.repeat if n < 5_000_000 else max(2, args.repeat // 2)
        print(f"\nN = {n:,}: one rotation (ratio column: time of the first row / this row)")
        t_scipy = row("scipy apply, float64", timed(lambda: s.apply(p64), n, rep), n)
        t_np = row("numpy points @ R.T, float64", timed(lambda: p64 @ m.T, n, rep), n)
        m32 = m.astype(np.float32)
        row("numpy points @ R.T, float32", timed(lambda: p32 @ m32.T, n, rep), n)
        if o3d is not None:
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p64))
            row("Open3D PointCloud.rotate (in place), float64", timed(lambda: pc.rotate(m, center=(0, 0, 0)), n, rep), n)
        t64 = row("rotbatch apply, float64", timed(lambda: r.apply(p64), n, rep), n, t_scipy)
        t32 = row("rotbatch apply, float32", timed(lambda: r.apply(p32), n, rep), n, t_scipy)
        out32 = np.empty_like(p32)
        t32o = row("rotbatch apply, float32, out=", timed(lambda: r.apply(p32, out=out32), n, rep), n, t_scipy)
        work = p32.copy()
        row("rotbatch apply, float32, in place", timed(lambda: r.apply(work, out=work), n, rep), n, t_scipy)
        soa = np.ascontiguousarray(p32.T)
        souts = np.empty_like(soa)
        row("rotbatch apply, float32, (3, N) SoA, out=", timed(lambda: r.apply(soa, out=souts), n, rep), n, t_scipy)
        inner, outer = reps_for(n, rep)
        ref = rotbatch._rotbatch.rust_reference_seconds
        reps = outer * inner
        rs_soa = row("Rust Engine::par_rotate_into, f32 SoA", ref(n, "soa_into", True, reps), n)
        rs_aos = row("Rust Engine::par_rotate_aos, f32 in place", ref(n, "aos_in_place", True, reps), n)
        rs_soa64 = row("Rust Engine::par_rotate_into, f64 SoA", ref(n, "soa_into", False, reps), n)
        t_soa = timed(lambda: r.apply(soa, out=souts), n, rep)
        t_inp = timed(lambda: r.apply(work, out=work), n, rep)
        soa64 = np.ascontiguousarray(p64.T)
        souts64 = np.empty_like(soa64)
        t_soa64 = timed(lambda: r.apply(soa64, out=souts64), n, rep)
        print(f"  ratios: rotbatch / scipy: f64 {t_scipy / t64:.1f}x, f32 {t_scipy / t32:.1f}x, "
              f"f32 in place {t_scipy / t_inp:.1f}x; rotbatch f64 / numpy {t_np / t64:.1f}x")
        print(f"  Python / Rust (same work, same run): f32 SoA out= {rs_soa / t_soa:.2f}, "
              f"f32 (N, 3) in place {rs_aos / t_inp:.2f}, f64 SoA out= {rs_soa64 / t_soa64:.2f}")
        if n > 1_000_000:
            continue
        print(f"N = {n:,}: one rotation per point")
        qs = rng.normal(size=(n, 4))
        rs, ss = R.from_quat(qs), S.from_quat(qs)
        tp_s = row("scipy apply, float64", timed(lambda: ss.apply(p64), n, rep), n)
        ms = ss.as_matrix()
        row("numpy einsum('nij,nj->ni'), float64", timed(lambda: np.einsum("nij,nj->ni", ms, p64), n, rep), n)
        tp64 = row("rotbatch apply, float64", timed(lambda: rs.apply(p64), n, rep), n, tp_s)
        tp32 = row("rotbatch apply, float32", timed(lambda: rs.apply(p32), n, rep), n, tp_s)
        soa64 = np.ascontiguousarray(p64.T)
        so64 = np.empty_like(soa64)
        tps = row("rotbatch apply, float64, (3, N) SoA, out=", timed(lambda: rs.apply(soa64, out=so64), n, rep), n, tp_s)
        soa32 = np.ascontiguousarray(p32.T)
        row("rotbatch apply, float32, (3, N) SoA", timed(lambda: rs.apply(soa32), n, rep), n, tp_s)
        rpp = row("Rust batch::par_sandwich_per_point, f64 SoA", ref(n, "per_point_soa", False, reps), n)
        print(f"  Python / Rust per point, f64 SoA out=: {rpp / tps:.2f}")
        print(f"  ratios: rotbatch / scipy: f64 {tp_s / tp64:.1f}x, f32 {tp_s / tp32:.1f}x, "
              f"f64 SoA out= {tp_s / tps:.1f}x")
    print("\nN = 1: one rotation, one vector")
    v = np.array([1.0, 2.0, 3.0])
    t1s = row("scipy apply", timed(lambda: s.apply(v), 1, args.repeat), 1)
    row("rotbatch apply", timed(lambda: r.apply(v), 1, args.repeat), 1, t1s)
    t1s = row("scipy from_quat + apply", timed(lambda: S.from_quat(q).apply(v), 1, args.repeat), 1)
    row("rotbatch from_quat + apply", timed(lambda: R.from_quat(q).apply(v), 1, args.repeat), 1, t1s)


if __name__ == "__main__":
    main()
