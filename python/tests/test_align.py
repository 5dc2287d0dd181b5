"""align_points / align_frames against scipy's align_vectors (on centred points) and an
independent SVD (Kabsch) fit in numpy, on the same data."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as S

import rotbatch
from rotbatch import Rotation, align_frames, align_frames_rmsd, align_points


def kabsch(src, tgt, w=None, scale=False):
    """The weighted similarity fit by SVD (Umeyama 1991), in float64."""
    w = np.ones(len(src)) if w is None else np.asarray(w, float)
    ws = w / w.sum()
    cs, ct = ws @ src, ws @ tgt
    a, b = src - cs, tgt - ct
    h = (a * ws[:, None]).T @ b
    u, d, vt = np.linalg.svd(h)
    e = np.diag([1, 1, np.sign(np.linalg.det(vt.T @ u.T))])
    r = vt.T @ e @ u.T
    s = (d * np.diag(e)).sum() / (ws @ (a * a).sum(1)) if scale else 1.0
    t = ct - s * r @ cs
    res = tgt - (s * src @ r.T + t)
    return r, t, s, np.sqrt(ws @ (res * res).sum(1))


@pytest.mark.parametrize("scale", [False, True])
@pytest.mark.parametrize("weighted", [False, True])
def test_recovers_a_noisy_similarity_like_svd(scale, weighted):
    rng = np.random.default_rng(7)
    src = rng.normal(size=(500, 3)) * [3, 2, 1] + [1e3, -2e3, 50]
    r = S.random(random_state=3)
    s = 1.7 if scale else 1.0
    tgt = s * r.apply(src) + [10, -4, 2] + rng.normal(scale=0.01, size=src.shape)
    w = rng.uniform(0.1, 2, size=500) if weighted else None
    fit = align_points(src, tgt, weights=w, scale=scale)
    rk, tk, sk, dk = kabsch(src, tgt, w, scale)
    assert fit.conditioning == "unique"
    np.testing.assert_allclose(fit.rotation.as_matrix(), rk, atol=1e-9)
    np.testing.assert_allclose(fit.translation, tk, atol=1e-6)
    assert fit.scale == pytest.approx(sk, rel=1e-9)
    assert fit.rmsd == pytest.approx(dk, rel=1e-6)
    m = fit.as_matrix()
    np.testing.assert_allclose(fit.apply(src), src @ m[:3, :3].T + m[:3, 3], atol=1e-9)


def test_rotation_matches_scipy_align_vectors_on_centred_points():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(200, 3))
    tgt = S.random(random_state=9).apply(src) + rng.normal(scale=0.05, size=src.shape)
    fit = align_points(src, tgt)
    sc, _ = S.align_vectors(tgt - tgt.mean(0), src - src.mean(0))
    assert Rotation.from_quat(sc.as_quat()).approx_equal(fit.rotation, atol=1e-10)


def test_float32_input_gives_the_float64_fit_to_float32_precision():
    rng = np.random.default_rng(2)
    src = rng.normal(size=(1000, 3))
    tgt = S.random(random_state=4).apply(src) + 5
    f64 = align_points(src, tgt)
    f32 = align_points(src.astype(np.float32), tgt.astype(np.float32))
    assert f32.rotation.approx_equal(f64.rotation, atol=1e-6)
    np.testing.assert_allclose(f32.translation, f64.translation, atol=1e-5)
    # The reported RMSD is that of the returned map on the float32 points, in float64.
    s32, t32 = src.astype(np.float32).astype(float), tgt.astype(np.float32).astype(float)
    res = t32 - f32.apply(s32)
    assert f32.rmsd == pytest.approx(np.sqrt((res * res).sum(1).mean()), rel=1e-6)


def test_never_a_reflection():
    rng = np.random.default_rng(5)
    src = rng.normal(size=(50, 3))
    mirrored = src * [1, 1, -1]
    fit = align_points(src, mirrored)
    assert np.linalg.det(fit.rotation.as_matrix()) == pytest.approx(1.0)


def test_collinear_points_are_flagged():
    t = np.linspace(0, 1, 10)[:, None]
    line = t * [1.0, 2.0, 3.0]
    fit = align_points(line, line + 1)
    assert fit.conditioning == "collinear"
    np.testing.assert_allclose(fit.apply(line), line + 1, atol=1e-9)


@pytest.mark.parametrize(
    "src, tgt, w, match",
    [
        (np.zeros((2, 3)), np.zeros((2, 3)), None, "at least 3"),
        (np.ones((5, 3)), np.random.default_rng(0).normal(size=(5, 3)), None, "coincid"),
        (np.eye(3), np.eye(3), [0, 0, 0], "weight"),
        (np.eye(3), np.eye(3), [1, -1, 1], "weight"),
        (np.array([[0, 0, 0], [1, 0, np.nan], [0, 1, 0]]), np.eye(3), None, "1"),
        (np.eye(3), np.eye(4)[:, :3], None, "shape"),
        (np.eye(3), np.eye(3), [1, 1], "weights"),
        (np.eye(3)[:, :2], np.eye(3)[:, :2], None, "shape"),
    ],
)
def test_bad_input_is_a_value_error_naming_the_problem(src, tgt, w, match):
    with pytest.raises(ValueError, match=match):
        align_points(src, tgt, weights=w)


def test_frames_match_one_fit_per_frame():
    rng = np.random.default_rng(3)
    ref = rng.normal(size=(64, 3))
    rots = S.random(50, random_state=8)
    frames = np.stack([rots[i].apply(ref) + rng.normal(size=3) for i in range(50)])
    frames += rng.normal(scale=1e-3, size=frames.shape)
    fits = align_frames(frames, ref)
    assert len(fits) == 50 and fits.translations.shape == (50, 3)
    for i in (0, 17, 49):
        # Each frame is moved onto the reference, as MDTraj superposes.
        one = align_points(frames[i], ref)
        assert fits.rotations[i].approx_equal(one.rotation, atol=1e-9)
        np.testing.assert_allclose(fits.translations[i], one.translation, atol=1e-9)
        assert fits.rmsd[i] == pytest.approx(one.rmsd, rel=1e-6)
    assert fits.as_matrix().shape == (50, 4, 4)
    # The fitted rotation is the one that made the frame.
    err = (S.from_quat(fits.rotations.as_quat()) * rots).magnitude()
    assert err.max() < 1e-3


def test_frames_rmsd_is_mdtraj_rmsd():
    # MDTraj's rmsd(target, reference) is sqrt(Σ‖x − R y‖² / M) after centring each frame:
    # the unweighted rmsd here.
    rng = np.random.default_rng(4)
    ref = rng.normal(size=(30, 3))
    frames = ref[None] + rng.normal(scale=0.1, size=(20, 30, 3))
    fits = align_frames(frames, ref)
    for i in range(20):
        *_, d = kabsch(frames[i], ref)
        assert fits.rmsd[i] == pytest.approx(d, rel=1e-9)


def test_frames_rmsd_only_matches_the_full_fit():
    rng = np.random.default_rng(5)
    ref = rng.normal(size=(100, 3))
    frames = ref[None] + rng.normal(scale=0.05, size=(40, 100, 3))
    w = rng.uniform(0.5, 2.0, size=100)
    for dtype in (np.float64, np.float32):
        f, r = frames.astype(dtype), ref.astype(dtype)
        for kw in ({}, {"weights": w}, {"scale": True}):
            d = align_frames_rmsd(f, r, **kw)
            assert d.shape == (40,) and d.dtype == np.float64
            np.testing.assert_allclose(d, align_frames(f, r, **kw).rmsd, rtol=1e-9)
    for i in (0, 39):
        *_, want = kabsch(frames[i], ref)
        assert align_frames_rmsd(frames, ref)[i] == pytest.approx(want, rel=1e-9)
    with pytest.raises(ValueError, match="3 points"):
        align_frames_rmsd(np.zeros((2, 4, 3)), ref[:3])


def test_frames_bad_shapes():
    ref = np.eye(3)
    with pytest.raises(ValueError, match=r"\(F, M, 3\)"):
        align_frames(np.zeros((4, 3)), ref)
    with pytest.raises(ValueError, match="3 points"):
        align_frames(np.zeros((2, 4, 3)), ref)


def test_align_names_are_exported():
    for name in ("align_points", "align_frames", "align_frames_rmsd", "Alignment", "FrameAlignments"):
        assert name in rotbatch.__all__
