#!/usr/bin/env python3
"""Batched alignment against its Python peers, on identical data.

For every (F frames, M points) case, `examples/align_frames.rs` generates the benchmark's
frames, times rotbatch's `align_frames` (1 thread and all), and writes the frames, the
reference and rotbatch's RMSDs as .npy files. This script then times, on those same arrays:

- MDTraj `md.rmsd(traj, ref)` (Theobald's QCP, float32, OpenMP across frames), as called
  and with `precentered=True` (coordinates centred once, outside the timing); MDTraj
  `Trajectory.superpose` (rotations too, applied to the coordinates: timed once), and
- scipy `Rotation.align_vectors` in a loop over frames (centred first, as it does not
  translate); a subset of the frames when F is large, stated in the output;

checks that both agree with rotbatch's RMSDs, and prints frames per second.

    python3 -m venv /tmp/align-venv && /tmp/align-venv/bin/pip install mdtraj scipy numpy
    /tmp/align-venv/bin/python scripts/align-peers.py [--cases 10000x100,100000x100,...]
        [--repeat 3] [--scipy-frames 2000]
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
    rates = {int(t): float(r) for t, r in re.findall(r"threads=(\d+): (\d+) frames/s", text)}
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
    # superpose: the rotations too (what align_frames returns), applied to the coordinates;
    # in place, so once, on a copy made outside the timing.
    moving = md.Trajectory(frames.copy(), top)
    t0 = time.perf_counter()
    moving.superpose(ref, 0)
    ts = time.perf_counter() - t0
    n = frames.shape[0]
    return n / t, n / tc, n / ts, np.asarray(r, dtype=np.float64)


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


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cases", default="10000x100,100000x100,10000x1000,100000x1000")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--scipy-frames", type=int, default=2000)
    a = p.parse_args()
    import mdtraj
    import scipy

    print(f"# numpy {np.__version__}, scipy {scipy.__version__}, mdtraj {mdtraj.__version__}, "
          f"{os.cpu_count()} cores")
    print("frames/s; rotbatch ÷ MDTraj on all cores against MDTraj's precentered call")
    print()
    print("| F | M | rotbatch 1t | rotbatch all | MDTraj rmsd | MDTraj precentered "
          "| MDTraj superpose | scipy align_vectors (loop) | rotbatch ÷ MDTraj | "
          "max Δrmsd MDTraj | max Δrmsd scipy |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for case in a.cases.split(","):
        f, m = (int(v) for v in case.lower().split("x"))
        with tempfile.TemporaryDirectory() as d:
            rates = rotbatch_case(f, m, a.repeat, d)
            frames = np.load(os.path.join(d, "frames.npy"))
            reference = np.load(os.path.join(d, "reference.npy"))
            ours = np.load(os.path.join(d, "rmsd.npy"))
        md_rate, md_pre, md_sup, md_r = mdtraj_case(frames, reference, a.repeat)
        n = min(f, a.scipy_frames)
        sp_rate, sp_r = scipy_case(frames, reference, n)
        d_md = float(np.max(np.abs(md_r - ours)))
        d_sp = float(np.max(np.abs(sp_r - ours[:n])))
        one, allt = rates.get(1, float("nan")), max(rates.values())
        print(f"| {f} | {m} | {one:.0f} | {allt:.0f} | {md_rate:.0f} | {md_pre:.0f} "
              f"| {md_sup:.0f} | {sp_rate:.0f} (first {n} frames) | {allt / md_pre:.1f} | {d_md:.1e} "
              f"| {d_sp:.1e} |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
