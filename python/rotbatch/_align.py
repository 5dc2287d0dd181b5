"""Estimating rotations from corresponding points: Horn's closed form (with Umeyama's scale)
on the library's SIMD covariance pass, one set or many frames at once."""

from __future__ import annotations

import numpy as np

from . import _rotbatch as _rb


def _columns(a, name, ndim):
    """x, y, z as three contiguous 1-d arrays of one float dtype (one copy for (…, 3) input)."""
    a = np.asarray(a)
    if a.dtype not in (np.float32, np.float64):
        if not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
            raise ValueError(f"`{name}`: expected float32 or float64 coordinates, got {a.dtype}")
        a = a.astype(np.float64)
    if a.ndim != ndim or a.shape[-1] != 3:
        want = "(N, 3)" if ndim == 2 else "(F, M, 3)"
        raise ValueError(f"Expected `{name}` to have shape {want}, got {a.shape}")
    flat = a.reshape(-1, 3)
    return tuple(np.ascontiguousarray(flat[:, k]) for k in range(3)), a.dtype


def _weights(weights, m):
    if weights is None:
        return None
    w = np.ascontiguousarray(weights, dtype=np.float64)
    if w.ndim != 1 or w.shape[0] != m:
        raise ValueError(f"Expected `weights` of shape ({m},), got {w.shape}")
    return w


def _matrix(rot, t, s):
    """4×4 (or F×4×4) homogeneous matrices of x ↦ s·R·x + t."""
    r = rot.as_matrix() * np.asarray(s)[..., None, None]
    out = np.zeros(r.shape[:-2] + (4, 4))
    out[..., :3, :3] = r
    out[..., :3, 3] = t
    out[..., 3, 3] = 1.0
    return out


class Alignment:
    """What :func:`align_points` found: ``target ≈ scale · rotation.apply(source) +
    translation``, with the root-mean-square distance ``rmsd`` left after the fit (weighted
    when weights were given) and ``conditioning``: ``"unique"``, ``"collinear"`` (the points
    lie on a line: the turn about it is undetermined, the rotation returned is one of many
    equally good) or ``"ambiguous"`` (close to a reflection: two rotations fit about
    equally well)."""

    __slots__ = ("rotation", "translation", "scale", "rmsd", "conditioning")

    def __init__(self, rotation, translation, scale, rmsd, conditioning):
        self.rotation = rotation
        self.translation = translation
        self.scale = scale
        self.rmsd = rmsd
        self.conditioning = conditioning

    def as_matrix(self):
        """The 4×4 homogeneous matrix of the fitted map."""
        return _matrix(self.rotation, self.translation, self.scale)

    def apply(self, points):
        """The fitted map applied to (N, 3) or (3,) points."""
        p = np.asarray(points, dtype=np.float64)
        return self.scale * self.rotation.apply(p) + self.translation

    def __repr__(self):
        q = np.array2string(self.rotation.as_quat(), precision=6)
        t = np.array2string(self.translation, precision=6)
        return (f"Alignment(quat={q}, translation={t}, scale={self.scale:.9g}, "
                f"rmsd={self.rmsd:.6g}, conditioning={self.conditioning!r})")


class FrameAlignments:
    """What :func:`align_frames` found, one entry per frame f: the map moving frame f onto
    the reference, ``reference ≈ scales[f] · rotations[f].apply(frame) + translations[f]``;
    ``rotations`` (a stack of F), ``translations`` (F, 3), ``scales`` (F,), ``rmsd`` (F,)
    and ``conditioning`` (F words)."""

    __slots__ = ("rotations", "translations", "scales", "rmsd", "conditioning")

    def __init__(self, rotations, translations, scales, rmsd, conditioning):
        self.rotations = rotations
        self.translations = translations
        self.scales = scales
        self.rmsd = rmsd
        self.conditioning = conditioning

    def __len__(self):
        return len(self.rmsd)

    def as_matrix(self):
        """(F, 4, 4) homogeneous matrices, one per frame."""
        return _matrix(self.rotations, self.translations, self.scales)

    def __repr__(self):
        return f"FrameAlignments({len(self)} frames, max rmsd {self.rmsd.max(initial=0):.6g})"


