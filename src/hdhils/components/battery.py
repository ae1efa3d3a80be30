"""Battery internal resistance and open voltage (Kokujikan No. 281, Ch.2 §5-1).

Input: one CSV file, one row per 10-second pulse::

    depth_pct, current_a, voltage_v
    20, 2.0, 287.41        # discharge: current > 0
    20, -2.0, 288.52       # charge: current < 0

``depth_pct`` is the depth of discharge (100 % - SOC %), ``current_a`` the constant pulse
current, ``voltage_v`` the voltage at the 10th second (§5-1-4). Per depth of discharge the
discharge points give, by least squares, V = V_d0 - R_d * I (Fig. 4: R_d the absolute slope,
V_d0 the intercept) and the charge points V = V_c0 - R_c * I with I < 0 (Fig. 5), §5-1-5.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hdhils import constants as C
from hdhils.components.common import Check, ComponentResult, count_check, read_measurements
from hdhils.errors import HdhilsError
from hdhils.procedures.stats import linear_regression


def standard_current_a(capacity_ah: float, hour_rate_h: float) -> float:
    """I_n = C_n / n (§5-1-1 (2))."""
    return capacity_ah / hour_rate_h


def table1_currents_a(capacity_ah: float, hour_rate_h: float) -> tuple[str, np.ndarray]:
    """Capacity class and the charging / discharging currents of Table 1, capped at 200 A."""
    cls = "large" if capacity_ah >= C.BATTERY_LARGE_CAPACITY_AH else "small"
    n_in = hour_rate_h * standard_current_a(capacity_ah, hour_rate_h)
    levels = np.array(C.BATTERY_CURRENT_FACTORS[cls]) * n_in
    return cls, np.minimum(levels, C.BATTERY_MAX_CURRENT_A)


def pack_values(unit_resistance_ohm, unit_voltage_v, units: int, connection_ohm: float):
    """In-vehicle values from a unit battery (§5-1-1 (1)): R*number + connection, V*number."""
    return np.asarray(unit_resistance_ohm) * units + connection_ohm, np.asarray(unit_voltage_v) * units


def _match_levels(currents: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """Index of the Table 1 level each |current| matches within the ammeter accuracy, or -1."""
    tol = np.maximum(levels * C.BATTERY_CURRENT_TOLERANCE_PCT / 100.0, 1e-9)
    out = np.full(currents.size, -1)
    for k, level in enumerate(levels):
        out[np.abs(np.abs(currents) - level) <= tol[k]] = k
    return out


def process_battery(path: Path | str, *, capacity_ah: float, hour_rate_h: float, chemistry: str,
                    v_min: float, v_max: float, units: int = 1, connection_ohm: float = 0.0,
                    model: str = "parallel") -> ComponentResult:
    """Open-voltage and internal-resistance maps vs SOC from current-voltage pulse tests."""
    if chemistry not in C.BATTERY_HOUR_RATES:
        raise HdhilsError(f"chemistry must be one of {', '.join(C.BATTERY_HOUR_RATES)}, found {chemistry!r}")
    for wrong, what in ((capacity_ah <= 0, f"--capacity-ah: expected > 0, found {capacity_ah:g}"),
                        (units < 1, f"--units: expected >= 1, found {units}"),
                        (connection_ohm < 0, f"--connection-resistance-ohm: expected >= 0, found {connection_ohm:g}"),
                        (not v_min < v_max, f"--v-min {v_min:g} V, --v-max {v_max:g} V: expected the lower limit of "
                                            "the discharging voltage below the upper limit of the charging one")):
        if wrong:
            raise HdhilsError(what)
    m = read_measurements(path, {"depth": "depth", "current": "current", "voltage": "voltage"})
    dod, cur, volt = m["depth"], m["current"], m["voltage"]
    checks: list[Check] = []
    notes: list[str] = []

    rates = C.BATTERY_HOUR_RATES[chemistry]
    checks.append(Check(f"hour rate n for {chemistry}: {' or '.join(f'{r:g} h' for r in rates)}", "Ch.2 §5-1-1 (2)",
                        hour_rate_h in rates, f"n = {hour_rate_h:g} h"))
    cls, levels = table1_currents_a(capacity_ah, hour_rate_h)
    other = "large" if cls == "small" else "small"  # the class a mislabelled capacity would fit
    other_levels = np.minimum(np.array(C.BATTERY_CURRENT_FACTORS[other]) * capacity_ah, C.BATTERY_MAX_CURRENT_A)
    matched = _match_levels(cur, levels)
    unmatched = np.flatnonzero(matched < 0)
    label = f"{'< 20 Ah' if cls == 'small' else '>= 20 Ah'} (C_n = {capacity_ah:g} Ah)"
    found = "all currents match" if unmatched.size == 0 else \
        f"{abs(cur[unmatched[0]]):g} A at {m.where(unmatched[0])} is not a level of {label}: " \
        f"{', '.join(f'{v:g}' for v in levels)} A"
    if unmatched.size and np.all(_match_levels(cur, other_levels) >= 0):
        found = (f"capacity class mismatch: the currents are the levels of the "
                 f"{'>= 20 Ah' if other == 'large' else '< 20 Ah'} class "
                 f"({', '.join(f'{v:g}' for v in other_levels)} A), but C_n = {capacity_ah:g} Ah is {label}")
    checks.append(Check("currents are those of Table 1 for the capacity class, capped at 200 A",
                        "Ch.2 §5-1-4 (6), Table 1", unmatched.size == 0, found))

    depths = np.unique(dod)
    checks.append(count_check("depth of discharge at 3 levels or more", "Ch.2 §5-1-4 (1)", depths.size,
                              C.BATTERY_MIN_DEPTHS, "levels"))
    incomplete = []
    for d in depths:
        for side, sign in (("discharge", 1), ("charge", -1)):
            have = set(matched[(dod == d) & (np.sign(cur) == sign) & (matched >= 0)].tolist())
            if len(have) < levels.size:
                incomplete.append(f"{d:g} % {side}: {len(have)} of {levels.size}")
    checks.append(Check("every depth has each Table 1 current, discharging and charging", "Ch.2 §5-1-4 (6)",
                        not incomplete, "complete" if not incomplete else "; ".join(incomplete)))

    discard = ((cur > 0) & (volt < v_min)) | ((cur < 0) & (volt > v_max))
    for i in np.flatnonzero(discard):
        notes.append(f"discarded {m.where(i)}: {volt[i]:g} V at {cur[i]:g} A is beyond the "
                     f"{'lower discharge' if cur[i] > 0 else 'upper charge'} limit (Ch.2 §5-1-4 (6))")
    keep = ~discard & (cur != 0)
    fits = {}
    short = []
    for d in depths:
        for side, sign in (("discharge", 1), ("charge", -1)):
            sel = keep & (dod == d) & (np.sign(cur) == sign)
            if np.unique(cur[sel]).size < 2:
                short.append(f"{d:g} % {side}")
                continue
            line = linear_regression(cur[sel], volt[sel])  # V = V0 - R*I (§5-1-5, Figs. 4-5)
            fits[(d, side)] = (abs(line.slope), line.intercept, cur[sel], volt[sel])
    checks.append(Check("two or more valid currents per depth and side for the regression line",
                        "Ch.2 §5-1-5", not short, "all fitted" if not short else "too few: " + ", ".join(short)))
    result = ComponentResult("battery", model, {}, checks, notes, [Path(path)])
    if short or any(not c.passed for c in checks):
        return result

    soc = 100.0 - depths[::-1]
    r_d = np.array([fits[(d, "discharge")][0] for d in depths[::-1]])
    v_d = np.array([fits[(d, "discharge")][1] for d in depths[::-1]])
    r_c = np.array([fits[(d, "charge")][0] for d in depths[::-1]])
    v_c = np.array([fits[(d, "charge")][1] for d in depths[::-1]])
    r_d, v_d = pack_values(r_d, v_d, units, connection_ohm)
    r_c, v_c = pack_values(r_c, v_c, units, connection_ohm)
    if units > 1 or connection_ohm:
        notes.append(f"unit battery values scaled to the vehicle pack: R x {units} + {connection_ohm:g} Ohm, "
                     f"V x {units} (Ch.2 §5-1-1 (1))")
    notes.append("open_voltage is the mean of the discharge and charge open voltages")
    result.parameters = {
        "batt_capacity": float(capacity_ah), "SOC": soc,
        "open_voltage": (v_d + v_c) / 2.0, "disch_open_voltage": v_d, "ch_open_voltage": v_c,
        "disch_inside_resi": r_d, "ch_inside_resi": r_c,
    }
    result.plots.append(("the pulse tests' current-voltage points and the lines fitted per depth of discharge, "
                         "whose slope is the internal resistance and intercept the open voltage (Ch.2 §5-1-5)",
                         lambda fig: _plot_lines(fig, fits, units, connection_ohm)))
    return result


def _plot_lines(fig, fits, units, connection_ohm):
    ax = fig.add_subplot(1, 1, 1)
    for (d, side), (r, v0, i, v) in sorted(fits.items()):
        line = ax.plot(i, v, "o", label=f"DOD {d:g} % {side}")[0]
        xs = np.array([0.0, i.max() if side == "discharge" else i.min()])
        ax.plot(xs, v0 - r * xs, "-", color=line.get_color())  # V = V0 - R*I on both sides
    ax.set_xlabel("current (A), discharge > 0")
    ax.set_ylabel("voltage at the 10th second (V), unit battery")
    ax.set_title("Ch.2 §5-1-5: current-voltage lines per depth of discharge")
    ax.grid(True)
    ax.legend(fontsize=7)
