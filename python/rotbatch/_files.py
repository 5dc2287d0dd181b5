"""Point-cloud files from Python: the library's streaming transform."""

from __future__ import annotations

import os
import warnings

import numpy as np

from . import _rotbatch as _rb


def transform_file(input, output, rotation, translate=(0.0, 0.0, 0.0), center="origin",
                   threads=None, *, force=False):
    """Reads ``input``, moves every point by p′ = R·(p − c) + c + t and writes ``output``
    (formats by extension: .ply, .xyz/.txt, .csv, .las, .laz), streaming in bounded memory,
    all or nothing, as ``rotbatch rotate`` does. Normals are rotated.

    ``rotation``: a single ``rotbatch.Rotation`` (or scipy Rotation: its quaternion is
    used). ``center``: ``"origin"``, ``"centroid"`` (a first pass over the file) or a point.
    ``translate``: added after rotating. ``threads``: worker threads (default: all cores).
    ``force``: replace an existing ``output``. Returns the number of points written; what
    the output format could not hold is reported as a UserWarning.

    Raises OSError for files that cannot be read or written (an existing ``output``
    without ``force``, ``output`` equal to ``input``) and ValueError for malformed content
    or arguments, with the library's message (file, line or byte).
    """
    from . import Rotation

    if isinstance(rotation, Rotation):
        if not rotation.single:
            raise ValueError("transform_file takes a single rotation, not a stack")
        q = rotation._flat()
    elif hasattr(rotation, "as_quat"):
        q = Rotation.from_quat(np.asarray(rotation.as_quat(), dtype=np.float64).reshape(4))._flat()
    else:
        raise TypeError("rotation must be a Rotation")
    t = np.asarray(translate, dtype=np.float64)
    if t.shape != (3,):
        raise ValueError(f"translate must have shape (3,), got {t.shape}")
    if isinstance(center, str):
        if center == "origin":
            c = (0.0, 0.0, 0.0)
        elif center == "centroid":
            c = None
        else:
            raise ValueError(f"center must be 'origin', 'centroid' or a point, got {center!r}")
    else:
        ca = np.asarray(center, dtype=np.float64)
        if ca.shape != (3,):
            raise ValueError(f"center must have shape (3,), got {ca.shape}")
        c = tuple(float(x) for x in ca)
    if threads is not None and (int(threads) != threads or threads < 1):
        raise ValueError(f"threads must be a positive integer, got {threads!r}")
    n, warns = _rb.transform_file(
        os.fspath(input), os.fspath(output), q, tuple(float(x) for x in t), c,
        None if threads is None else int(threads), bool(force),
    )
    for w in warns:
        warnings.warn(w, UserWarning, stacklevel=2)
    return n


_DTYPES = {
    "char": np.int8,
    "uchar": np.uint8,
    "short": np.int16,
    "ushort": np.uint16,
    "int": np.int32,
    "uint": np.uint32,
    "float": np.float32,
    "double": np.float64,
}
_NAMES = {np.dtype(v): k for k, v in _DTYPES.items()}


def read_points(path):
    r"""The whole cloud in ``path`` (.ply, .xyz/.txt, .csv, .las, .laz) as a dict of numpy
    arrays: ``"x"``, ``"y"``, ``"z"`` (float64) and every other column under its name, in
    the dtype the file stores it in (PLY ``uchar`` → uint8, LAS ``intensity`` → uint16, …;
    extra columns of XYZ/CSV files as float64 when every value is a number, else
    as str arrays). The dict keeps file order and can be
    handed back to ``write_points``.

    >>> import rotbatch, tempfile, os
    >>> d = tempfile.mkdtemp(); p = os.path.join(d, "a.csv")
    >>> _ = open(p, "w").write("x,y,z,intensity\n1,2,3,7\n")
    >>> pts = rotbatch.read_points(p)
    >>> list(pts), pts["intensity"].tolist()
    (['x', 'y', 'z', 'intensity'], [7.0])

    Raises OSError when the file cannot be read, ValueError for malformed content (the
    message names the file and the line or byte).
    """
    x, y, z, coord, cols = _rb.read_points(os.fspath(path))
    out = {"x": x, "y": y, "z": z}
    for name, ty, values in cols:
        if ty == "text":
            # XYZ/CSV carry extra columns as text; numeric ones come back as numbers.
            try:
                out[name] = np.array(values, dtype=np.float64)
            except ValueError:
                out[name] = np.array(values, dtype=str)
        else:
            out[name] = values.astype(_DTYPES[ty]) if ty not in ("double",) else values
    return out


def write_points(path, x, y=None, z=None, attributes=None, *, force=False, coord_dtype=None):
    """Writes points to ``path`` (format by extension), all or nothing.

    ``write_points(path, x, y, z, attributes)`` with 1-D arrays of equal length and a dict
    of further columns, or ``write_points(path, cloud)`` with a dict as ``read_points``
    returns. Each column is stored in its numpy dtype where the format allows (int8 …
    uint32, float32, float64; str arrays as text columns in XYZ/CSV); ``coord_dtype``
    (float32 or float64, default float64) is the positions' type. ``force`` replaces an
    existing file. Returns the number of points; what the format cannot hold is reported
    as a UserWarning.

    Raises OSError for an existing ``path`` without ``force`` or a write failure, ValueError
    for columns of different lengths, non-finite coordinates or unsupported dtypes.
    """
    if isinstance(x, dict):
        if y is not None or z is not None or attributes is not None:
            raise TypeError("write_points(path, cloud) takes no other columns")
        cloud = dict(x)
        try:
            x, y, z = cloud.pop("x"), cloud.pop("y"), cloud.pop("z")
        except KeyError as e:
            raise ValueError(f"the cloud has no {e.args[0]!r} column") from None
        attributes = cloud
    if y is None or z is None:
        raise TypeError("write_points needs x, y and z")
    xs = [np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(-1)) for a in (x, y, z)]
    cd = np.dtype(np.float64 if coord_dtype is None else coord_dtype)
    if cd not in (np.dtype(np.float32), np.dtype(np.float64)):
        raise ValueError(f"coord_dtype must be float32 or float64, got {cd}")
    cols = []
    for name, values in (attributes or {}).items():
        a = np.asarray(values)
        if a.ndim != 1:
            raise ValueError(f"column {name!r} must be 1-dimensional, got shape {a.shape}")
        if a.dtype.kind in "USO":
            cols.append((str(name), "text", [str(v) for v in a]))
            continue
        dt = a.dtype
        if dt == np.bool_:
            dt = np.dtype(np.uint8)
        elif dt.kind in "iu" and dt.itemsize == 8:
            small = np.dtype(np.int32 if dt.kind == "i" else np.uint32)
            if a.size and (a.min() < np.iinfo(small).min or a.max() > np.iinfo(small).max):
                raise ValueError(f"column {name!r}: values do not fit in {small}")
            dt = small
        elif dt == np.float16:
            dt = np.dtype(np.float32)
        if dt not in _NAMES:
            raise ValueError(f"column {name!r}: dtype {a.dtype} cannot be stored in a file")
        cols.append((str(name), _NAMES[dt], np.ascontiguousarray(a, dtype=np.float64)))
    warns = _rb.write_points(os.fspath(path), *xs, _NAMES[cd], cols, bool(force))
    for w in warns:
        warnings.warn(w, UserWarning, stacklevel=2)
    return len(xs[0])
