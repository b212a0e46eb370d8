"""Input validation shared by every public entry point: joint vectors, joint batches, poses.

One place decides what the API accepts, so every function refuses bad input with the same
``ValueError``, naming the argument the caller passed and the shape they passed:

- :func:`real_array`: any array-like of real numbers as float64. Integers are converted
  explicitly; ``bool``, complex, object (ragged lists, ``None``), string and masked arrays
  (``numpy.ma``: the mask would be silently dropped) are refused.
- :func:`joint_batch` / :func:`joint_vector`: DH joint angles in radians, ``(6,)`` or
  ``(N, 6)``, finite.
- :func:`pose_batch` / :func:`pose`: 4x4 homogeneous poses ``T_E`` in the base frame
  ``T_1``, finite, last row ``(0, 0, 0, 1)``, rotation orthonormal with ``det = +1``. The
  rotation is then projected onto SO(3) in float64, so the solvers meet their residual
  bound against an exact rotation.

Tolerance of the pose test. A float64 pose must be orthonormal within :data:`ORTHO_TOL`
(``1e-9``). A float32 pose only carries float32 precision (``eps = 1.2e-7``): rounding a
rotation to float32 alone leaves ``|R^T R - I|`` near ``1e-7``, so float32 input is tested
against :data:`FLOAT32_TOL_ULPS` float32 ulps instead (about ``1.2e-5``) and then projected
in float64 like any other pose. The solutions are exact for the *projected* pose; against
the float32 numbers given they agree only to float32 accuracy (about ``1e-6`` relative), as
the input itself does. Half precision (float16, ``eps = 1e-3``) is refused: no useful pose
fits in it.

Dtype rule (the same for every entry point, API and CLI): real integers and floats are accepted
and converted to float64; ``bool``, complex (the imaginary part would be dropped), object,
string, structured and masked arrays are refused with a message naming the argument. Files of
poses (:func:`pose_file`, used by ``--file`` of every command and by
:func:`transpressor.motion.path_from_file`) keep the dtype they were saved with, so a float32
``.npy`` gets the float32 tolerance above and a float16 one is refused, exactly as the same
array passed to the API.

Leading names: the ``name`` argument of each function is the name the *caller* knows (a
parameter such as ``"Ts"``, or a CLI option such as ``"--matrix"``); every message starts
with it.
"""

from __future__ import annotations

import numpy as np

from ._jit import njit

ORTHO_TOL = 1e-9
"""Orthonormality tolerance ``|R^T R - I|_F`` (and of the last row) for float64 poses."""

FLOAT32_TOL_ULPS = 100
"""Tolerance for float32 poses in float32 ulps (``100 * 1.19e-7 = 1.2e-5``)."""


def real_array(x, name: str) -> np.ndarray:
    """``x`` as a float64 ndarray (a copy only when needed); refuses non-real input.

    Raises
    ------
    ValueError
        For masked arrays, bool, complex, object, string or other non-numeric dtypes, and
        for ragged nested sequences; the message starts with ``name``.
    """
    if np.ma.isMaskedArray(x):
        raise ValueError(f"{name} is a masked array (numpy.ma); pass plain values (e.g. x.filled(...)), the mask would be lost")
    try:
        arr = np.asarray(x)
    except (ValueError, TypeError) as exc:  # ragged nesting raises here in numpy >= 1.24
        raise ValueError(f"{name} is not a rectangular array of numbers ({exc})") from None
    kind = arr.dtype.kind
    if kind == "b":
        raise ValueError(f"{name} has dtype bool; pass numbers (angles in radians, lengths)")
    if kind == "c":
        raise ValueError(f"{name} has complex dtype {arr.dtype}; only real values are accepted")
    if kind == "O":
        raise ValueError(f"{name} is not an array of numbers (dtype object: ragged nesting or non-numeric entries)")
    if kind not in "iuf":
        raise ValueError(f"{name} has non-numeric dtype {arr.dtype}")
    return arr.astype(np.float64, copy=False)


def real_scalar(x, name: str) -> float:
    """One finite real number as a Python float, by the dtype rule of :func:`real_array`
    (``bool``, complex and strings refused)."""
    arr = real_array(x, name)
    if arr.ndim != 0 and arr.shape != (1,):
        raise ValueError(f"{name} must be one number, got shape {arr.shape}")
    v = float(arr.reshape(-1)[0])
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


