"""rotbatch.Rotation against scipy.spatial.transform.Rotation on the same inputs."""

import copy
import itertools
import pickle
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as S
from scipy.spatial.transform import Slerp as SSlerp

import rotbatch
from rotbatch import Rotation as R
from rotbatch import Slerp

SEQS = ["".join(p) for p in itertools.permutations("xyz")] + [
    a + b + a for a in "xyz" for b in "xyz" if a != b
]
SEQS = SEQS + [s.upper() for s in SEQS]
assert len(SEQS) == 24


def same_rotation(q1, q2, tol=1e-12):
    """Quaternion arrays equal up to sign, per row."""
    q1, q2 = np.atleast_2d(q1), np.atleast_2d(q2)
    d = np.minimum(np.abs(q1 - q2).max(axis=1), np.abs(q1 + q2).max(axis=1))
    return bool(np.all(d < tol))


@pytest.fixture
def quats():
    return np.random.default_rng(42).normal(size=(200, 4))


def test_from_quat_matches_scipy_including_non_unit(quats):
    scaled = quats * np.linspace(0.01, 50, len(quats))[:, None]
    np.testing.assert_allclose(R.from_quat(scaled).as_quat(), S.from_quat(scaled).as_quat(), atol=1e-15)
    for kw in [dict(canonical=True), dict(scalar_first=True), dict(canonical=True, scalar_first=True)]:
        np.testing.assert_allclose(R.from_quat(quats).as_quat(**kw), S.from_quat(quats).as_quat(**kw), atol=1e-15)
    sf = R.from_quat(quats, scalar_first=True).as_quat()
    np.testing.assert_allclose(sf, S.from_quat(quats, scalar_first=True).as_quat(), atol=1e-15)


def test_single_vs_stack_shapes():
    r = R.from_quat([0, 0, 0, 2])
    assert r.single and r.as_quat().shape == (4,) and r.as_matrix().shape == (3, 3)
    s = R.from_quat([[0, 0, 0, 2]])
    assert not s.single and len(s) == 1 and s.as_quat().shape == (1, 4)
    with pytest.raises(TypeError):
        len(r)
    with pytest.raises(TypeError):
        r[0]
    assert isinstance(r.magnitude(), float)
    assert s.magnitude().shape == (1,)


@pytest.mark.parametrize("bad", [[0, 0, 0, 0], [[1, 0, 0, 0], [0, 0, 0, 0]]])
def test_zero_quaternion_is_a_value_error(bad):
    with pytest.raises(ValueError):
        S.from_quat(bad)
    with pytest.raises(ValueError, match="zero norm"):
        R.from_quat(bad)


@pytest.mark.parametrize("bad", [[np.nan, 0, 0, 1], [np.inf, 0, 0, 1]])
def test_non_finite_quaternion_is_refused(bad):
    with pytest.raises(ValueError, match="finite|NaN|inf"):
        R.from_quat(bad)


@pytest.mark.parametrize("shape", [(3,), (2, 5), (2, 2, 4)])
def test_bad_quat_shapes(shape):
    with pytest.raises(ValueError):
        R.from_quat(np.ones(shape))


def test_matrix_round_trip_and_scipy(quats):
    m = S.from_quat(quats).as_matrix()
    np.testing.assert_allclose(R.from_quat(quats).as_matrix(), m, atol=1e-15)
    assert same_rotation(R.from_matrix(m).as_quat(), S.from_matrix(m).as_quat())
    assert R.from_matrix(m[0]).single
    # Slightly non-orthonormal matrices are accepted as scipy does.
    noisy = m + 1e-3 * np.random.default_rng(0).normal(size=m.shape)
    assert same_rotation(R.from_matrix(noisy).as_quat(), S.from_matrix(noisy).as_quat(), tol=5e-3)
    with pytest.raises(ValueError):
        R.from_matrix(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError):
        R.from_matrix(np.eye(4))


