"""transform_file, read_points and write_points: the library's file API from Python."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as S

import rotbatch
from rotbatch import Rotation as R


@pytest.fixture
def cloud():
    rng = np.random.default_rng(2)
    n = 1000
    return {
        "x": rng.normal(size=n) * 10,
        "y": rng.normal(size=n) * 10,
        "z": rng.normal(size=n),
        "intensity": rng.integers(0, 60000, n).astype(np.uint16),
        "red": rng.integers(0, 255, n).astype(np.uint8),
    }


@pytest.mark.parametrize("ext", ["ply", "csv", "xyz", "las", "laz"])
def test_write_then_read_round_trips(tmp_path, cloud, ext):
    p = tmp_path / f"c.{ext}"
    if ext in ("las", "laz"):
        # LAS has no `red` without the rest of a colour: the library says what it dropped.
        with pytest.warns(UserWarning) as caught:
            assert rotbatch.write_points(p, cloud) == 1000
        assert any("red" in str(w.message) for w in caught)
    else:
        assert rotbatch.write_points(p, cloud) == 1000
    back = rotbatch.read_points(p)
    assert list(back)[:3] == ["x", "y", "z"]
    tol = 1e-3 if ext in ("las", "laz") else 1e-9
    for k in "xyz":
        np.testing.assert_allclose(back[k], cloud[k], atol=tol)
    if ext == "ply":
        assert back["intensity"].dtype == np.uint16 and back["red"].dtype == np.uint8
    if ext in ("ply", "csv"):
        np.testing.assert_array_equal(back["intensity"], cloud["intensity"])


def test_write_points_refuses_bad_input(tmp_path, cloud):
    p = tmp_path / "c.ply"
    with pytest.raises(ValueError, match="values for"):
        rotbatch.write_points(p, cloud["x"], cloud["y"][:-1], cloud["z"])
    bad = dict(cloud)
    bad["x"] = bad["x"].copy()
    bad["x"][3] = np.nan
    with pytest.raises(ValueError, match="point 3"):
        rotbatch.write_points(p, bad)
    assert not p.exists()
    rotbatch.write_points(p, cloud)
    with pytest.raises(OSError, match="exists"):
        rotbatch.write_points(p, cloud)
    rotbatch.write_points(p, cloud, force=True)
    with pytest.raises(ValueError):
        rotbatch.write_points(tmp_path / "c.e57", cloud)
    with pytest.raises(ValueError, match="dtype"):
        rotbatch.write_points(tmp_path / "d.ply", cloud["x"], cloud["y"], cloud["z"], {"c": cloud["x"].astype(complex)})


def test_read_points_errors(tmp_path):
    with pytest.raises(OSError):
        rotbatch.read_points(tmp_path / "missing.ply")
    p = tmp_path / "bad.xyz"
    p.write_text("1 2 3\n4 five 6\n")
    with pytest.raises(ValueError, match="bad.xyz"):
        rotbatch.read_points(p)


@pytest.mark.parametrize("center", ["origin", "centroid", (1.0, -2.0, 3.0)])
def test_transform_file_matches_apply(tmp_path, cloud, center):
    src = tmp_path / "in.ply"
    rotbatch.write_points(src, cloud)
    r = R.from_euler("ZYX", [30, -10, 75], degrees=True)
    t = np.array([5.0, 6.0, -7.0])
    dst = tmp_path / "out.ply"
    n = rotbatch.transform_file(src, dst, r, translate=t, center=center, threads=2)
    assert n == 1000
    p = np.stack([cloud["x"], cloud["y"], cloud["z"]], axis=1)
    c = p.mean(axis=0) if center == "centroid" else np.zeros(3) if center == "origin" else np.array(center)
    want = S.from_quat(r.as_quat()).apply(p - c) + c + t
    out = rotbatch.read_points(dst)
    np.testing.assert_allclose(np.stack([out["x"], out["y"], out["z"]], axis=1), want, atol=1e-9)
    np.testing.assert_array_equal(out["intensity"], cloud["intensity"])


def test_transform_file_errors(tmp_path, cloud):
    src = tmp_path / "in.xyz"
    rotbatch.write_points(src, cloud["x"], cloud["y"], cloud["z"])
    r = R.identity()
    with pytest.raises(OSError, match="output is the input"):
        rotbatch.transform_file(src, src, r)
    dst = tmp_path / "out.xyz"
    rotbatch.transform_file(src, dst, r)
    with pytest.raises(OSError, match="exists"):
        rotbatch.transform_file(src, dst, r)
    rotbatch.transform_file(src, dst, r, force=True)
    with pytest.raises(OSError):
        rotbatch.transform_file(tmp_path / "none.xyz", tmp_path / "o2.xyz", r)
    bad = tmp_path / "bad.xyz"
    bad.write_text("1 2 3\n1 2\n")
    with pytest.raises(ValueError, match="line 2"):
        rotbatch.transform_file(bad, tmp_path / "o3.xyz", r)
    assert not (tmp_path / "o3.xyz").exists()
    with pytest.raises(ValueError):
        rotbatch.transform_file(src, tmp_path / "o4.xyz", R.random(2, rng=1))
    with pytest.raises(ValueError):
        rotbatch.transform_file(src, tmp_path / "o4.xyz", r, center="middle")
    with pytest.raises(ValueError):
        rotbatch.transform_file(src, tmp_path / "o4.xyz", r, threads=0)
    # A scipy rotation is accepted too.
    rotbatch.transform_file(src, tmp_path / "o5.xyz", S.from_euler("z", 10, degrees=True))