def _finite(arr: np.ndarray, name: str) -> None:
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        where = "" if arr.ndim == 0 else f" (first at index {tuple(int(i) for i in bad)})"
        raise ValueError(f"{name} contains NaN or infinite values{where}")


def joint_batch(q, name: str = "q", allow_single: bool = True) -> tuple[np.ndarray, bool]:
    """Validate DH joint angles (radians): ``(6,)`` (if ``allow_single``) or ``(N, 6)``, finite.

    Returns
    -------
    qs : ``(N, 6)`` C-contiguous float64 (a copy if the input was not already one).
    single : whether the input was one ``(6,)`` vector (callers return ``out[0]`` then).
    """
    arr = real_array(q, name)
    single = arr.ndim == 1
    if (single and not allow_single) or arr.ndim not in (1, 2) or arr.shape[-1] != 6:
        want = "(6,) or (N, 6)" if allow_single else "(N, 6)"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    _finite(arr, name)
    return np.ascontiguousarray(arr.reshape(-1, 6)), single


def joint_vector(q, name: str = "q") -> np.ndarray:
    """Validate one joint vector: ``(6,)`` finite radians, returned as a float64 copy."""
    arr = real_array(q, name)
    if arr.shape != (6,):
        raise ValueError(f"{name} must have shape (6,), got {arr.shape}")
    _finite(arr, name)
    return arr.copy()


IDEMPOTENT_ERR = 1e-14  # |R^T R - I|_F at or below which a rotation is kept as given


@njit(cache=True)
def _check_and_project_pose(T, tol, G, H):
    """One pose ``T`` (4, 4): ``(code, err)`` as in :func:`_check_and_project`, R projected in place.

    ``G`` and ``H`` are (3, 3) scratch arrays (no allocation per pose).
    """
    for i in range(4):
        for j in range(4):
            if not np.isfinite(T[i, j]):
                return 1, 0.0
    if abs(T[3, 0]) > tol or abs(T[3, 1]) > tol or abs(T[3, 2]) > tol or abs(T[3, 3] - 1.0) > tol:
        return 2, 0.0
    e = 0.0
    for i in range(3):
        for j in range(3):
            d = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j] - (1.0 if i == j else 0.0)
            e += d * d
    err = np.sqrt(e)
    det = (
        T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
        - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
        + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0])
    )
    if err > tol or det < 0:
        return 3, err
    # Newton's polar iteration R <- (3 R - R R^T R) / 2 squares the orthonormality error
    # (three steps take 1.2e-5, float32 input, to float64 rounding). A rotation already
    # orthonormal to rounding is kept bit for bit, so validating a validated pose is the
    # identity (IKS at a fold move by ~sqrt(ulp) when the pose moves by one ulp).
    for _ in range(3 if err > IDEMPOTENT_ERR else 0):
        for i in range(3):
            for j in range(3):
                G[i, j] = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j]
        for i in range(3):
            for j in range(3):
                H[i, j] = T[i, 0] * G[0, j] + T[i, 1] * G[1, j] + T[i, 2] * G[2, j]
        for i in range(3):
            for j in range(3):
                T[i, j] = 1.5 * T[i, j] - 0.5 * H[i, j]
    T[3, 0] = 0.0
    T[3, 1] = 0.0
    T[3, 2] = 0.0
    T[3, 3] = 1.0
    return 0, err


@njit(cache=True)
def _check_and_project(Ts, tol):
    """Per pose: 0 ok, 1 non-finite, 2 last row, 3 not a rotation; projects R onto SO(3) in place.

    Scalar loops into two 3x3 scratch arrays: no allocation per pose, so validating a batch
    costs a small fraction of solving it (the fast path of maps and sweeps validates too).
    """
    n = Ts.shape[0]
    code = np.zeros(n, dtype=np.int64)
    err = np.zeros(n)
    G = np.empty((3, 3))  # R^T R
    H = np.empty((3, 3))  # R G
    for k in range(n):
        code[k], err[k] = _check_and_project_pose(Ts[k], tol, G, H)
    return code, err