def align_points(source, target, weights=None, scale=False):
    """The rotation, translation (and with ``scale=True`` the uniform scale) best mapping
    ``source`` onto ``target``, point i onto point i: it minimizes Σ wᵢ‖tᵢ − (s·R·sᵢ + t)‖²
    (Horn 1987; Umeyama 1991 for the scale). Proper rotations only, never a reflection.

    ``source`` and ``target`` are (N, 3) arrays, float32 or float64 (float32 is summed in
    float64); ``weights`` are N non-negative numbers. Fewer than 3 points, coincident
    points, zero total weight, NaN or infinite values raise ``ValueError`` naming the
    problem.

    >>> import numpy as np
    >>> from rotbatch import Rotation, align_points
    >>> src = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [0, 0, 3.0]])
    >>> r = Rotation.from_euler("z", 90, degrees=True)
    >>> fit = align_points(src, r.apply(src) + [1, 2, 3])
    >>> bool(np.allclose(fit.rotation.as_euler("xyz", degrees=True), [0, 0, 90]))
    True
    >>> fit.translation.round(9).tolist(), fit.rmsd < 1e-6
    ([1.0, 2.0, 3.0], True)
    """
    from . import Rotation

    s, ds = _columns(source, "source", 2)
    t, dt = _columns(target, "target", 2)
    if s[0].shape != t[0].shape:
        raise ValueError(
            f"Expected `source` and `target` to have the same shape, got "
            f"{np.shape(source)} and {np.shape(target)}"
        )
    if ds != dt:
        s = tuple(c.astype(np.float64) for c in s)
        t = tuple(c.astype(np.float64) for c in t)
    q, tr, sc, rmsd, cond = _rb.align_points(s, t, _weights(weights, s[0].shape[0]), bool(scale))
    return Alignment(Rotation._from_flat(q, True), np.array(tr), sc, rmsd, cond)


def _frame_columns(frames, reference):
    """The columns of (F, M, 3) frames and an (M, 3) reference, checked to hold the same M
    points and brought to one dtype (float64 when they differ)."""
    f, df = _columns(frames, "frames", 3)
    r, dr = _columns(reference, "reference", 2)
    fr = np.asarray(frames)
    if fr.shape[1] != r[0].shape[0]:
        raise ValueError(
            f"Expected frames of {r[0].shape[0]} points like `reference`, got {fr.shape}"
        )
    if df != dr:
        f = tuple(c.astype(np.float64) for c in f)
        r = tuple(c.astype(np.float64) for c in r)
    return f, r


def align_frames(frames, reference, weights=None, scale=False):
    """Every frame of ``frames`` (F, M, 3) moved onto ``reference`` (M, 3), point i onto
    point i, all frames in parallel: ``align_points(frames[f], reference)`` for every f, for
    trajectories and patch sets (each frame's rotation by Theobald's QCP method). Returns
    a :class:`FrameAlignments`; ``rmsd[f]`` is what MDTraj's ``rmsd(frames, reference)``
    reports for frame f.

    >>> import numpy as np
    >>> from rotbatch import Rotation, align_frames
    >>> ref = np.random.default_rng(1).normal(size=(20, 3))
    >>> turns = Rotation.from_euler("z", [0, 10, 20], degrees=True)
    >>> frames = np.stack([turns[i].apply(ref) for i in range(3)])
    >>> fits = align_frames(frames, ref)
    >>> np.round(fits.rotations.magnitude() * 180 / np.pi, 6).tolist()
    [0.0, 10.0, 20.0]
    """
    from . import Rotation

    f, r = _frame_columns(frames, reference)
    q, tr, sc, rmsd, cond = _rb.align_frames(f, r, _weights(weights, r[0].shape[0]), bool(scale))
    return FrameAlignments(Rotation._from_flat(q, False), tr.reshape(-1, 3), sc, rmsd, cond)


def align_frames_rmsd(frames, reference, weights=None, scale=False):
    """The RMSD of every frame of ``frames`` (F, M, 3) after its best fit onto
    ``reference`` (M, 3), as an (F,) float64 array, without computing the rotations: QCP's
    largest eigenvalue only, as MDTraj's ``rmsd``. Equal to ``align_frames(...).rmsd`` up
    to the last bits of Newton's final step, and faster.

    >>> import numpy as np
    >>> from rotbatch import Rotation, align_frames_rmsd
    >>> ref = np.random.default_rng(1).normal(size=(20, 3))
    >>> frames = np.stack([Rotation.from_euler("z", a, degrees=True).apply(ref) for a in (0, 30)])
    >>> frames[1, 0] += 0.5
    >>> d = align_frames_rmsd(frames, ref)
    >>> bool(d[0] < 1e-7 and 0.01 < d[1] < 0.2)
    True
    """
    f, r = _frame_columns(frames, reference)
    return _rb.align_frames_rmsd(f, r, _weights(weights, r[0].shape[0]), bool(scale))
