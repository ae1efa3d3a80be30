"""Table look-ups for the plant kernel: 1-D, 2-D and 3-D linear interpolation.

The models of Ch.1 §6 read every characteristic from tables (torque maps vs speed and command,
motor maps vs speed, command and voltage, storage maps vs SOC). The functions here are compiled
with numba (``cache=True``) so that kernel code calls them directly; :class:`Table` wraps them
for use from Python, with validation at construction.

Out-of-range policy, stated per table and per call:

``CLAMP`` (default)
    a query outside an axis is moved to the nearest end of that axis. This is the default for
    limit curves (maximum torque, torque limit) and for the reference model's maps because the
    tables are measured over the operating range the procedure prescribes (Ch.2 §3-5-1,
    §3-6-1, §3-7-1, §4-4-1, with values at 0 r/min allowed by Ch.1 §10-1/§10-2); beyond it the
    nearest measured value is the only one the measurement supports, whereas extrapolating a
    falling full-load curve or a fuel map can give negative torque or negative fuel.
``EXTRAPOLATE``
    linear extrapolation from the two end points of the axis.
``ERROR``
    a query outside the axes is an error.

Whatever the policy, a look-up outside the axes is reported (``outside``), so that the number
of operating points that fell outside each map can be counted for a run's report; a fuel map
never returns a fill value such as zero outside its grid.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from hdhils.kernel import inlined

from hdhils.errors import HdhilsError

CLAMP, EXTRAPOLATE, ERROR = 0, 1, 2
POLICIES = {"clamp": CLAMP, "extrapolate": EXTRAPOLATE, "error": ERROR}

# The scalar look-ups are inlined into their callers by LLVM (hdhils.kernel.inlined): a call costs
# ~25 ns here against ~5 ns for the look-up itself (benchmarks/lookups.py), which the 0.5 ms kernel
# cannot afford.


@inlined
def bracket(axis, q, policy):
    """Interval of ``q`` on a strictly increasing ``axis``: (i0, i1, weight of i1, outside).

    A hand-written bisection: the axes are short (≤ ~20 points) and this is the kernel's
    innermost operation, called several times per 0.5 ms step.
    """
    if q != q:
        raise ValueError("table look-up with a NaN query")
    n = axis.shape[0]
    outside = q < axis[0] or q > axis[n - 1]
    if outside and policy == ERROR:
        raise ValueError("table look-up outside the axis (policy 'error')")
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if q >= axis[mid]:
            lo = mid
        else:
            hi = mid
    if hi == lo:  # a one-point axis: constant along it
        return lo, hi, 0.0, outside
    t = (q - axis[lo]) / (axis[hi] - axis[lo])
    if policy == CLAMP:
        t = min(max(t, 0.0), 1.0)
    return lo, hi, t, outside


@inlined
def along(v, b):
    """v on the interval ``b`` of :func:`bracket` (a 1-D table)."""
    i0, i1, t, _ = b
    return v[i0] + t * (v[i1] - v[i0])


@inlined
def along2(v, bx, by):
    """Bilinear ``v[i, j]`` on the intervals ``bx``, ``by`` of :func:`bracket`."""
    i0, i1, t, _ = bx
    j0, j1, u, _ = by
    if j0 == j1:  # a one-point second axis (:func:`without_flat_axis`): linear along the first
        return v[i0, j0] + t * (v[i1, j0] - v[i0, j0])
    a = v[i0, j0] + u * (v[i0, j1] - v[i0, j0])
    b = v[i1, j0] + u * (v[i1, j1] - v[i1, j0])
    return a + t * (b - a)


@inlined
def column(v, bx, j):
    """``v[:, j]`` of a 2-D table on the interval ``bx`` of its first axis."""
    i0, i1, t, _ = bx
    return v[i0, j] + t * (v[i1, j] - v[i0, j])


@inlined
def inverse_along(v, bx, axis, target):
    """The point of ``axis`` (the second axis of the 2-D table ``v``) at which ``v`` on the interval
    ``bx`` of its first axis first reaches ``target``, for a table that rises along ``axis``;
    a target beyond its range gives the end of the axis. Exact: on a fixed interval the bilinear
    table is piecewise linear along ``axis``."""
    n = axis.shape[0]
    prev = column(v, bx, 0)
    if target <= prev:
        return axis[0]
    for j in range(1, n):
        cur = column(v, bx, j)
        if cur >= target:
            w = (target - prev) / (cur - prev) if cur > prev else 1.0
            return axis[j - 1] + w * (axis[j] - axis[j - 1])
        prev = cur
    return axis[n - 1]


@inlined
def interp1(x, v, qx, policy):
    """v(qx) on axis x; returns (value, outside)."""
    b = bracket(x, qx, policy)
    return along(v, b), b[3]


@inlined
def interp2(x, y, v, qx, qy, policy):
    """Bilinear v(qx, qy), ``v[i, j]`` at ``(x[i], y[j])``; returns (value, outside)."""
    bx, by = bracket(x, qx, policy), bracket(y, qy, policy)
    return along2(v, bx, by), bx[3] or by[3]


@inlined
def interp3(x, y, z, v, qx, qy, qz, policy):
    """Trilinear v(qx, qy, qz), ``v[i, j, k]`` at ``(x[i], y[j], z[k])``; returns (value, outside)."""
    i0, i1, t, ox = bracket(x, qx, policy)
    j0, j1, u, oy = bracket(y, qy, policy)
    k0, k1, w, oz = bracket(z, qz, policy)
    c00 = v[i0, j0, k0] + w * (v[i0, j0, k1] - v[i0, j0, k0])
    c01 = v[i0, j1, k0] + w * (v[i0, j1, k1] - v[i0, j1, k0])
    c10 = v[i1, j0, k0] + w * (v[i1, j0, k1] - v[i1, j0, k0])
    c11 = v[i1, j1, k0] + w * (v[i1, j1, k1] - v[i1, j1, k0])
    a = c00 + u * (c01 - c00)
    b = c10 + u * (c11 - c10)
    return a + t * (b - a), ox or oy or oz


def common_axis(*axes) -> np.ndarray:
    """The union of the points of several axes (for :func:`on_axis`)."""
    return np.unique(np.concatenate([np.asarray(a, dtype=np.float64) for a in axes]))


def without_flat_axis(axis, *tables):
    """``axis`` and the ``tables`` tabulated along it as their last dimension, reduced to its first
    point when no table varies along it, else unchanged. The look-ups give the same numbers (a
    value interpolated between equal ones is that value) with one interval fewer to find per
    read: the reference sets' motor and generator maps do not depend on the voltage."""
    axis = np.ascontiguousarray(axis, dtype=np.float64)
    if all(np.all(t == t[..., :1]) for t in tables):
        return axis[:1].copy(), tuple(np.ascontiguousarray(t[..., :1]) for t in tables)
    return axis, tables


