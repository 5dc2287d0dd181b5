"""Rotation.apply: scipy's results for every dtype, layout, broadcast and out= combination."""

import threading

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as S

import rotbatch
from rotbatch import Rotation as R

THRESHOLD = rotbatch.engine_info()[1]


def pair(n, seed=0):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return R.from_quat(q), S.from_quat(q)


def points(n, seed=1, dtype=np.float64):
    return (np.random.default_rng(seed).normal(size=(n, 3)) * 10).astype(dtype)


def tol(dtype):
    return 1e-12 if dtype == np.float64 else 1e-4


@pytest.mark.parametrize("n", [0, 1, 2, 7, 33, 1000])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("inverse", [False, True])
def test_one_rotation_many_points(n, dtype, inverse):
    r, s = pair(1)
    r, s = r[0], s[0]
    v = points(n, dtype=dtype)
    got = r.apply(v, inverse=inverse)
    assert got.dtype == dtype and got.shape == (n, 3)
    want = s.apply(v.astype(np.float64), inverse=inverse)
    np.testing.assert_allclose(got, want, atol=tol(dtype) * 30)


@pytest.mark.parametrize("n", [2, 9, 1000])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("inverse", [False, True])
def test_per_point_rotations(n, dtype, inverse):
    r, s = pair(n)
    v = points(n, dtype=dtype)
    got = r.apply(v, inverse=inverse)
    assert got.dtype == dtype
    np.testing.assert_allclose(got, s.apply(v.astype(np.float64), inverse=inverse), atol=tol(dtype) * 30)


def test_broadcasting_as_scipy():
    r, s = pair(5)
    v1 = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(r.apply(v1), s.apply(v1), atol=1e-12)  # N rotations, 1 vector
    assert r.apply(v1).shape == (5, 3)
    np.testing.assert_allclose(r[0].apply(v1), s[0].apply(v1), atol=1e-12)
    assert r[0].apply(v1).shape == (3,)
    assert r[0:1].apply(v1).shape == s[0:1].apply(v1).shape == (1, 3)
    v = points(4)
    np.testing.assert_allclose(r[0:1].apply(v), s[0:1].apply(v), atol=1e-12)
    with pytest.raises(ValueError):
        r.apply(points(4))
    for bad in [np.ones(4), np.ones((4, 4)), np.ones((2, 3, 3))]:
        with pytest.raises(ValueError):
            r.apply(bad)


def test_integer_and_list_input_become_float64():
    r, s = pair(1)
    v = np.arange(12).reshape(4, 3)
    got = r[0].apply(v)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, s[0].apply(v), atol=1e-12)
    np.testing.assert_allclose(r[0].apply([[1, 2, 3]]), s[0].apply([[1, 2, 3]]), atol=1e-12)


@pytest.mark.parametrize("per_point", [False, True])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_layouts(per_point, dtype):
    n = 500
    r, s = pair(n if per_point else 1)
    if not per_point:
        r, s = r[0], s[0]
    v = points(n, dtype=dtype)
    want = s.apply(v.astype(np.float64))
    t = tol(dtype) * 30
    # (N, 3) Fortran order: three column blocks; the result keeps the order.
    f = np.asfortranarray(v)
    got = r.apply(f)
    assert got.flags.f_contiguous and got.shape == (n, 3)
    np.testing.assert_allclose(got, want, atol=t)
    # (3, N) structure of arrays.
    soa = np.ascontiguousarray(v.T)
    got = r.apply(soa)
    assert got.shape == (3, n) and got.flags.c_contiguous
    np.testing.assert_allclose(got.T, want, atol=t)
    # Strided views are copied first, still right.
    big = points(2 * n, dtype=dtype)
    view = big[::2]
    np.testing.assert_allclose(r.apply(view), s.apply(view.astype(np.float64)), atol=t)
    sub = np.asfortranarray(points(n, dtype=dtype))[:, [2, 0, 1]]
    np.testing.assert_allclose(r.apply(sub), s.apply(sub.astype(np.float64)), atol=t)


@pytest.mark.parametrize("per_point", [False, True])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_out_and_aliasing(per_point, dtype):
    n = 300
    r, s = pair(n if per_point else 1)
    if not per_point:
        r, s = r[0], s[0]
    v = points(n, dtype=dtype)
    want = s.apply(v.astype(np.float64))
    t = tol(dtype) * 30
    out = np.empty_like(v)
    res = r.apply(v, out=out)
    assert res is out
    np.testing.assert_allclose(out, want, atol=t)
    # In place, in each layout.
    for arr in [v.copy(), np.asfortranarray(v), np.ascontiguousarray(v.T)]:
        res = r.apply(arr, out=arr)
        assert res is arr
        np.testing.assert_allclose(arr if arr.shape == (n, 3) else arr.T, want, atol=t)
    # out with the other memory order than the input.
    out_f = np.asfortranarray(np.zeros_like(v))
    r.apply(v, out=out_f)
    np.testing.assert_allclose(out_f, want, atol=t)
    # A view of the same buffer that differs from it.
    buf = np.concatenate([v, np.zeros((1, 3), dtype)])
    r2 = r if not per_point else r
    r2.apply(buf[:n], out=buf[:n])
    np.testing.assert_allclose(buf[:n], want, atol=t)
    with pytest.raises(ValueError, match="dtype"):
        r.apply(v, out=np.empty(v.shape, np.float32 if dtype == np.float64 else np.float64))
    with pytest.raises(ValueError, match="shape"):
        r.apply(v, out=np.empty((n + 1, 3), dtype))
    with pytest.raises(ValueError):
        r.apply(v, out=np.empty((2 * n, 3), dtype)[::2])
    ro = np.empty_like(v)
    ro.flags.writeable = False
    with pytest.raises(ValueError):
        r.apply(v, out=ro)


