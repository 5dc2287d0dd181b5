#!/usr/bin/env python3
"""Batched alignment against its Python peers, on identical data.

For every (F frames, M points) case, `examples/align_frames.rs` generates the benchmark's
frames, times rotbatch's `align_frames` (rotation, translation and RMSD per frame) and
`align_frames_rmsd` (the RMSDs alone, like `md.rmsd`), each on 1 thread and all, and writes
the frames, the reference and rotbatch's RMSDs as .npy files. This script then times, on
those same arrays:

- MDTraj `md.rmsd(traj, ref)` (Theobald's QCP, float32, OpenMP across frames), as called
  and with `precentered=True` (coordinates centred once, outside the timing), the latter
  also on one thread (`parallel=False`); MDTraj
  `Trajectory.superpose` (rotations too, applied to the coordinates: timed once), and
- scipy `Rotation.align_vectors` in a loop over frames (centred first, as it does not
  translate); a subset of the frames when F is large, stated in the output;

checks that both agree with rotbatch's RMSDs, and prints frames per second. Like with like:
`align_frames_rmsd` against `md.rmsd(..., precentered=True)` (both RMSD only; MDTraj's
per-frame centring and inner products are done before its timing, rotbatch's centroid and
inner product of every frame are inside its own), and `align_frames` against `superpose`
(both give the rotation; `superpose` also applies it to the coordinates).

    python3 -m venv /tmp/align-venv && /tmp/align-venv/bin/pip install mdtraj scipy numpy
    /tmp/align-venv/bin/python scripts/align-peers.py [--cases 10000x100,100000x100,...]
        [--repeat 3] [--scipy-frames 2000] [--svg docs/align-frames.svg]
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def best_time(fn, repeat):
    best = float("inf")
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def rotbatch_case(f, m, repeat, out):
    cmd = ["cargo", "run", "--release", "--quiet", "--example", "align_frames", "--",
           "--frames", str(f), "--points", str(m), "--repeat", str(repeat), "--out", out]
    text = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    rates = {}
    for name, t, r in re.findall(r"rotbatch (\w+) F=\d+ M=\d+ threads=(\d+): (\d+) frames/s", text):
        rates[(name, int(t))] = float(r)
    return rates


def mdtraj_case(frames, reference, repeat):
    import mdtraj as md

    m = reference.shape[0]
    top = md.Topology()
    res = top.add_residue("X", top.add_chain())
    for _ in range(m):
        top.add_atom("C", md.element.carbon, res)
    traj = md.Trajectory(frames, top)
    ref = md.Trajectory(reference[None, :, :], top)
    # md.rmsd centres a copy of the coordinates each call unless precentered=True: timed as a
    # user calls it.
    t, r = best_time(lambda: md.rmsd(traj, ref, 0), repeat)
    # And its fastest form: coordinates centred once beforehand (not timed).
    traj.center_coordinates()
    ref.center_coordinates()
    tc, rc = best_time(lambda: md.rmsd(traj, ref, 0, precentered=True), repeat)
    assert np.allclose(r, rc, atol=1e-5)
    # The same on one thread (parallel=False): the per-core comparison, which a shared
    # machine disturbs less than it does two OpenMP threads.
    t1, _ = best_time(lambda: md.rmsd(traj, ref, 0, precentered=True, parallel=False), repeat)
    # superpose: the rotations too (what align_frames returns), applied to the coordinates;
    # in place, so once, on a copy made outside the timing.
    moving = md.Trajectory(frames.copy(), top)
    t0 = time.perf_counter()
    moving.superpose(ref, 0)
    ts = time.perf_counter() - t0
    n = frames.shape[0]
    return n / t, n / tc, n / t1, n / ts, np.asarray(r, dtype=np.float64)


def scipy_case(frames, reference, n):
    from scipy.spatial.transform import Rotation

    a = reference.astype(np.float64)
    a = a - a.mean(axis=0)
    sub = frames[:n].astype(np.float64)
    m = reference.shape[0]
    out = np.empty(n)
    t = time.perf_counter()
    for i in range(n):
        b = sub[i] - sub[i].mean(axis=0)
        _, rssd = Rotation.align_vectors(a, b)
        out[i] = rssd / np.sqrt(m)
    return n / (time.perf_counter() - t), out


def write_svg(path, rows):
    """A grouped bar chart of frames/s (log scale), one group per (F, M), as plain SVG."""
    import math

    series = [("rotbatch align_frames", "#1f77b4"), ("rotbatch RMSD only", "#17becf"),
              ("MDTraj rmsd precentered", "#ff7f0e"),
              ("MDTraj rmsd", "#ffbb78"), ("MDTraj superpose", "#2ca02c"),
              ("scipy align_vectors loop", "#d62728")]
    w, h, left, bottom, top = 800, 380, 70, 60, 40
    lo, hi = 3, 7  # 10³ .. 10⁷ frames/s
    gw = (w - left - 20) / len(rows)
    bw = gw / (len(series) + 1)
    y = lambda v: top + (h - top - bottom) * (1 - (math.log10(max(v, 10 ** lo)) - lo) / (hi - lo))
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
           f'font-family="sans-serif" font-size="11">',
           f'<text x="{w / 2}" y="18" text-anchor="middle" font-size="13">Batched alignment: '
           f'frames per second (log scale), higher is better</text>']
    for e in range(lo, hi + 1):
        out.append(f'<line x1="{left}" x2="{w - 20}" y1="{y(10 ** e):.1f}" y2="{y(10 ** e):.1f}" '
                   f'stroke="#ddd"/><text x="{left - 6}" y="{y(10 ** e) + 4:.1f}" '
                   f'text-anchor="end">1e{e}</text>')
    for g, (label, values) in enumerate(rows):
        x0 = left + g * gw + bw / 2
        for k, v in enumerate(values):
            x = x0 + k * bw
            out.append(f'<rect x="{x:.1f}" y="{y(v):.1f}" width="{bw * 0.9:.1f}" '
                       f'height="{h - bottom - y(v):.1f}" fill="{series[k][1]}"/>')
        out.append(f'<text x="{x0 + bw * len(series) / 2:.1f}" y="{h - bottom + 16}" '
                   f'text-anchor="middle">{label}</text>')
    for k, (name, color) in enumerate(series):
        lx = left + k * 118
        out.append(f'<rect x="{lx}" y="{h - 22}" width="10" height="10" fill="{color}"/>'
                   f'<text x="{lx + 14}" y="{h - 13}">{name}</text>')
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cases", default="10000x100,100000x100,10000x1000,100000x1000")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--scipy-frames", type=int, default=2000)
    p.add_argument("--svg", help="also write a bar chart of the frames/s to this file")
    a = p.parse_args()
    import mdtraj
    import scipy

    print(f"# numpy {np.__version__}, scipy {scipy.__version__}, mdtraj {mdtraj.__version__}, "
          f"{os.cpu_count()} cores")
    print("frames/s, all cores unless 1t; ratios: rotbatch RMSD only ÷ MDTraj rmsd precentered "
          "(all cores, and 1t ÷ 1t), rotbatch align_frames ÷ MDTraj superpose")
    print()
    print("| F | M | align_frames 1t | align_frames | RMSD only 1t | RMSD only | MDTraj rmsd "
          "| MDTraj precentered 1t | MDTraj precentered | MDTraj superpose "
          "| scipy align_vectors (loop) | RMSD only ÷ precentered | 1t ÷ 1t "
          "| align_frames ÷ superpose | max Δrmsd MDTraj | max Δrmsd scipy |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for case in a.cases.split(","):
        f, m = (int(v) for v in case.lower().split("x"))
        with tempfile.TemporaryDirectory() as d:
            rates = rotbatch_case(f, m, a.repeat, d)
            frames = np.load(os.path.join(d, "frames.npy"))
            reference = np.load(os.path.join(d, "reference.npy"))
            ours = np.load(os.path.join(d, "rmsd.npy"))
        md_rate, md_pre, md_pre1, md_sup, md_r = mdtraj_case(frames, reference, a.repeat)
        n = min(f, a.scipy_frames)
        sp_rate, sp_r = scipy_case(frames, reference, n)
        d_md = float(np.max(np.abs(md_r - ours)))
        d_sp = float(np.max(np.abs(sp_r - ours[:n])))
        nan = float("nan")
        full1 = rates.get(("align_frames", 1), nan)
        fullall = max(v for (k, _), v in rates.items() if k == "align_frames")
        only1 = rates.get(("align_frames_rmsd", 1), nan)
        onlyall = max(v for (k, _), v in rates.items() if k == "align_frames_rmsd")
        print(f"| {f} | {m} | {full1:.0f} | {fullall:.0f} | {only1:.0f} | {onlyall:.0f} "
              f"| {md_rate:.0f} | {md_pre1:.0f} | {md_pre:.0f} | {md_sup:.0f} "
              f"| {sp_rate:.0f} (first {n} frames) | {onlyall / md_pre:.2f} | {only1 / md_pre1:.2f} "
              f"| {fullall / md_sup:.1f} | {d_md:.1e} | {d_sp:.1e} |")
        sys.stdout.flush()
        rows.append((f"F={f}, M={m}", [fullall, onlyall, md_pre, md_rate, md_sup, sp_rate]))
    if a.svg:
        write_svg(a.svg, rows)
        print(f"wrote {a.svg}")


if __name__ == "__main__":
    main()