def on_axis(values, axis, new_axis, dim: int = 0) -> np.ndarray:
    """``values`` tabulated along ``dim`` on ``axis``, re-tabulated on ``new_axis``, a superset of
    its points (:func:`common_axis`), clamped beyond ``axis``.

    The piecewise-(bi/tri)linear function of the table is unchanged (a point added where the
    function is linear, and clamped values beyond the ends), so that tables on different axes of
    the same quantity (the engine's speed) can share one :func:`bracket` per step: the kernel's
    look-ups cost mostly their bisections.
    """
    values = np.asarray(values, dtype=np.float64)
    moved = np.moveaxis(values, dim, -1)
    out = np.apply_along_axis(lambda line: np.interp(new_axis, axis, line), -1, moved)
    return np.ascontiguousarray(np.moveaxis(out, -1, dim))


@njit(cache=True)
def _many1(x, v, qx, policy, out):
    n_out = 0
    for k in range(qx.shape[0]):
        out[k], o = interp1(x, v, qx[k], policy)
        n_out += o
    return n_out


@njit(cache=True)
def _many2(x, y, v, qx, qy, policy, out):
    n_out = 0
    for k in range(qx.shape[0]):
        out[k], o = interp2(x, y, v, qx[k], qy[k], policy)
        n_out += o
    return n_out


