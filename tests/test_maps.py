"""Table look-ups against scipy's RegularGridInterpolator and hand-worked values."""
import numpy as np
import pytest
from numba import njit
from scipy.interpolate import RegularGridInterpolator

from hdhils.errors import HdhilsError
from hdhils.maps import CLAMP, ERROR, EXTRAPOLATE, Table, common_axis, interp1, interp2, interp3, on_axis
from hdhils.params import reference

# Both implementations evaluate the same multilinear formula in float64; they differ only in
# the order of operations, so agreement to 1e-12 relative to the table's magnitude is expected.
RTOL = 1e-12


def _random_table(rng, ndim):
    axes = tuple(np.cumsum(rng.uniform(0.1, 2.0, size=rng.integers(2, 7))) - 3.0 for _ in range(ndim))
    values = rng.normal(size=tuple(a.size for a in axes)) * 100
    return axes, values


def _queries(rng, axes, n=400):
    # half inside, half up to 50 % of the span beyond either end
    cols = []
    for a in axes:
        span = a[-1] - a[0]
        cols.append(rng.uniform(a[0] - 0.5 * span, a[-1] + 0.5 * span, size=n))
    return cols


@pytest.mark.parametrize("ndim", [1, 2, 3])
@pytest.mark.parametrize("seed", range(5))
def test_matches_scipy_inside_and_outside(ndim, seed):
    rng = np.random.default_rng(seed)
    axes, values = _random_table(rng, ndim)
    qs = _queries(rng, axes)
    pts = np.column_stack(qs)
    scale = np.abs(values).max()

    extrap = Table("t", axes, values, policy="extrapolate").lookup(*qs)
    ref = RegularGridInterpolator(axes, values, method="linear", bounds_error=False, fill_value=None)(pts)
    np.testing.assert_allclose(extrap.values, ref, rtol=0, atol=RTOL * scale * 10)

    clamped = Table("t", axes, values, policy="clamp").lookup(*qs)
    clipped = np.column_stack([np.clip(q, a[0], a[-1]) for q, a in zip(qs, axes)])
    ref = RegularGridInterpolator(axes, values, method="linear")(clipped)
    np.testing.assert_allclose(clamped.values, ref, rtol=0, atol=RTOL * scale)

    outside = np.zeros(len(pts), dtype=bool)
    for q, a in zip(qs, axes):
        outside |= (q < a[0]) | (q > a[-1])
    assert clamped.n_outside == extrap.n_outside == int(outside.sum()) > 0


def test_grid_and_mid_grid_points_of_the_reference_torque_map():
    ps = reference("parallel")
    t = Table.from_parameters(ps, "eg_tq_map")
    assert t(1400.0, 50.0) == 208.0  # grid point: row 1400 r/min, column 50 %
    # mid-grid by hand: rows 800 and 1400 r/min, columns 50 and 60 %
    # at 800: 192, 246; at 1400: 208, 266 -> at 55 %: 219 and 237 -> at 1100 r/min: 228
    assert t(1100.0, 55.0) == pytest.approx(228.0, abs=1e-12)
    m = Table.from_parameters(ps, "motor_tq_drive")
    # 1500 r/min between rows 1000 (27, 39 at 20/30 %) and 2000 (26, 39): at 25 %: 33 and 32.5
    assert m(1500.0, 25.0, 290.0) == pytest.approx(32.75, abs=1e-12)


def test_clamp_returns_end_values_and_counts_outside_points():
    ps = reference("parallel")
    fuel = Table.from_parameters(ps, "fuel_consumption")
    res = fuel.lookup([3500.0, 2600.0, 2600.0], [300.0, 300.0, 700.0])
    assert res.values.tolist() == [30.0, 22.0, 37.0]  # 3500 -> 3200 row; 700 Nm -> 500 Nm column
    assert res.n_outside == 2
    assert np.all(fuel.lookup(np.full(5, 9000.0), np.full(5, 450.0)).values == 45.0)  # not zero


def test_error_policy_names_table_axis_and_value():
    ps = reference("parallel")
    t = Table.from_parameters(ps, "eg_max_trq", policy="error")
    assert t(800.0) == 540.0
    with pytest.raises(HdhilsError, match=r"table eg_max_trq: query 4000 on eg_rev is outside \[0, 3400\]"):
        t(4000.0)


def test_nan_query_is_an_error_not_a_silent_nan():
    t = Table("t", (np.array([0.0, 1.0]),), np.array([0.0, 1.0]))
    with pytest.raises(HdhilsError, match="NaN"):
        t(np.nan)
    with pytest.raises(ValueError, match="NaN"):
        interp1(np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.nan, CLAMP)


def test_single_point_axis_is_constant_along_it():
    t = Table("t", (np.array([0.0, 1.0]), np.array([300.0])), np.array([[1.0], [3.0]]))
    assert t(0.5, 300.0) == 2.0
    res = t.lookup(0.5, 310.0)
    assert res.values == 2.0 and res.n_outside == 1