@pytest.mark.parametrize("degrees", [False, True])
def test_rotvec(quats, degrees):
    s = S.from_quat(quats)
    rv = s.as_rotvec(degrees=degrees)
    np.testing.assert_allclose(R.from_quat(quats).as_rotvec(degrees=degrees), rv, atol=1e-12)
    assert same_rotation(R.from_rotvec(rv, degrees=degrees).as_quat(), s.as_quat())
    np.testing.assert_allclose(R.from_rotvec([0, 0, 0]).as_quat(), [0, 0, 0, 1])
    # Tiny vectors (the series branch) agree too.
    tiny = np.array([[1e-9, -2e-9, 3e-10], [1e-5, 0, 0]])
    np.testing.assert_allclose(R.from_rotvec(tiny).as_quat(), S.from_rotvec(tiny).as_quat(), atol=1e-16)


def test_mrp(quats):
    s = S.from_quat(quats)
    np.testing.assert_allclose(R.from_quat(quats).as_mrp(), s.as_mrp(), atol=1e-13)
    p = np.random.default_rng(3).normal(size=(50, 3)) * 3
    assert same_rotation(R.from_mrp(p).as_quat(), S.from_mrp(p).as_quat())
    assert R.from_mrp([0.1, 0.2, 0.3]).single


@pytest.mark.parametrize("seq", SEQS)
@pytest.mark.parametrize("degrees", [False, True])
def test_euler_all_24_sequences(quats, seq, degrees):
    s = S.from_quat(quats)
    r = R.from_quat(quats)
    np.testing.assert_allclose(r.as_euler(seq, degrees=degrees), s.as_euler(seq, degrees=degrees), atol=1e-9)
    angles = s.as_euler(seq, degrees=degrees)
    assert same_rotation(R.from_euler(seq, angles, degrees=degrees).as_quat(), S.from_euler(seq, angles, degrees=degrees).as_quat())


