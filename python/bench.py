"""rotbatch vs scipy vs numpy (and Open3D where installed) on the same points, in one run.

    python python/bench.py [--sizes 1000,1000000,10000000] [--rounds 7]

For each size, every contender is timed once per round, the rounds interleaved (so load
from other processes hits all of them alike), and the best round is kept. Prints Mpoints/s
and the ratios the package's goals are stated in: rotbatch / scipy, rotbatch / numpy
``points @ R.T``, and Python call / the Rust library's own call on the same arrays
(``library_seconds`` times only the library function, inside the extension). A copy of
the same float64 arrays by the engine (``par_copy``) is timed beside them: no rotation can
move the data faster, so scipy's time over the copy's is the ceiling of any "× scipy" ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial.transform import Rotation as S

import rotbatch
from rotbatch import Rotation as R
from rotbatch._rotbatch import library_seconds

try:
    import open3d as o3d
except ImportError:
    o3d = None


def py(fn, inner):
    """A contender timed from Python: seconds per call over `inner` calls."""

    def run():
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        return (time.perf_counter() - t0) / inner

    return run


def lib(op, q, src, dst, inner):
    """The library's own call on the same arrays: seconds per call."""

    def run():
        return sum(library_seconds(op, q, src, dst) for _ in range(inner)) / inner

    return run


def race(contenders, rounds):
    """Best seconds per call for each named contender, rounds interleaved."""
    for _, f in contenders:
        f()  # warm: first touch of output pages, thread pool start
    best = {name: float("inf") for name, _ in contenders}
    for _ in range(rounds):
        for name, f in contenders:
            best[name] = min(best[name], f())
    return best


