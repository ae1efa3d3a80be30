"""The Hermite interpolation program (Ch.1 §2; Ch.2 §3-5-2 (4))."""
import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from hdhils.hermite import HermiteError, hermite_table, read_points
from hdhils.errors import HdhilsError


def _engine_like_points(rng):
    """10 speeds x 8 command values, speeds jittered per line as on a real test bed."""
    cmds = np.array([0, 10, 25, 40, 55, 70, 85, 100.0])
    xs, ys, zs = [], [], []
    for c in cmds:
        n = np.sort(np.linspace(600, 3200, 10) + rng.uniform(-20, 20, size=10))
        xs.append(n)
        ys.append(np.full(10, c))
        zs.append(5 * c * np.sin(n / 1500) - 0.02 * n)
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(zs), cmds


def test_two_passes_match_scipy_pchip_line_by_line():
    rng = np.random.default_rng(7)
    x, y, z, cmds = _engine_like_points(rng)
    order = rng.permutation(x.size)  # input order must not matter
    xg = np.linspace(650, 3150, 12)
    yg = np.linspace(0, 100, 11)
    table = hermite_table(x[order], y[order], z[order], xg, yg)
    along_x = np.array([PchipInterpolator(x[y == c], z[y == c])(xg) for c in cmds])
    expected = np.array([PchipInterpolator(cmds, along_x[:, i])(yg) for i in range(xg.size)])
    assert table.values.shape == (12, 11)
    np.testing.assert_allclose(table.values, expected, rtol=1e-12, atol=1e-9)


def test_reproduces_data_points_and_linear_data_exactly():
    x = np.tile([0.0, 1.0, 3.0, 4.0], 3)
    y = np.repeat([0.0, 2.0, 5.0], 4)
    z = 2.0 * x - 3.0 * y + 1.0
    table = hermite_table(x, y, z, [0.0, 0.5, 3.0, 4.0], [0.0, 1.0, 2.0, 5.0])
    xx, yy = np.meshgrid(table.x_grid, table.y_grid, indexing="ij")
    np.testing.assert_allclose(table.values, 2.0 * xx - 3.0 * yy + 1.0, atol=1e-12)


def test_monotone_data_stays_monotone_without_overshoot():
    x = np.tile([0.0, 1.0, 2.0, 3.0, 4.0], 2)
    y = np.repeat([0.0, 1.0], 5)
    z = np.tile([0.0, 0.0, 10.0, 10.0, 10.0], 2)  # a step: cubic splines overshoot here
    table = hermite_table(x, y, z, np.linspace(0, 4, 41), [0.0, 1.0])
    assert np.all(np.diff(table.values[:, 0]) >= 0)
    assert table.values.min() >= 0.0 and table.values.max() <= 10.0


@pytest.mark.parametrize("x, y, xg, yg, kwargs, words", [
    ([0, 1, 2, 0], [0, 0, 0, 1], [0, 1], [0, 1], {}, "line y = 1 has 1 point(s), at least 2 are needed (row 5)"),
    ([0, 1, 1, 0, 1], [0, 0, 0, 1, 1], [0, 1], [0, 1], {}, "line y = 0: x = 1 appears twice (rows 3 and 4)"),
    ([0, 1, 0, 1], [0, 0, 1, 1], [0, 2], [0, 1], {}, "line y = 0: x grid value 2 is outside its data [0, 1]"),
    ([0, 1, 0, 1], [0, 0, 1, 1], [0, 1], [0, 3], {}, "y grid value 3 is outside the data [0, 1]"),
    ([0, 1, 2], [0, 0, 0], [0, 1], [0], {}, "need at least 2 lines of constant y"),
    ([0, 1, 0, 1], [0, 0, 1, 1], [1, 0], [0, 1], {}, "x grid: grid values must be strictly increasing"),
])
def test_bad_data_is_refused_with_a_reason(x, y, xg, yg, kwargs, words):
    with pytest.raises(HermiteError) as e:
        hermite_table(x, y, np.zeros(len(x)), xg, yg, **kwargs)
    assert words in str(e.value)


def test_extrapolation_only_when_asked():
    x, y = [0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0]
    z = [0.0, 1.0, 1.0, 2.0]
    table = hermite_table(x, y, z, [0.0, 2.0], [0.0, 2.0], extrapolate=True)
    np.testing.assert_allclose(table.values, [[0.0, 2.0], [2.0, 4.0]], atol=1e-12)


def test_read_points_errors_name_line_and_column(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("speed,cmd,torque\n600,0,10\n700,x,12\n")
    with pytest.raises(HdhilsError, match=r"p.csv:3: column 'cmd': expected a number, found 'x'"):
        read_points(path, "speed", "cmd", "torque")
    with pytest.raises(HdhilsError, match=r"p.csv:1: missing column 'rpm'; the columns are speed, cmd, torque"):
        read_points(path, "rpm", "cmd", "torque")
    path.write_text("speed,cmd,torque\n600,0,nan\n")
    with pytest.raises(HdhilsError, match=r"p.csv:2: column 'torque': expected a finite number"):
        read_points(path, "speed", "cmd", "torque")


def test_clamp_holds_end_values_and_single_point_lines_are_constant():
    x = [0.0, 1.0, 2.0, 0.0, 1.0, 5.0]
    y = [0.0, 0.0, 0.0, 1.0, 1.0, 2.0]  # the line y = 2 has one point
    z = [0.0, 1.0, 2.0, 1.0, 2.0, 7.0]
    t = hermite_table(x, y, z, [0.0, 3.0], [0.0, 2.0, 3.0], outside="clamp", single_point_lines=True)
    assert t.values[:, 0].tolist() == [0.0, 2.0]  # x = 3 beyond line y = 0 holds its end value 2
    assert t.values[:, 1].tolist() == [7.0, 7.0]  # constant along x
    assert t.values[:, 2].tolist() == [7.0, 7.0]  # y = 3 beyond the lines holds line y = 2
    with pytest.raises(HermiteError, match="outside must be one of"):
        hermite_table(x, y, z, [0.0], [0.0], outside="zero")