@pytest.mark.parametrize("axes, values, words", [
    ((np.array([0.0, 0.0, 1.0]),), np.zeros(3), "strictly increasing"),
    ((np.array([0.0, 1.0]),), np.zeros(3), "values have shape (3,), axes need (2,)"),
    ((np.array([0.0, np.nan]),), np.zeros(2), "must be finite"),
    ((np.array([0.0, 1.0]),), np.array([0.0, np.inf]), "values must be finite"),
])
def test_tables_validate_at_construction(axes, values, words):
    with pytest.raises(HdhilsError) as e:
        Table("t", axes, values)
    assert words in str(e.value)


def test_unknown_policy_is_refused():
    with pytest.raises(HdhilsError, match="policy must be one of clamp, extrapolate, error"):
        Table("t", (np.array([0.0, 1.0]),), np.zeros(2), policy="zero")


@njit(cache=True)
def _kernel_like(x, y, z, v3, v2, v1, n, counts):
    """Jitted code calling the look-ups directly and counting outside points per map."""
    total = 0.0
    for k in range(n):
        q = -1.0 + 3.0 * k / n
        a, o3 = interp3(x, y, z, v3, q, q, q, CLAMP)
        b, o2 = interp2(x, y, v2, q, q, EXTRAPOLATE)
        c, o1 = interp1(x, v1, q, CLAMP)
        counts[0] += o3
        counts[1] += o2
        counts[2] += o1
        total += a + b + c
    return total


def test_lookups_are_callable_from_jitted_code():
    x = y = z = np.array([0.0, 1.0])
    v3 = np.zeros((2, 2, 2)) + 1.0
    v2 = np.array([[0.0, 1.0], [1.0, 2.0]])  # v = x + y
    v1 = np.array([0.0, 1.0])
    counts = np.zeros(3, dtype=np.int64)
    n = 300
    total = _kernel_like(x, y, z, v3, v2, v1, n, counts)
    qs = -1.0 + 3.0 * np.arange(n) / n
    expected = n * 1.0 + np.sum(2 * qs) + np.sum(np.clip(qs, 0, 1))
    assert total == pytest.approx(expected, rel=1e-12)
    assert counts.tolist() == [int(np.sum((qs < 0) | (qs > 1)))] * 3


def test_error_policy_inside_jitted_code_raises():
    with pytest.raises(ValueError, match="outside the axis"):
        interp1(np.array([0.0, 1.0]), np.array([0.0, 1.0]), 2.0, ERROR)


@pytest.mark.parametrize("dim", [0, 1])
@pytest.mark.parametrize("seed", range(5))
def test_a_table_on_a_common_axis_is_the_same_function(dim, seed):
    """on_axis adds points where the table is linear and clamped values beyond its ends: the
    look-ups agree with the original table's at any query, inside and outside (to rounding)."""
    rng = np.random.default_rng(seed)
    axes, values = _random_table(rng, 2)
    other = np.cumsum(rng.uniform(0.1, 2.0, size=5)) - 4.0
    merged = common_axis(axes[dim], other)
    assert np.all(np.isin(axes[dim], merged)) and np.all(np.isin(other, merged)) and np.all(np.diff(merged) > 0)
    new_axes = tuple(merged if k == dim else a for k, a in enumerate(axes))
    qs = _queries(rng, axes)
    np.testing.assert_allclose(Table("t", new_axes, on_axis(values, axes[dim], merged, dim)).lookup(*qs).values,
                               Table("t", axes, values).lookup(*qs).values, rtol=0, atol=RTOL * np.abs(values).max() * 10)


def test_a_flat_last_axis_is_dropped_with_the_same_look_ups():
    """without_flat_axis: tables that do not vary along their last axis keep its first point only,
    and bilinear reads give the same numbers to the bit (2-D along2 and 1-point brackets); a table
    that varies keeps the axis."""
    from hdhils.maps import along2, bracket, without_flat_axis

    rng = np.random.default_rng(7)
    x, volt = np.array([0.0, 1000.0, 2500.0, 4000.0]), np.array([210.0, 290.0, 350.0])
    flat = np.repeat(rng.normal(size=(4, 1)) * 100, 3, axis=1)
    axis, (reduced,) = without_flat_axis(volt, flat)
    assert axis.tolist() == [210.0] and reduced.shape == (4, 1)
    read = njit(lambda v, ax, ay, q, r: along2(v, bracket(ax, q, CLAMP), bracket(ay, r, CLAMP)))
    for q, r in zip(rng.uniform(-500, 4500, 200), rng.uniform(150, 400, 200)):
        assert read(reduced, x, axis, q, r) == read(flat, x, volt, q, r)
    varying = flat + np.array([0.0, 1.0, 2.0])
    axis, (kept, same) = without_flat_axis(volt, varying, flat)
    assert axis.tolist() == volt.tolist() and kept is varying and same is flat
    # mid-grid by hand: half-way between 210 and 290 V is the mean of the two columns
    assert read(varying, x, volt, 1000.0, 250.0) == pytest.approx(flat[1, 0] + 0.5)