@njit(cache=True)
def _copy_check_and_project(T, out, tol):
    """``T`` (4, 4) copied into ``out[0]`` and checked there: the code of :func:`_check_and_project`.

    One compiled call with a scalar result, for the single-pose fast path (:func:`pose_fast`).
    """
    for i in range(4):
        for j in range(4):
            out[0, i, j] = T[i, j]
    return _check_and_project_pose(out[0], tol, np.empty((3, 3)), np.empty((3, 3)))[0]


def pose_tolerance(dtype) -> float:
    """Orthonormality tolerance for poses given in ``dtype`` (see the module docstring)."""
    dtype = np.dtype(dtype)
    if dtype.kind != "f" or np.finfo(dtype).eps <= np.finfo(np.float64).eps:
        return ORTHO_TOL  # integers, float64, longdouble
    return max(ORTHO_TOL, FLOAT32_TOL_ULPS * float(np.finfo(dtype).eps))


def pose_batch(T, name: str = "T", allow_single: bool = True) -> tuple[np.ndarray, bool]:
    """Validate poses: ``(4, 4)`` (if ``allow_single``) or ``(N, 4, 4)``.

    Finite, last row ``(0, 0, 0, 1)`` and rotation part orthonormal with ``det = +1``
    within :func:`pose_tolerance` of the input's dtype.

    Returns
    -------
    Ts : ``(N, 4, 4)`` float64 copy with each rotation projected onto SO(3).
    single : whether the input was one ``(4, 4)`` pose.

    Raises
    ------
    ValueError
        Naming ``name`` (and the index ``name[k]`` of the first bad pose of a batch).
    """
    raw = real_array(T, name)
    src_dtype = np.asarray(T).dtype  # the precision the caller's numbers carry
    if src_dtype == np.float16:
        raise ValueError(f"{name} has dtype float16, too imprecise for a pose; pass float32 or float64")
    single = raw.ndim == 2
    if (single and not allow_single) or raw.ndim not in (2, 3) or raw.shape[-2:] != (4, 4):
        want = "(4, 4) or (N, 4, 4)" if allow_single else "(N, 4, 4)"
        raise ValueError(f"{name} must have shape {want}, got {raw.shape}")
    arr = np.array(raw.reshape(-1, 4, 4), dtype=np.float64, order="C", copy=True)
    code, err = _check_and_project(arr, pose_tolerance(src_dtype))
    bad = np.flatnonzero(code)
    if bad.size:
        k = int(bad[0])
        msg = {
            1: "contains NaN or infinite values",
            2: "is not homogeneous: its last row must be (0, 0, 0, 1)",
            3: f"has a rotation part that is not a rotation matrix (|R^T R - I| = {err[k]:.2e}, det must be +1)",
        }[int(code[k])]
        raise ValueError(f"{name} {msg}" if single else f"{name}[{k}] {msg}")
    return arr, single


_F64 = np.dtype(np.float64)


def pose_fast(T) -> np.ndarray | None:
    """:func:`pose_batch` of one pose in one compiled call, for the common input; else ``None``.

    For a plain C-contiguous float64 ``(4, 4)`` ndarray that passes every check of
    :func:`pose_batch` (same tolerance :data:`ORTHO_TOL`, same kernel), returns the same
    ``(1, 4, 4)`` projected copy. Any other input (another dtype, layout, subclass such as a
    masked array, a list) and any pose that fails a check return ``None``: the caller then
    runs :func:`pose_batch`, which converts the input or raises its ``ValueError``. So the
    fast path accepts exactly what :func:`pose_batch` accepts, with fewer Python steps.
    """
    if type(T) is not np.ndarray or T.dtype != _F64 or T.shape != (4, 4) or not T.flags.c_contiguous:
        return None
    out = np.empty((1, 4, 4))
    return out if _copy_check_and_project(T, out, ORTHO_TOL) == 0 else None


def pose(T, name: str = "T") -> np.ndarray:
    """Validate one ``(4, 4)`` pose (see :func:`pose_batch`); returns the projected float64 copy."""
    arr = real_array(T, name)
    if arr.shape != (4, 4):
        raise ValueError(f"{name} must have shape (4, 4), got {arr.shape}")
    return pose_batch(T, name)[0][0]