@njit(cache=True)
def _many3(x, y, z, v, qx, qy, qz, policy, out):
    n_out = 0
    for k in range(qx.shape[0]):
        out[k], o = interp3(x, y, z, v, qx[k], qy[k], qz[k], policy)
        n_out += o
    return n_out


@dataclass(frozen=True)
class Lookup:
    """Values at the query points and how many points fell outside the table's axes."""

    values: np.ndarray
    n_outside: int


@dataclass(frozen=True)
class Table:
    """A 1-D, 2-D or 3-D table with its axes and its out-of-range policy.

    ``Table("eg_max_trq", (eg_rev,), eg_max_trq)(1200.0)``; ``.lookup(...)`` also counts the
    points outside the axes. ``axis_names`` are used in messages only.
    """

    name: str
    axes: tuple[np.ndarray, ...]
    values: np.ndarray
    policy: str = "clamp"
    axis_names: tuple[str, ...] = field(default=())

    def __post_init__(self):
        axes = tuple(np.ascontiguousarray(a, dtype=float).reshape(-1) for a in self.axes)
        values = np.ascontiguousarray(self.values, dtype=float)
        names = self.axis_names or tuple(f"axis {k + 1}" for k in range(len(axes)))
        if not 1 <= len(axes) <= 3:
            raise HdhilsError(f"table {self.name}: 1 to 3 axes are supported, found {len(axes)}")
        if self.policy not in POLICIES:
            raise HdhilsError(f"table {self.name}: policy must be one of {', '.join(POLICIES)}, "
                              f"found {self.policy!r}")
        for name, a in zip(names, axes):
            if a.size == 0 or not np.all(np.isfinite(a)) or np.any(np.diff(a) <= 0):
                raise HdhilsError(f"table {self.name}: {name} must be finite, non-empty and strictly "
                                  f"increasing, found {a.tolist()}")
        want = tuple(a.size for a in axes)
        if values.shape != want:
            raise HdhilsError(f"table {self.name}: values have shape {values.shape}, axes need {want}")
        if not np.all(np.isfinite(values)):
            raise HdhilsError(f"table {self.name}: values must be finite")
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "axis_names", names)

    @classmethod
    def from_parameters(cls, ps, name: str, policy: str = "clamp") -> "Table":
        """The table ``name`` of a parameter set, over the axes its schema names."""
        spec = ps.spec(name)
        return cls(name, tuple(ps[a] for a in spec.axes), ps[name], policy, spec.axes)

    def lookup(self, *queries) -> Lookup:
        if len(queries) != len(self.axes):
            raise HdhilsError(f"table {self.name}: needs {len(self.axes)} query values, found {len(queries)}")
        qs = np.broadcast_arrays(*(np.asarray(q, dtype=float) for q in queries))
        shape = qs[0].shape
        flat = [np.ascontiguousarray(q).reshape(-1) for q in qs]
        for name, axis, q in zip(self.axis_names, self.axes, flat):
            if np.any(np.isnan(q)):
                raise HdhilsError(f"table {self.name}: a query on {name} is NaN")
            if self.policy == "error":
                bad = (q < axis[0]) | (q > axis[-1])
                if np.any(bad):
                    raise HdhilsError(f"table {self.name}: query {q[bad][0]:g} on {name} is outside "
                                      f"[{axis[0]:g}, {axis[-1]:g}] (policy 'error')")
        out = np.empty(flat[0].shape)
        policy = POLICIES[self.policy]
        if len(self.axes) == 1:
            n = _many1(self.axes[0], self.values, flat[0], policy, out)
        elif len(self.axes) == 2:
            n = _many2(*self.axes, self.values, *flat, policy, out)
        else:
            n = _many3(*self.axes, self.values, *flat, policy, out)
        return Lookup(out.reshape(shape), int(n))

    def __call__(self, *queries):
        result = self.lookup(*queries).values
        return float(result) if result.ndim == 0 else result
