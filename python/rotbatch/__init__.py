"""rotbatch: SIMD batch rotation of bulk 3D point clouds, from numpy.

``rotbatch.Rotation`` is a drop-in for ``scipy.spatial.transform.Rotation`` (same names,
argument names, defaults, shapes and exceptions) whose math and point kernels are the
``rotbatch`` Rust library's: runtime-dispatched AVX-512/AVX2 kernels, split across all
cores for large arrays, with the GIL released.

What it adds to scipy's API:

- ``apply`` keeps float32 points in float32 (float64 in gives float64 out, as scipy; any
  other dtype is converted to float64, as scipy does);
- ``apply`` reads (N, 3) arrays in C or Fortran order and (3, N) structure-of-arrays
  arrays without copying, and returns the layout it was given;
- ``apply(..., out=arr)`` writes into ``arr`` (which may be the input) without allocating.

>>> import numpy as np
>>> from rotbatch import Rotation
>>> r = Rotation.from_euler("z", 90, degrees=True)
>>> np.round(r.apply([1.0, 0.0, 0.0]), 6)
array([0., 1., 0.])
>>> pts = np.zeros((4, 3), dtype=np.float32); pts[:, 0] = 1
>>> r.apply(pts, out=pts).dtype
dtype('float32')
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable

import numpy as np

from . import _rotbatch as _rb

__all__ = [
    "Rotation",
    "Slerp",
    "transform_file",
    "read_points",
    "write_points",
    "engine_info",
    "align_points",
    "align_frames",
    "align_frames_rmsd",
    "Alignment",
    "FrameAlignments",
]

_F64 = np.dtype(np.float64)
_F32 = np.dtype(np.float32)


def engine_info():
    """``(tier, parallel_threshold)``: the SIMD tier in use and the point count from which
    calls are split across threads."""
    return _rb.engine_info()


def _as_f64(a):
    a = np.asarray(a, dtype=np.float64)
    # Arrays read out of a byte buffer (Dask and pickle protocol 5 frames) can be contiguous
    # yet unaligned, which the extension cannot borrow: those are copied once.
    return a if a.flags.aligned else a.copy()


def _soa(q_xyzw_rows):
    """(N, 4) xyzw → the flat SoA layout the extension takes (all x, then y, z, w)."""
    return np.ascontiguousarray(q_xyzw_rows.T).reshape(-1)


class Rotation:
    """Rotation in 3 dimensions, as ``scipy.spatial.transform.Rotation``.

    Build one with the ``from_...`` class methods, ``identity``, ``random`` or
    ``align_vectors``; never by calling the class directly with anything but a quaternion.

    >>> from rotbatch import Rotation
    >>> r = Rotation.from_quat([0, 0, 1, 1])
    >>> r.as_quat().round(4)
    array([0.    , 0.    , 0.7071, 0.7071])
    >>> len(Rotation.random(5, rng=1))
    5
    """

    __slots__ = ("_q", "_single")

    def __init__(self, quat, normalize=True, copy=True, *, scalar_first=False):
        r = Rotation.from_quat(quat, scalar_first=scalar_first)
        self._q = r._q
        self._single = r._single

    # Internal: quaternions are kept as a (4, N) C-contiguous float64 array whose rows are
    # x, y, z, w: each component is one contiguous block, the layout the library's
    # per-point kernels read without a copy.
    @classmethod
    def _raw(cls, q_soa, single):
        self = object.__new__(cls)
        self._q = q_soa
        self._single = bool(single)
        return self

    @classmethod
    def _from_flat(cls, flat, single):
        return cls._raw(flat.reshape(4, -1), single)

    def _flat(self):
        return self._q.reshape(-1)

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_quat(cls, quat, *, scalar_first=False):
        """From quaternions, scalar last ``(x, y, z, w)`` unless ``scalar_first``; each is
        normalized. Shape (4,) gives a single rotation, (N, 4) a stack.

        >>> Rotation.from_quat([1, 0, 0, 0], scalar_first=True).as_quat()
        array([0., 0., 0., 1.])
        """
        q = _as_f64(quat)
        if q.ndim not in (1, 2) or q.shape[-1] != 4:
            raise ValueError(f"Expected `quat` to have shape (4,) or (N, 4), got {q.shape}.")
        single = q.ndim == 1
        q2 = q.reshape(-1, 4)
        if scalar_first:
            q2 = q2[:, [1, 2, 3, 0]]
        if len(q2) and not np.all(np.any(q2 != 0, axis=1)):
            raise ValueError("Found zero norm quaternions in `quat`.")
        return cls._from_flat(_rb.from_quat(_soa(q2)), single)

    @classmethod
    def from_matrix(cls, matrix, *, assume_valid=False):
        """From rotation matrices, shape (3, 3) or (N, 3, 3). A matrix that is not exactly
        orthonormal is replaced by the nearest rotation; a reflection raises ValueError.
        ``assume_valid`` is accepted for scipy's signature; the check is always made (it costs
        less than the conversion)."""
        m = _as_f64(matrix)
        if m.ndim not in (2, 3) or m.shape[-2:] != (3, 3):
            raise ValueError(
                f"Expected `matrix` to have shape (3, 3) or (N, 3, 3), got {m.shape}"
            )
        single = m.ndim == 2
        flat = np.ascontiguousarray(m).reshape(-1)
        return cls._from_flat(_rb.from_matrix(flat), single)

    @classmethod
    def from_rotvec(cls, rotvec, degrees=False):
        """From rotation vectors (axis × angle), shape (3,) or (N, 3); radians unless
        ``degrees``."""
        v = _as_f64(rotvec)
        if v.ndim not in (1, 2) or v.shape[-1] != 3:
            raise ValueError(
                f"Expected `rot_vec` to have shape (3,) or (N, 3), got {v.shape}"
            )
        if degrees:
            v = np.deg2rad(v)
        single = v.ndim == 1
        return cls._from_flat(_rb.from_rotvec(np.ascontiguousarray(v).reshape(-1)), single)

    @classmethod
    def from_mrp(cls, mrp):
        """From Modified Rodrigues Parameters, shape (3,) or (N, 3)."""
        p = _as_f64(mrp)
        if p.ndim not in (1, 2) or p.shape[-1] != 3:
            raise ValueError(f"Expected `mrp` to have shape (3,) or (N, 3), got {p.shape}")
        single = p.ndim == 1
        return cls._from_flat(_rb.from_mrp(np.ascontiguousarray(p).reshape(-1)), single)

    @classmethod
    def from_euler(cls, seq, angles, degrees=False):
        """From Euler angles. ``seq``: 1 to 3 axis letters, upper case intrinsic, lower case
        extrinsic (never mixed), as scipy. Angles of shape (k,) or scalar for k = 1 give a
        single rotation, (N, k) a stack.

        >>> Rotation.from_euler("ZYX", [90, 0, 0], degrees=True).as_rotvec().round(4)
        array([0.    , 0.    , 1.5708])
        """
        num_axes = _check_seq(seq)
        a = _as_f64(angles)
        if num_axes == 1:
            if a.ndim == 0:
                single, a2 = True, a.reshape(1, 1)
            elif a.ndim == 1:
                single, a2 = False, a.reshape(-1, 1)
            elif a.ndim == 2 and a.shape[1] == 1:
                single, a2 = False, a
            else:
                raise ValueError(
                    f"Expected angles to have shape (N, 1) or (N,) or (), got {a.shape}."
                )
        else:
            if a.ndim == 1 and a.shape[0] == num_axes:
                single, a2 = True, a.reshape(1, num_axes)
            elif a.ndim == 2 and a.shape[1] == num_axes:
                single, a2 = False, a
            else:
                raise ValueError(
                    f"Expected `angles` to be at most 2-dimensional with width equal to "
                    f"number of axes specified, got {a.shape} for shape"
                )
        if degrees:
            a2 = np.deg2rad(a2)
        # One- and two-axis sequences are the three-axis sequence they start, with zero
        # angles for the axes not given.
        full = seq
        if num_axes < 3:
            lower = seq.lower()
            pool = [c for c in "xyz" if c != lower[-1]]
            nxt = pool[0] if num_axes == 2 or pool[0] != lower[0] else pool[1]
            full = seq + (nxt.upper() if seq.isupper() else nxt)
            if num_axes == 1:
                nxt2 = [c for c in "xyz" if c != nxt][0]
                full += nxt2.upper() if seq.isupper() else nxt2
            pad = np.zeros((len(a2), 3))
            pad[:, :num_axes] = a2
            a2 = pad
        flat = _rb.from_euler(full, np.ascontiguousarray(a2).reshape(-1))
        return cls._from_flat(flat, single)

    @classmethod
    def identity(cls, num=None):
        """The identity rotation; a stack of ``num`` when given."""
        if num is None:
            return cls._raw(np.array([[0.0], [0.0], [0.0], [1.0]]), True)
        q = np.zeros((4, int(num)))
        q[3] = 1.0
        return cls._raw(q, False)

    @classmethod
    def random(cls, num=None, rng=None, *, random_state=None):
        """Uniformly distributed random rotations: the same rotations as scipy's
        ``Rotation.random`` for the same ``rng`` (normally distributed quaternions,
        normalized by the library)."""
        if random_state is not None:
            if rng is not None:
                raise ValueError("Only one of `rng` or `random_state` can be specified.")
            rng = random_state
        gen = rng if isinstance(rng, (np.random.Generator, np.random.RandomState)) else (
            np.random.default_rng(rng)
        )
        n = 1 if num is None else int(num)
        sample = gen.normal(size=(n, 4))
        r = cls.from_quat(sample)
        if num is None:
            r._single = True
        return r

    @classmethod
    def concatenate(cls, rotations):
        """One stack from an iterable of Rotations (single or stacks); a Rotation alone is
        returned as a copy."""
        if isinstance(rotations, Rotation):
            # As scipy: one Rotation is returned as it is (a copy), single or not.
            return cls._raw(rotations._q.copy(), rotations._single)
        rs = list(rotations)
        if not all(isinstance(x, Rotation) for x in rs):
            raise TypeError("input must contain Rotation objects only")
        if not rs:
            return cls._raw(np.zeros((4, 0)), False)
        return cls._raw(np.ascontiguousarray(np.concatenate([x._q for x in rs], axis=1)), False)

    @classmethod
    def align_vectors(cls, a, b, weights=None, return_sensitivity=False):
        """The rotation that best maps vectors ``b`` onto ``a`` (a ≈ R·b), minimizing
        ½ Σ wᵢ‖aᵢ − R bᵢ‖²; returns ``(rotation, rssd)`` and, when asked, the sensitivity
        matrix. As scipy: one vector pair gives the shortest rotation between them, and one
        infinite weight makes its pair a constraint."""
        a0 = _as_f64(a)
        b0 = _as_f64(b)
        a2 = np.atleast_2d(a0)
        b2 = np.atleast_2d(b0)
        if a2.shape[-1] != 3:
            raise ValueError(f"Expected input `a` to have shape (3,) or (N, 3), got {a0.shape}")
        if b2.shape[-1] != 3:
            raise ValueError(f"Expected input `b` to have shape (3,) or (N, 3), got {b0.shape}")
        if a2.shape != b2.shape:
            raise ValueError(
                "Expected inputs `a` and `b` to have same shapes"
                f", got {a0.shape} and {b0.shape} respectively."
            )
        if a2.ndim > 2:
            raise ValueError(
                "Expected inputs `a` and `b` to have shape (3,) or (N, 3), got "
                f"{a0.shape} and {b0.shape} respectively."
            )
        n = a2.shape[0]
        if weights is None:
            w = np.ones(n)
        else:
            w = _as_f64(weights)
            if w.ndim != 1:
                raise ValueError(f"Expected `weights` to be 1 dimensional, got shape {w.shape}.")
            if n > 1 and w.shape[0] != n:
                raise ValueError(
                    "Expected `weights` to have number of values equal to number of input "
                    f"vectors, got {w.shape[0]} values and {n} vectors."
                )
            if np.any(w < 0):
                raise ValueError("`weights` may not contain negative values")
        n_inf = 1 if n == 1 else int(np.sum(np.isinf(w)))
        if n_inf > 1:
            raise ValueError("Only one infinite weight is allowed")
        if n_inf == 1 and return_sensitivity:
            raise ValueError(
                "Cannot return sensitivity matrix with an infinite weight or one vector pair"
            )
        flat, rssd, sens = _rb.align_vectors(
            np.ascontiguousarray(a2).reshape(-1),
            np.ascontiguousarray(b2).reshape(-1),
            np.ascontiguousarray(np.broadcast_to(w, (n,)), dtype=np.float64),
        )
        rot = cls._from_flat(flat, True)
        if return_sensitivity:
            return rot, rssd, np.asarray(sens).reshape(3, 3)
        return rot, rssd

    # ---------------------------------------------------------------- conversion
    def as_quat(self, canonical=False, *, scalar_first=False):
        """Quaternions, scalar last unless ``scalar_first``; ``canonical`` picks w ≥ 0."""
        flat = _rb.canonical(self._flat()) if canonical else self._flat()
        q = flat.reshape(4, -1).T
        if scalar_first:
            q = q[:, [3, 0, 1, 2]]
        q = np.ascontiguousarray(q)
        return q[0] if self._single else q

    def as_matrix(self):
        """Rotation matrices, shape (3, 3) or (N, 3, 3)."""
        m = _rb.as_matrix(self._flat()).reshape(-1, 3, 3)
        return m[0] if self._single else m

    def as_rotvec(self, degrees=False):
        """Rotation vectors, angle in [0, π] (radians unless ``degrees``)."""
        v = _rb.as_rotvec(self._flat()).reshape(-1, 3)
        if degrees:
            v = np.rad2deg(v)
        return v[0] if self._single else v

    def as_mrp(self):
        """Modified Rodrigues Parameters (norm ≤ 1: the shorter of the two)."""
        v = _rb.as_mrp(self._flat()).reshape(-1, 3)
        return v[0] if self._single else v

    def as_euler(self, seq, degrees=False, *, suppress_warnings=False):
        """Euler angles in the three-axis ``seq``: first and third in (−π, π], the middle in
        [−π/2, π/2] (Tait–Bryan) or [0, π] (proper). At a gimbal lock the third angle is set
        to 0 and a UserWarning says so, as scipy does."""
        if len(seq) != 3:
            raise ValueError(f"Expected 3 axes, got {seq}.")
        _check_seq(seq)
        flat, locked = _rb.as_euler(seq, self._flat())
        if locked and not suppress_warnings:
            warnings.warn(
                "Gimbal lock detected. Setting third angle to zero since it is not possible "
                "to uniquely determine all angles.",
                UserWarning,
                stacklevel=2,
            )
        a = flat.reshape(-1, 3)
        if degrees:
            a = np.rad2deg(a)
        return a[0] if self._single else a

    # ---------------------------------------------------------------- algebra
    def apply(self, vectors, inverse=False, *, out=None):
        """Rotates vectors: shape (3,) or (N, 3), or (3, N) structure-of-arrays with N ≠ 3
        (a (3, 3) array is three vectors, as in scipy).

        One rotation applies to every vector, N rotations to N vectors or to one vector.
        float32 stays float32 and float64 stays float64; other dtypes become float64. The
        result has the input's shape and memory order. ``out`` (same shape and dtype,
        contiguous; it may be ``vectors`` itself) receives the result without allocation.

        >>> import numpy as np
        >>> Rotation.from_rotvec([0, 0, np.pi / 2]).apply(np.eye(3)).round(6)
        array([[ 0.,  1.,  0.],
               [-1.,  0.,  0.],
               [ 0.,  0.,  1.]])
        """
        v = vectors
        if type(v) is not np.ndarray or (v.dtype != _F32 and v.dtype != _F64):
            v = np.asarray(v)
            if v.dtype != _F32:
                v = v.astype(np.float64)
        nrot = self._q.shape[1]
        shape = v.shape
        soa = False
        if v.ndim == 1:
            if shape[0] != 3:
                raise ValueError(f"Expected input of shape (3,) or (P, 3), got {shape}.")
            single_vec = True
            v2 = v.reshape(1, 3)
        elif v.ndim == 2 and shape[1] == 3:
            single_vec = False
            v2 = v
        elif v.ndim == 2 and shape[0] == 3:
            single_vec = False
            soa = True
            v2 = v
        else:
            raise ValueError(f"Expected input of shape (3,) or (P, 3), got {shape}.")
        npts = v2.shape[1] if soa else v2.shape[0]
        if nrot != 1 and npts != nrot:
            if npts == 1:
                v2 = np.ascontiguousarray(np.broadcast_to(v2.reshape(1, 3), (nrot, 3)))
                npts, soa = nrot, False
            else:
                raise ValueError(
                    "Expected equal numbers of rotations and vectors , or a single "
                    f"rotation, or a single vector, got {nrot} rotations and {npts} vectors."
                )
        f = v2.flags
        if f.c_contiguous and f.aligned:
            aos = not soa
        elif f.f_contiguous and f.aligned:
            aos = soa
        elif out is v2 and not f.aligned:
            raise ValueError(_UNALIGNED_OUT)
        else:
            # Strided views, and unaligned arrays (read from a byte buffer): copied once.
            v2 = np.array(v2, order="C")
            aos = not soa
        if out is v2:
            # In place on the caller's array, which passed every check above.
            if not f.writeable:
                raise ValueError("out is read-only")
            _rb.apply(self._q.reshape(-1), None, v2, aos, bool(inverse))
            dst = v2
        elif out is None:
            dst = np.empty_like(v2)
            _rb.apply(self._q.reshape(-1), v2, dst, aos, bool(inverse))
        else:
            dst = _check_out(out, v2)
            of = dst.flags
            out_aos = (not soa) if of.c_contiguous else soa
            if npts <= 1:
                out_aos = aos
            if out_aos == aos and not np.may_share_memory(dst, v2):
                _rb.apply(self._q.reshape(-1), v2, dst, aos, bool(inverse))
            else:
                # `out` is the input, overlaps it, or has the other memory order: bring the
                # input into `out` first and rotate there in place.
                if not _same_buffer(dst, v2):
                    np.copyto(dst, v2)
                _rb.apply(self._q.reshape(-1), None, dst, out_aos, bool(inverse))
        if single_vec and self._single:
            return dst.reshape(3)
        return dst

    def inv(self):
        """The inverse rotation(s)."""
        return Rotation._from_flat(_rb.inv(self._flat()), self._single)

    def __mul__(self, other):
        """``self * other``: ``other`` applied first, then ``self`` (as scipy)."""
        if not isinstance(other, Rotation):
            return NotImplemented
        flat = _rb.mul(self._flat(), other._flat())
        return Rotation._from_flat(flat, self._single and other._single)

    def __pow__(self, n, modulus=None):
        """``self ** n``: the rotation about the same axis by n times the angle (n may be
        fractional); 0 gives the identity, −1 the inverse."""
        if modulus is not None:
            raise NotImplementedError("modulus not supported")
        return Rotation._from_flat(_rb.power(self._flat(), float(n)), self._single)

    def magnitude(self):
        """Rotation angle(s) in radians, in [0, π]."""
        m = _rb.magnitude(self._flat())
        return float(m[0]) if self._single else m

    def approx_equal(self, other, atol=None, degrees=False):
        """True where ``self`` and ``other`` differ by less than ``atol`` (radians, or
        degrees when ``degrees``; default 1e-8 rad)."""
        if atol is None:
            if degrees:
                warnings.warn(
                    "atol must be set to use the degrees flag, defaulting to 1e-8 radians.",
                    stacklevel=2,
                )
            atol = 1e-8
        elif degrees:
            atol = np.deg2rad(atol)
        if not isinstance(other, Rotation):
            raise TypeError("other must be a Rotation")
        n1, n2 = len(self._q[0]), len(other._q[0])
        if n1 != n2 and n1 != 1 and n2 != 1:
            raise ValueError(
                "Expected equal number of rotations in both or a single rotation in either "
                f"object, got {n1} rotations in first and {n2} rotations in second object."
            )
        ang = _rb.angle_between(self._flat(), other._flat())
        res = ang < atol
        if self._single and other._single:
            return bool(res[0])
        return res

    def mean(self, weights=None):
        """The weighted mean rotation (the chordal L2 mean, Markley's method, as scipy)."""
        n = self._q.shape[1]
        if weights is None:
            w = np.ones(n)
        else:
            w = _as_f64(weights)
            if w.ndim != 1:
                raise ValueError(f"Expected `weights` to be 1 dimensional, got shape {w.shape}.")
            if w.shape[0] != n:
                raise ValueError(
                    "Expected `weights` to have number of values equal to number of "
                    f"rotations, got {w.shape[0]} values and {n} rotations."
                )
            if np.any(w < 0):
                raise ValueError("`weights` must be non-negative.")
        if n == 0:
            raise ValueError("Mean of an empty rotation set is undefined.")
        return Rotation._from_flat(_rb.mean(self._flat(), np.ascontiguousarray(w)), True)

    # ---------------------------------------------------------------- container
    @property
    def single(self):
        """Whether this is a single rotation (not a stack)."""
        return self._single

    def __len__(self):
        if self._single:
            raise TypeError("Single rotation has no len().")
        return self._q.shape[1]

    def __bool__(self):
        return True

    def __getitem__(self, indexer):
        if self._single:
            raise TypeError("Single rotation is not subscriptable.")
        if isinstance(indexer, (int, np.integer)):
            i = int(indexer)
            n = self._q.shape[1]
            if i < -n or i >= n:
                raise IndexError(f"index {i} is out of bounds for axis 0 with size {n}")
            return Rotation._raw(np.ascontiguousarray(self._q[:, i : i + 1 if i != -1 else None]), True)
        return Rotation._raw(np.ascontiguousarray(self._q[:, indexer]), False)

    def __iter__(self):
        if self._single:
            raise TypeError("Single rotation is not iterable.")
        for i in range(self._q.shape[1]):
            yield self[i]

    def __reduce__(self):
        return (_restore, (self._q.copy(), self._single))

    def __copy__(self):
        return Rotation._raw(self._q.copy(), self._single)

    def __deepcopy__(self, memo):
        return self.__copy__()

    def __repr__(self):
        q = self.as_quat()
        return f"Rotation.from_quat({np.array2string(q, separator=', ')})"


def _restore(q, single):
    # A fresh array: an unpickled one may lie unaligned inside the message it came in (a
    # Rotation sent to Dask workers does), and the extension needs aligned float64.
    return Rotation._raw(np.array(q, dtype=np.float64, order="C"), single)


def _check_seq(seq):
    if not isinstance(seq, str) or not 1 <= len(seq) <= 3:
        raise ValueError(
            "Expected axis specification to be a non-empty string of upto 3 characters, "
            f"got {seq}"
        )
    if not (set(seq) <= set("xyz") or set(seq) <= set("XYZ")):
        raise ValueError(
            "Expected axes from `seq` to be from ['x', 'y', 'z'] or ['X', 'Y', 'Z'], "
            f"got {seq}"
        )
    if any(seq[i] == seq[i + 1] for i in range(len(seq) - 1)):
        raise ValueError(f"Expected consecutive axes to be different, got {seq}")
    return len(seq)


def _same_buffer(a, b):
    return (
        a.__array_interface__["data"][0] == b.__array_interface__["data"][0]
        and a.strides == b.strides
        and a.shape == b.shape
    )


_UNALIGNED_OUT = (
    "out is not aligned to its dtype (as arrays read from a byte buffer may be); "
    "pass an aligned array"
)


def _check_out(out, v2):
    if type(out) is not np.ndarray:
        raise TypeError("out must be a numpy.ndarray")
    if out.dtype != v2.dtype:
        raise ValueError(f"out has dtype {out.dtype}; expected {v2.dtype} (the points' dtype)")
    if out.shape != v2.shape and not (v2.shape == (1, 3) and out.shape == (3,)):
        raise ValueError(f"out has shape {out.shape}; expected {v2.shape}")
    if not out.flags.writeable:
        raise ValueError("out is read-only")
    if not (out.flags.c_contiguous or out.flags.f_contiguous):
        raise ValueError("out must be C- or Fortran-contiguous")
    if not out.flags.aligned:
        raise ValueError(_UNALIGNED_OUT)
    return out.reshape(v2.shape) if out.shape != v2.shape else out


class Slerp:
    """Spherical linear interpolation of rotations, as ``scipy.spatial.transform.Slerp``.

    >>> import numpy as np
    >>> from rotbatch import Rotation, Slerp
    >>> s = Slerp([0, 1], Rotation.from_euler("z", [0, 90], degrees=True))
    >>> float(s(0.5).magnitude() * 180 / np.pi)  # doctest: +ELLIPSIS
    45.0...
    """

    def __init__(self, times, rotations):
        if not isinstance(rotations, Rotation):
            raise TypeError("`rotations` must be a `Rotation` instance.")
        if rotations.single or len(rotations) == 1:
            raise ValueError("`rotations` must be a sequence of at least 2 rotations.")
        times = np.asarray(times, dtype=np.float64)
        if times.ndim != 1:
            raise ValueError(
                f"Expected times to be specified in a 1 dimensional array, got {times.ndim} "
                "dimensions."
            )
        if times.shape[0] != len(rotations):
            raise ValueError(
                "Expected number of rotations to be equal to number of timestamps given, "
                f"got {len(rotations)} rotations and {times.shape[0]} timestamps."
            )
        self.times = times
        self.timedelta = np.diff(times)
        if np.any(self.timedelta <= 0):
            raise ValueError("Times must be in strictly increasing order.")
        self.rotations = rotations[:-1]
        self.rotvecs = (self.rotations.inv() * rotations[1:]).as_rotvec()

    def __call__(self, times):
        compute_times = np.asarray(times, dtype=np.float64)
        if compute_times.ndim > 1:
            raise ValueError("`times` must be at most 1-dimensional.")
        single_time = compute_times.ndim == 0
        compute_times = np.atleast_1d(compute_times)
        ind = np.searchsorted(self.times, compute_times) - 1
        ind[compute_times == self.times[0]] = 0
        if np.any(np.logical_or(ind < 0, ind > len(self.rotations) - 1)):
            raise ValueError(
                f"Interpolation times must be within the range [{self.times[0]}, "
                f"{self.times[-1]}], both inclusive."
            )
        alpha = (compute_times - self.times[ind]) / self.timedelta[ind]
        result = self.rotations[ind] * Rotation.from_rotvec(self.rotvecs[ind] * alpha[:, None])
        if single_time:
            result = result[0]
        return result


from ._align import (  # noqa: E402
    Alignment,
    FrameAlignments,
    align_frames,
    align_frames_rmsd,
    align_points,
)
from ._files import read_points, transform_file, write_points  # noqa: E402