def test_single_vector_out():
    r, s = pair(1)
    v = np.array([1.0, -2.0, 0.5])
    out = np.empty(3)
    res = r[0].apply(v, out=out)
    np.testing.assert_allclose(res, s[0].apply(v), atol=1e-12)
    np.testing.assert_allclose(out, s[0].apply(v), atol=1e-12)
    assert r[0].apply(v, out=v) is not None
    np.testing.assert_allclose(v, s[0].apply([1.0, -2.0, 0.5]), atol=1e-12)


def test_nan_points_propagate_as_in_scipy():
    r, s = pair(1)
    v = np.array([[np.nan, 0, 0], [1, 2, 3]])
    got, want = r[0].apply(v), s[0].apply(v)
    assert np.isnan(got[0]).any() and np.isnan(want[0]).any()
    np.testing.assert_allclose(got[1], want[1], atol=1e-12)


@pytest.mark.parametrize("per_point", [False, True])
@pytest.mark.parametrize("layout", ["C", "F", "SoA"])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_large_arrays_split_across_threads(per_point, layout, dtype):
    # Above the parallel threshold, with a tail that is not a multiple of any chunk.
    n = 2 * THRESHOLD + 12345
    r, s = pair(n if per_point else 1, seed=3)
    if not per_point:
        r, s = r[0], s[0]
    v = points(n, seed=4, dtype=dtype)
    want = s.apply(v.astype(np.float64))
    arr = {"C": v, "F": np.asfortranarray(v), "SoA": np.ascontiguousarray(v.T)}[layout]
    got = r.apply(arr)
    got = got.T if layout == "SoA" else got
    np.testing.assert_allclose(got, want, atol=tol(dtype) * 50)
    r.apply(arr, out=arr)
    np.testing.assert_allclose(arr.T if layout == "SoA" else arr, want, atol=tol(dtype) * 50)


def test_concurrent_calls_from_python_threads():
    r, s = pair(1)
    v = points(THRESHOLD + 999, seed=9)
    want = s[0].apply(v)
    results = [None] * 4

    def work(i):
        results[i] = r[0].apply(v)

    ts = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    for res in results:
        np.testing.assert_allclose(res, want, atol=1e-10)


def test_one_soa_vector_broadcasts_to_every_rotation():
    r, s = pair(6)
    v = np.array([[1.0], [2.0], [3.0]])  # (3, 1): one vector as a structure of arrays
    np.testing.assert_allclose(r.apply(v), s.apply(v.ravel()), atol=1e-12)


def _unaligned(a):
    """A float64 copy of ``a`` one byte into a buffer, as arrays deserialized from a
    message (Dask, pickle protocol 5) can be: contiguous but not aligned."""
    a = np.asarray(a, dtype=np.float64)
    buf = bytearray(a.nbytes + 1)
    u = np.frombuffer(buf, dtype=np.float64, count=a.size, offset=1).reshape(a.shape)
    u[...] = a
    assert not u.flags.aligned and u.flags.c_contiguous
    return u


def test_unaligned_arrays_are_copied_not_refused():
    import pickle

    q = [0.1, 0.2, 0.3, 0.9]
    r = R.from_quat(_unaligned(q))
    np.testing.assert_allclose(r.as_quat(), np.array(q) / np.linalg.norm(q), atol=1e-15)
    pts = np.random.default_rng(3).normal(size=(1000, 3))
    want = r.apply(pts)
    np.testing.assert_array_equal(r.apply(_unaligned(pts)), want)
    # A rotation whose stored quaternions come back unaligned from a message.
    back = pickle.loads(pickle.dumps(r, protocol=5))
    restored = R._raw(_unaligned(back._q), True).__reduce__()
    again = restored[0](*restored[1])
    np.testing.assert_array_equal(again.apply(pts), want)
    with pytest.raises(ValueError, match="out is not aligned"):
        r.apply(pts, out=_unaligned(pts))
    u = _unaligned(pts)
    with pytest.raises(ValueError, match="out is not aligned"):
        r.apply(u, out=u)