def show(title, n, best, base):
    print(title)
    for name, t in best.items():
        ratio = f"{best[base] / t:8.2f}x" if name != base else "    (1x)"
        print(f"  {name:<52} {n / t / 1e6:9.1f} Mpt/s {t * 1e3:10.4f} ms {ratio}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1000,1000000,10000000")
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    tier, thr = rotbatch.engine_info()
    print(f"rotbatch tier {tier}, parallel from {thr} points; numpy {np.__version__}; "
          f"Open3D {'yes' if o3d else 'not installed'}")
    print("ratio column: the first row's time / this row's time (> 1: faster than the first row)")
    q = np.array([0.1, -0.3, 0.7, 0.6])
    r, s = R.from_quat(q), S.from_quat(q)
    m = s.as_matrix()
    m32 = m.astype(np.float32)
    summary = []
    for n in [int(x) for x in args.sizes.split(",")]:
        inner = max(1, 100_000 // n)
        rounds = args.rounds if n <= 1_000_000 else max(3, args.rounds // 2)
        rng = np.random.default_rng(0)
        p64 = rng.normal(size=(n, 3))
        p32 = p64.astype(np.float32)
        o32 = np.empty_like(p32)
        work32 = p32.copy()
        soa32, soa64 = np.ascontiguousarray(p32.T), np.ascontiguousarray(p64.T)
        so32, so64 = np.empty_like(soa32), np.empty_like(soa64)
        qf = r._q.reshape(-1)
        c = [
            ("scipy apply, float64", py(lambda: s.apply(p64), inner)),
            ("numpy points @ R.T, float64", py(lambda: p64 @ m.T, inner)),
            ("numpy points @ R.T, float32", py(lambda: p32 @ m32.T, inner)),
            ("rotbatch apply, float64", py(lambda: r.apply(p64), inner)),
            ("rotbatch apply, float32", py(lambda: r.apply(p32), inner)),
            ("rotbatch apply, float32, out=", py(lambda: r.apply(p32, out=o32), inner)),
            ("rotbatch apply, float32, (N, 3) in place", py(lambda: r.apply(work32, out=work32), inner)),
            ("rotbatch apply, float32, (3, N), out=", py(lambda: r.apply(soa32, out=so32), inner)),
            ("rotbatch apply, float64, (3, N), out=", py(lambda: r.apply(soa64, out=so64), inner)),
            ("Rust Engine::par_aos_matrix_in_place, float32", lib("aos_in_place", qf, None, work32, inner)),
            ("Rust Engine::par_matrix, float32 SoA into", lib("soa_into", qf, soa32, so32, inner)),
            ("Rust Engine::par_matrix, float64 SoA into", lib("soa_into", qf, soa64, so64, inner)),
            # The traffic roof: a copy of the same float64 arrays, same engine and threads.
            # No apply can beat it, so scipy's time over it bounds any "× scipy" ratio.
            ("Rust Engine::par_copy (roof), float64 SoA into", lib("copy_soa", qf, soa64, so64, inner)),
        ]
        if o3d is not None:
            pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p64))
            c.append(("Open3D PointCloud.rotate (in place), float64", py(lambda: pc.rotate(m, center=(0, 0, 0)), inner)))
        b = race(c, rounds)
        show(f"\nN = {n:,}: one rotation", n, b, "scipy apply, float64")
        summary.append((n, "one rotation: rotbatch f64 / scipy", b["scipy apply, float64"] / b["rotbatch apply, float64"]))
        summary.append((n, "one rotation: rotbatch f32 / scipy", b["scipy apply, float64"] / b["rotbatch apply, float32"]))
        summary.append((n, "one rotation: copy roof f64 / scipy (ceiling)", b["scipy apply, float64"] / b["Rust Engine::par_copy (roof), float64 SoA into"]))
        summary.append((n, "one rotation: rotbatch f64 / numpy @", b["numpy points @ R.T, float64"] / b["rotbatch apply, float64"]))
        summary.append((n, "Python / Rust, f32 (3, N) out= vs par_matrix", b["Rust Engine::par_matrix, float32 SoA into"] / b["rotbatch apply, float32, (3, N), out="]))
        summary.append((n, "Python / Rust, f32 (N, 3) in place vs par_aos", b["Rust Engine::par_aos_matrix_in_place, float32"] / b["rotbatch apply, float32, (N, 3) in place"]))
        summary.append((n, "Python / Rust, f64 (3, N) out= vs par_matrix", b["Rust Engine::par_matrix, float64 SoA into"] / b["rotbatch apply, float64, (3, N), out="]))
        if n > 1_000_000:
            continue
        qs = rng.normal(size=(n, 4))
        rs, ss = R.from_quat(qs), S.from_quat(qs)
        ms = ss.as_matrix()
        c = [
            ("scipy apply, float64", py(lambda: ss.apply(p64), inner)),
            ("numpy einsum('nij,nj->ni'), float64", py(lambda: np.einsum("nij,nj->ni", ms, p64), inner)),
            ("rotbatch apply, float64", py(lambda: rs.apply(p64), inner)),
            ("rotbatch apply, float32", py(lambda: rs.apply(p32), inner)),
            ("rotbatch apply, float64, (3, N), out=", py(lambda: rs.apply(soa64, out=so64), inner)),
            ("rotbatch apply, float32, (3, N), out=", py(lambda: rs.apply(soa32, out=so32), inner)),
            ("Rust batch::par_sandwich_per_point, float64 SoA", lib("per_point_soa", rs._q.reshape(-1), soa64, so64, inner)),
            ("Rust Engine::par_copy (points only), float64 SoA into", lib("copy_soa", qf, soa64, so64, inner)),
        ]
        b = race(c, rounds)
        show(f"N = {n:,}: one rotation per point", n, b, "scipy apply, float64")
        summary.append((n, "per point: rotbatch f64 / scipy", b["scipy apply, float64"] / b["rotbatch apply, float64"]))
        summary.append((n, "per point: rotbatch f32 / scipy", b["scipy apply, float64"] / b["rotbatch apply, float32"]))
        summary.append((n, "per point: rotbatch f64 (3, N) out= / scipy", b["scipy apply, float64"] / b["rotbatch apply, float64, (3, N), out="]))
        summary.append((n, "Python / Rust, per point f64 (3, N) out=", b["Rust batch::par_sandwich_per_point, float64 SoA"] / b["rotbatch apply, float64, (3, N), out="]))
    v = np.array([1.0, 2.0, 3.0])
    c = [
        ("scipy apply", py(lambda: s.apply(v), 20_000)),
        ("rotbatch apply", py(lambda: r.apply(v), 20_000)),
        ("scipy from_quat + apply", py(lambda: S.from_quat(q).apply(v), 20_000)),
        ("rotbatch from_quat + apply", py(lambda: R.from_quat(q).apply(v), 20_000)),
    ]
    b = race(c, args.rounds)
    show("\nN = 1: one rotation, one vector", 1, b, "scipy apply")
    summary.append((1, "one vector: rotbatch / scipy", b["scipy apply"] / b["rotbatch apply"]))
    summary.append((1, "one vector incl. from_quat: rotbatch / scipy", b["scipy from_quat + apply"] / b["rotbatch from_quat + apply"]))
    print("\nsummary (ratios > 1: rotbatch faster; Python / Rust: 1 = no overhead)")
    for n, what, x in summary:
        print(f"  N = {n:>10,}  {what:<50} {x:6.2f}")


if __name__ == "__main__":
    main()
