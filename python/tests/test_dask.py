"""rotbatch on a Dask ``distributed`` cluster: two worker processes on 127.0.0.1.

Every row the cluster returns is compared with the same rotation computed serially in this
process (the same library and tier, so the values must be equal, not merely close) and with
scipy (independent arithmetic, so within rounding).
"""

import sys

import numpy as np
import pytest

_NEEDS = "needs dask[dataframe], distributed, pyarrow and pandas (pip install 'dask[dataframe]' distributed pyarrow pandas)"
dd = pytest.importorskip("dask.dataframe", reason=_NEEDS)
distributed = pytest.importorskip("distributed", reason=_NEEDS)
pa = pytest.importorskip("pyarrow", reason=_NEEDS)
pq = pytest.importorskip("pyarrow.parquet", reason=_NEEDS)
pd = pytest.importorskip("pandas", reason=_NEEDS)
cloudpickle = pytest.importorskip("cloudpickle", reason=_NEEDS)

from scipy.spatial.transform import Rotation as S  # noqa: E402

import rotbatch  # noqa: E402
from rotbatch import Rotation  # noqa: E402

# Worker processes cannot import this test module (it is not on their path): ship the
# functions below by value, as cloudpickle does for code defined in a script.
cloudpickle.register_pickle_by_value(sys.modules[__name__])

ROWS_PER_FILE = [40_000, 25_000, 1, 60_000, 7]  # uneven, with one-row partitions


def rotate_partition(df, rotation):
    """What a user's ``map_partitions`` function does: one rotbatch call per partition on
    its x, y, z columns, every other column passed through."""
    n = len(df)
    # An (N, 3) Fortran array is three contiguous columns: the library's SoA kernel rotates
    # it in place with no further copy.
    pts = np.empty((n, 3), dtype=np.float64, order="F")
    pts[:, 0] = df["x"].to_numpy()
    pts[:, 1] = df["y"].to_numpy()
    pts[:, 2] = df["z"].to_numpy()
    rotation.apply(pts, out=pts)
    out = df.copy()
    out["x"], out["y"], out["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    return out


def transform_tile(src, dst, rotation):
    return rotbatch.transform_file(src, dst, rotation, threads=1)


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster, distributed.Client(cluster) as c:
        c.wait_for_workers(2, timeout=60)
        yield c


@pytest.fixture(scope="module")
def rotation():
    return Rotation.from_euler("ZYX", [30, 20, 10], degrees=True)


def write_dataset(root, rows_per_file, seed=5):
    rng = np.random.default_rng(seed)
    start = 0
    for k, n in enumerate(rows_per_file):
        table = pa.table(
            {
                "id": np.arange(start, start + n, dtype=np.int64),
                "x": rng.normal(size=n) * 100,
                "y": rng.normal(size=n) * 100,
                "z": rng.normal(size=n) * 10,
                "intensity": rng.integers(0, 60000, n).astype(np.uint16),
            }
        )
        # Small row groups, so a file is several pieces inside Parquet as well.
        pq.write_table(table, root / f"part-{k:03d}.parquet", row_group_size=16_384)
        start += n
    return start


def test_map_partitions_over_a_multi_file_dataset(tmp_path, client, rotation):
    total = write_dataset(tmp_path, ROWS_PER_FILE)
    ddf = dd.read_parquet(str(tmp_path))
    assert ddf.npartitions >= len(ROWS_PER_FILE)
    got = ddf.map_partitions(rotate_partition, rotation, meta=ddf._meta).compute()
    got = got.sort_values("id").reset_index(drop=True)

    serial = pq.read_table(str(tmp_path)).to_pandas().sort_values("id").reset_index(drop=True)
    want = rotate_partition(serial, rotation)
    assert len(got) == total == len(want)
    np.testing.assert_array_equal(got["id"].to_numpy(), np.arange(total))
    for k in ("x", "y", "z"):
        np.testing.assert_array_equal(got[k].to_numpy(), want[k].to_numpy())
    np.testing.assert_array_equal(got["intensity"].to_numpy(), serial["intensity"].to_numpy())
    assert got["intensity"].dtype == np.uint16

    pts = serial[["x", "y", "z"]].to_numpy(copy=True)  # pandas 3 hands out read-only views
    ref = S.from_euler("ZYX", [30, 20, 10], degrees=True).apply(pts)
    np.testing.assert_allclose(got[["x", "y", "z"]].to_numpy(), ref, rtol=0, atol=1e-11)
    # The rotation moved the points (a no-op would pass the comparisons above only if the
    # serial path were a no-op too).
    assert np.abs(got["x"].to_numpy() - serial["x"].to_numpy()).max() > 1.0


def test_map_partitions_runs_on_both_workers(tmp_path, client):
    # Without this, the test above could pass with one worker doing everything.
    write_dataset(tmp_path, [20_000] * 6)
    ddf = dd.read_parquet(str(tmp_path))

    def where(df):
        import time

        import distributed as d

        # Long enough that the idle worker takes tasks before the busy one finishes them all
        # (a tiny partition is done in microseconds); no time is measured or asserted.
        time.sleep(0.2)
        return pd.DataFrame({"worker": [d.get_worker().address], "rows": [len(df)]})

    seen = ddf.map_partitions(where, meta={"worker": object, "rows": np.int64}).compute()
    assert seen["rows"].sum() == 120_000
    assert seen["worker"].nunique() == 2, f"partitions ran on {set(seen['worker'])}"


def test_client_map_over_tiles(tmp_path, client, rotation):
    rng = np.random.default_rng(8)
    tiles = []
    for k in range(6):
        n = 3000 + 1000 * k
        src = tmp_path / f"tile-{k}.ply"
        rotbatch.write_points(
            src,
            {
                "x": rng.normal(size=n) * 50,
                "y": rng.normal(size=n) * 50,
                "z": rng.normal(size=n),
                "intensity": rng.integers(0, 60000, n).astype(np.uint16),
            },
        )
        tiles.append((src, tmp_path / f"tile-{k}.rotated.ply", n))

    futures = client.map(
        transform_tile,
        [str(s) for s, _, _ in tiles],
        [str(d) for _, d, _ in tiles],
        rotation=rotation,
    )
    counts = client.gather(futures)
    assert counts == [n for _, _, n in tiles]

    for src, dst, n in tiles:
        before, after = rotbatch.read_points(src), rotbatch.read_points(dst)
        pts = np.stack([before["x"], before["y"], before["z"]], axis=1)
        want = rotation.apply(pts)
        got = np.stack([after["x"], after["y"], after["z"]], axis=1)
        assert got.shape == (n, 3)
        # Float64 binary PLY both ways; transform_file runs the affine kernel (R·p + 0),
        # apply the matrix kernel: equal up to the last bits of rounding.
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(after["intensity"], before["intensity"])