@pytest.mark.parametrize("seq", SEQS)
def test_gimbal_lock_warns_and_sets_third_angle_to_zero(seq):
    tb = len(set(seq.lower())) == 3
    mid = [[0.0, 90.0, 0.0], [10.0, -90.0, 0.0]] if tb else [[20.0, 0.0, 0.0], [-30.0, 180.0, 0.0]]
    angles = np.array(mid)
    angles[:, 2] = 35.0  # a third angle that cannot be recovered
    s = S.from_euler(seq, angles, degrees=True)
    r = R.from_euler(seq, angles, degrees=True)
    with pytest.warns(UserWarning, match="Gimbal lock"):
        e_s = s.as_euler(seq, degrees=True)
    with pytest.warns(UserWarning, match="Gimbal lock"):
        e_r = r.as_euler(seq, degrees=True)
    np.testing.assert_allclose(e_r[:, 2], 0.0)
    np.testing.assert_allclose(e_r, e_s, atol=1e-6)
    # The angles still describe the rotation.
    assert same_rotation(R.from_euler(seq, e_r, degrees=True).as_quat(), r.as_quat(), tol=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r.as_euler(seq, suppress_warnings=True)


def test_euler_short_sequences_and_shapes():
    for seq, ang in [("z", 30), ("z", [[30], [40]]), ("Y", [[5]]), ("zy", [30, 40]), ("XY", [[1, 2], [3, 4]])]:
        s = S.from_euler(seq, ang, degrees=True)
        r = R.from_euler(seq, ang, degrees=True)
        assert r.single == s.single
        assert same_rotation(r.as_quat(), s.as_quat())
    for bad in ["", "xyzx", "xYz", "xxy", "abc"]:
        with pytest.raises(ValueError):
            R.from_euler(bad, [1, 2, 3][: max(1, min(3, len(bad)))])
    with pytest.raises(ValueError):
        R.from_euler("xyz", [1, 2])
    with pytest.raises(ValueError):
        R.identity().as_euler("xy")


def test_identity_random_concatenate():
    assert R.identity().single and np.allclose(R.identity().as_quat(), [0, 0, 0, 1])
    assert len(R.identity(5)) == 5
    for seed in [0, 7]:
        np.testing.assert_allclose(R.random(10, rng=seed).as_quat(), S.random(10, rng=seed).as_quat(), atol=1e-15)
        np.testing.assert_allclose(
            R.random(rng=np.random.default_rng(seed)).as_quat(),
            S.random(rng=np.random.default_rng(seed)).as_quat(),
            atol=1e-15,
        )
    np.testing.assert_allclose(R.random(4, random_state=3).as_quat(), S.random(4, rng=3).as_quat(), atol=1e-15)
    assert R.random().single
    c = R.concatenate([R.identity(), R.random(3, rng=1), R.random(rng=2)])
    assert len(c) == 5 and not c.single
    with pytest.raises(TypeError):
        R.concatenate([R.identity(), 1])


def test_inv_mul_power_magnitude(quats):
    a, b = quats[:100], quats[100:]
    ra, rb, sa, sb = R.from_quat(a), R.from_quat(b), S.from_quat(a), S.from_quat(b)
    assert same_rotation((ra * rb).as_quat(), (sa * sb).as_quat())
    assert same_rotation((ra[0] * rb).as_quat(), (sa[0] * sb).as_quat())
    assert same_rotation((ra * rb[3]).as_quat(), (sa * sb[3]).as_quat())
    assert (ra[0] * rb[0]).single and not (ra[0] * rb[0:1]).single
    with pytest.raises(ValueError):
        ra[:3] * rb[:4]
    assert same_rotation(ra.inv().as_quat(), sa.inv().as_quat())
    for n in [0, 1, -1, 2, 0.5, -2.5, 3.7]:
        assert same_rotation((ra**n).as_quat(), (sa**n).as_quat(), tol=1e-11), n
    with pytest.raises(NotImplementedError):
        pow(ra, 2, 3)
    np.testing.assert_allclose(ra.magnitude(), sa.magnitude(), atol=1e-12)


def test_approx_equal(quats):
    ra = R.from_quat(quats)
    rb = R.from_quat(quats * -3)  # the same rotations
    assert np.all(ra.approx_equal(rb))
    off = ra * R.from_rotvec([0, 0, 1e-3])
    assert not np.any(ra.approx_equal(off))
    assert np.all(ra.approx_equal(off, atol=0.1, degrees=True))
    s = S.from_quat(quats)
    so = s * S.from_rotvec([0, 0, 1e-3])
    np.testing.assert_array_equal(ra.approx_equal(off, atol=1.1e-3), s.approx_equal(so, atol=1.1e-3))
    assert ra[0].approx_equal(rb[0]) is True


def test_mean(quats):
    s, r = S.from_quat(quats[:20]), R.from_quat(quats[:20])
    assert same_rotation(r.mean().as_quat(), s.mean().as_quat(), tol=1e-12)
    w = np.linspace(0, 3, 20)
    assert same_rotation(r.mean(weights=w).as_quat(), s.mean(weights=w).as_quat(), tol=1e-12)
    with pytest.raises(ValueError):
        r.mean(weights=-w)
    with pytest.raises(ValueError):
        r.mean(weights=w[:3])


def test_align_vectors():
    rng = np.random.default_rng(5)
    b = rng.normal(size=(10, 3))
    a = S.random(rng=1).apply(b) + 0.01 * rng.normal(size=(10, 3))
    w = rng.uniform(0.1, 2, 10)
    for kw in [dict(), dict(weights=w)]:
        r, rssd, sens = R.align_vectors(a, b, return_sensitivity=True, **kw)
        s, srssd, ssens = S.align_vectors(a, b, return_sensitivity=True, **kw)
        assert same_rotation(r.as_quat(), s.as_quat(), tol=1e-10)
        assert abs(rssd - srssd) < 1e-10
        np.testing.assert_allclose(sens, ssens, rtol=1e-8, atol=1e-12)
    # One pair, one infinite weight.
    r, rssd = R.align_vectors([0, 0, 1], [1, 0, 0])
    s, srssd = S.align_vectors([0, 0, 1], [1, 0, 0])
    assert same_rotation(r.as_quat(), s.as_quat(), tol=1e-12) and rssd == 0 and srssd < 1e-12
    winf = w.copy()
    winf[2] = np.inf
    r, rssd = R.align_vectors(a, b, weights=winf)
    s, srssd = S.align_vectors(a, b, weights=winf)
    assert same_rotation(r.as_quat(), s.as_quat(), tol=1e-9) and abs(rssd - srssd) < 1e-9
    with pytest.raises(ValueError):
        R.align_vectors(a, b, weights=winf, return_sensitivity=True)
    with pytest.raises(ValueError):
        R.align_vectors(a, b[:3])
    with pytest.raises(ValueError):
        R.align_vectors(a, b, weights=-w)


def test_indexing_slicing_iteration(quats):
    r, s = R.from_quat(quats), S.from_quat(quats)
    for idx in [0, -1, 17, slice(3, 9), slice(None, None, -3), [1, 5, 2], np.array([True, False] * 100)]:
        np.testing.assert_allclose(r[idx].as_quat(), s[idx].as_quat())
        assert r[idx].single == s[idx].single
    with pytest.raises(IndexError):
        r[200]
    assert len(list(r[:4])) == 4 and all(x.single for x in r[:4])


def test_pickle_and_copy(quats):
    r = R.from_quat(quats)
    for obj in [r, r[3], R.identity(0)]:
        back = pickle.loads(pickle.dumps(obj))
        np.testing.assert_array_equal(back.as_quat(), obj.as_quat())
        assert back.single == obj.single
        c = copy.deepcopy(obj)
        np.testing.assert_array_equal(c.as_quat(), obj.as_quat())


def test_slerp():
    times = [0, 1, 2.5, 4]
    key = S.random(4, rng=11)
    s = SSlerp(times, key)
    r = Slerp(times, R.from_quat(key.as_quat()))
    t = np.linspace(0, 4, 33)
    assert same_rotation(r(t).as_quat(), s(t).as_quat(), tol=1e-12)
    assert r(1.7).single
    with pytest.raises(ValueError):
        r(5)
    with pytest.raises(ValueError):
        Slerp([0, 0], R.random(2, rng=1))
    with pytest.raises(ValueError):
        Slerp([0], R.random(1, rng=1))


def test_empty_stacks():
    e = R.from_quat(np.zeros((0, 4)))
    assert len(e) == 0 and e.as_matrix().shape == (0, 3, 3)
    assert e.as_euler("xyz").shape == (0, 3)
    assert R.identity(0).apply(np.zeros((0, 3))).shape == (0, 3)


def test_engine_info():
    tier, threshold = rotbatch.engine_info()
    assert tier in {"scalar", "wide", "avx2", "avx512"} and threshold > 0


@pytest.mark.parametrize(
    "make",
    [
        lambda: R.from_euler("xyz", [0, np.nan, 0]),
        lambda: R.from_rotvec([np.inf, 0, 0]),
        lambda: R.from_matrix(np.full((3, 3), np.nan)),
        lambda: R.from_mrp([0, np.nan, 1]),
        lambda: R.identity() ** np.nan,
        lambda: R.random(3, rng=0).mean(weights=[1, np.nan, 1]),
        lambda: R.align_vectors([[1, 0, 0], [0, np.nan, 0]], [[1, 0, 0], [0, 1, 0]]),
    ],
)
def test_non_finite_input_is_a_value_error_not_nan(make):
    with pytest.raises(ValueError):
        make()


def test_error_messages_name_the_index():
    q = np.ones((5, 4))
    q[3] = [0, 0, np.nan, 1]
    with pytest.raises(ValueError, match="index 3"):
        R.from_quat(q)