def index_pair(pair, n: int, name: str = "path") -> tuple[int, int]:
    """Two different indices into ``n`` items (solutions), as Python ints.

    Accepts integer-valued numbers (``numpy`` integers included); refuses bool, floats with a
    fractional part, equal indices and indices outside ``[0, n - 1]``.
    """
    try:
        items = list(pair)
    except TypeError:
        raise ValueError(f"{name} must be a pair (I, J) of solution indices, got {pair!r}") from None
    if len(items) != 2:
        raise ValueError(f"{name} must be a pair (I, J) of solution indices, got {len(items)} value(s)")
    out = []
    for v in items:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"{name} must hold two integers, got {pair!r}")
        out.append(int(v))
    i, j = out
    if i == j:
        raise ValueError(f"{name} must name two different solutions, got {i} twice")
    if n < 2:
        raise ValueError(f"{name} ({i}, {j}) needs two solutions, the pose has {n}")
    if not (0 <= i < n and 0 <= j < n):
        raise ValueError(f"{name} ({i}, {j}) is out of range: solution indices are 0..{n - 1}")
    return i, j


def pose_file(path, name: str = "--file") -> np.ndarray:
    """The poses stored in ``path``, not yet validated as poses, in the dtype they were saved with.

    ``.npy`` (``(N, 4, 4)``, ``(4, 4)``, ``(N, 16)`` or ``(16,)``, no pickles) or text (16 numbers
    per line, the pose row by row; ``#`` comments). Returns ``(N, 4, 4)``; pass it to
    :func:`pose_batch`, which applies the tolerance of that dtype (a float32 file is treated
    exactly like the same float32 array given to the API).

    Raises
    ------
    ValueError
        Naming ``name`` and the file: unreadable, not numbers (bool, complex, object, strings,
        records: by the dtype rule of :func:`real_array`), empty, or of another shape.
    """
    import warnings
    from pathlib import Path

    path = Path(path)
    where = f"{name} {path}"
    is_npy = path.suffix.lower() == ".npy"
    if is_npy and path.is_file():
        with open(path, "rb") as fh:
            magic = fh.read(6)
        if magic != b"\x93NUMPY":  # np.load would try it as a pickle and say so
            raise ValueError(f"{where}: cannot read it as a .npy file (no NumPy header: not written by numpy.save)")
    try:
        if is_npy:
            arr = np.load(path, allow_pickle=False)
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # loadtxt warns on an empty file: an error below instead
                arr = np.loadtxt(path, ndmin=2, comments="#")
    except (ValueError, OSError, EOFError, UnicodeDecodeError) as exc:
        kind = ".npy file" if is_npy else "text file of 16 numbers per line"
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else " ".join(str(exc).split())
        raise ValueError(f"{where}: cannot read it as a {kind} ({reason or type(exc).__name__})") from None
    if not isinstance(arr, np.ndarray):  # an .npz archive
        raise ValueError(f"{where}: is an .npz archive, not an .npy array")
    try:
        real_array(arr, where)
    except ValueError as exc:
        raise ValueError(f"{exc} (the file must hold real numbers)") from None
    if arr.size == 0:
        raise ValueError(f"{where}: holds no poses")
    if arr.shape in ((4, 4), (16,)):
        arr = arr.reshape(1, 4, 4)
    elif arr.ndim == 2 and arr.shape[1] == 16:
        arr = arr.reshape(-1, 4, 4)
    elif not (arr.ndim == 3 and arr.shape[1:] == (4, 4)):
        want = "shape (N, 4, 4), (4, 4), (N, 16) or (16,)" if is_npy else "16 numbers per line (a 4x4 pose row by row)"
        got = f"shape {arr.shape}" if is_npy else f"{arr.shape[-1]} per line"
        raise ValueError(f"{where}: expected {want}, got {got}")
    return arr


def bounded_number(x, name: str, bound: float, unit: str = "") -> float:
    """One real number, finite and within ``[-bound, bound]``, as a Python ``float``.

    The scalar counterpart of :func:`real_array` (same dtype rules: bool, complex and strings
    are refused) for inputs that reach arithmetic unchecked, such as a web form's fields: a
    huge finite value overflows later into NaN. ``unit`` is appended to the range in the
    message (``" m"``, ``" rad"``).
    """
    arr = real_array(x, name)
    if arr.ndim != 0:
        raise ValueError(f"{name} must be one number, got shape {arr.shape}")
    v = float(arr)
    if not (np.isfinite(v) and abs(v) <= bound):
        raise ValueError(f"{name} must be finite and within [{-bound:g}, {bound:g}]{unit}, got {v:g}")
    return v
