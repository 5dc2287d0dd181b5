"""Throughput of rotbatch on a Dask ``distributed`` cluster on this machine: one worker
against two, and where a worker's time goes (Parquet read, rotation, Parquet write).

    pip install ./python 'dask[dataframe]' distributed pyarrow pandas
    python python/bench_dask.py --rows 20000000 --files 16 --rounds 3

Writes a float64 x, y, z (+ id, intensity) dataset of ``--files`` Parquet files into
``--dir`` (a temporary directory by default, reused when it already holds the dataset),
then, for each cluster shape, rotates it with
``read_parquet(...).map_partitions(rotate).to_parquet(...)`` and times the whole pipeline
(best of ``--rounds``). A second pass (``client.map`` over the files, one file per task)
times each phase inside the workers. Rows per second are quoted against the serial
in-process pipeline run in the same invocation: on a shared machine only such ratios mean
something.
"""

import argparse
import json
import os
import shutil
import sys
import tempfile
import time

# The folder beside this script holds the package's source without its compiled extension;
# import the installed package instead (worker processes inherit this path).
_here = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _here]

import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

import dask.dataframe as dd  # noqa: E402
import distributed  # noqa: E402

from rotbatch import Rotation  # noqa: E402


def rotate_partition(df, rotation):
    pts = np.empty((len(df), 3), dtype=np.float64, order="F")
    pts[:, 0] = df["x"].to_numpy()
    pts[:, 1] = df["y"].to_numpy()
    pts[:, 2] = df["z"].to_numpy()
    rotation.apply(pts, out=pts)
    out = df.copy()
    out["x"], out["y"], out["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    return out


def rotate_file(src, dst, rotation):
    """One file, every phase timed: what a worker spends on reading, rotating, writing."""
    t0 = time.perf_counter()
    table = pq.read_table(src)
    t1 = time.perf_counter()
    cols = [table.column(k).to_numpy() for k in ("x", "y", "z")]
    pts = np.empty((table.num_rows, 3), dtype=np.float64, order="F")
    for k in range(3):
        pts[:, k] = cols[k]
    rotation.apply(pts, out=pts)
    t2 = time.perf_counter()
    for k, name in enumerate(("x", "y", "z")):
        table = table.set_column(table.schema.get_field_index(name), name, pa.array(pts[:, k]))
    pq.write_table(table, dst)
    t3 = time.perf_counter()
    return table.num_rows, t1 - t0, t2 - t1, t3 - t2


def write_dataset(root, rows, files):
    marker = os.path.join(root, f"_rows{rows}_files{files}")
    if os.path.exists(marker):
        return
    rng = np.random.default_rng(1)
    per = rows // files
    for k in range(files):
        n = per if k < files - 1 else rows - per * (files - 1)
        start = k * per
        pq.write_table(
            pa.table(
                {
                    "id": np.arange(start, start + n, dtype=np.int64),
                    "x": rng.normal(size=n) * 100,
                    "y": rng.normal(size=n) * 100,
                    "z": rng.normal(size=n) * 10,
                    "intensity": rng.integers(0, 60000, n).astype(np.uint16),
                }
            ),
            os.path.join(root, f"part-{k:03d}.parquet"),
        )
    open(marker, "w").close()


def data_files(root):
    return sorted(os.path.join(root, f) for f in os.listdir(root) if f.endswith(".parquet"))


def best(rounds, fn):
    times = []
    for _ in range(rounds):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, default=20_000_000)
    ap.add_argument("--files", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--dir", help="dataset directory (default: a temporary one, removed)")
    a = ap.parse_args()

    tmp = tempfile.mkdtemp(prefix="rotbatch-dask-")
    root = a.dir or os.path.join(tmp, "in")
    os.makedirs(root, exist_ok=True)
    write_dataset(root, a.rows, a.files)
    files = data_files(root)
    r = Rotation.from_euler("ZYX", [30, 20, 10], degrees=True)
    out_dir = os.path.join(tmp, "out")

    def serial():
        os.makedirs(out_dir, exist_ok=True)
        for k, f in enumerate(files):
            rotate_file(f, os.path.join(out_dir, f"s-{k}.parquet"), r)

    results = {"rows": a.rows, "files": len(files), "cpus": os.cpu_count()}
    results["serial_s"] = best(a.rounds, serial)
    shutil.rmtree(out_dir, ignore_errors=True)

    # Each shape: (workers, rayon threads per worker). One worker with one rayon thread is
    # the per-worker figure; two rayon threads in one worker is "one call uses every core
    # of its machine"; two workers of one thread each is the scale-out case.
    for workers, rayon in ((1, 1), (1, 2), (2, 1)):
        key = f"w{workers}_r{rayon}"
        with distributed.LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            env={"RAYON_NUM_THREADS": str(rayon)},
        ) as cluster, distributed.Client(cluster) as client:
            client.wait_for_workers(workers)
            ddf = dd.read_parquet(root)

            def pipeline():
                shutil.rmtree(out_dir, ignore_errors=True)
                ddf.map_partitions(rotate_partition, r, meta=ddf._meta).to_parquet(
                    out_dir, write_index=False
                )

            results[f"{key}_pipeline_s"] = best(a.rounds, pipeline)
            shutil.rmtree(out_dir, ignore_errors=True)
            os.makedirs(out_dir)
            t = time.perf_counter()
            phases = client.gather(
                client.map(
                    rotate_file,
                    files,
                    [os.path.join(out_dir, f"t-{k}.parquet") for k in range(len(files))],
                    rotation=r,
                    pure=False,
                )
            )
            results[f"{key}_map_s"] = time.perf_counter() - t
            rows = sum(p[0] for p in phases)
            for i, name in enumerate(("read", "rotate", "write"), start=1):
                results[f"{key}_{name}_s"] = sum(p[i] for p in phases)
            assert rows == a.rows
            shutil.rmtree(out_dir, ignore_errors=True)

    m = a.rows / 1e6
    print(f"{a.rows:,} rows in {len(files)} files, {os.cpu_count()} CPUs, best of {a.rounds}")
    print(f"  serial in-process read+rotate+write     {m / results['serial_s']:8.2f} Mrows/s")
    for workers, rayon in ((1, 1), (1, 2), (2, 1)):
        key = f"w{workers}_r{rayon}"
        s = results[f"{key}_pipeline_s"]
        print(
            f"  {workers} worker(s) x {rayon} rayon thread(s): pipeline {m / s:8.2f} Mrows/s "
            f"({results['serial_s'] / s:.2f}x serial); in-worker Mrows/s per worker-second: "
            f"read {m / results[key + '_read_s']:.1f}, rotate {m / results[key + '_rotate_s']:.1f}, "
            f"write {m / results[key + '_write_s']:.1f}"
        )
    w1, w2 = results["w1_r1_pipeline_s"], results["w2_r1_pipeline_s"]
    print(f"  2 workers / 1 worker (pipeline, 1 rayon thread each): {w1 / w2:.2f}x")
    print(json.dumps(results), file=sys.stderr)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
