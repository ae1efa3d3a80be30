"""Engine torque characteristics, friction torque and fuel map (Kokujikan No. 281, Ch.2 §3).

Inputs (CSV with a header row; units in the column names):

``torque``   ``speed_target_rpm, speed_rpm, command_pct, torque_nm`` — at least 10 speeds x 8
             command values from full-close (0 %) to full-open (100 %), §3-5-2 (3).
``friction`` ``speed_target_rpm, speed_rpm, torque_nm`` (negative: the engine is driven), and
             optionally ``exhaust_brake_torque_nm`` with the exhaust brake on, §3-6-2.
``fuel``     ``speed_target_rpm, speed_rpm, torque_nm, duration_s`` and either ``volume_l``
             (with ``temperature_c`` of the fuel) or ``mass_kg``, §3-7-2.

Readings through a transmission are converted to the engine (``gear_ratio`` i, ``gear_efficiency``
eta): torque / (eta * i), speed * i (§3-5-2 (1)-(2), §3-7-2 (1)-(2)).

Outputs on the parameter set's axes: ``eg_tq_map`` and ``eg_tq_exbr_map`` (eg_rev_acc x eg_tq),
``eg_max_trq``, ``eg_loss``, ``accessory_loss`` (eg_rev), ``fuel_consumption`` in L/h at 15 degC
(eg_fuel_rev x eg_fuel_tq). Tables are made by the Hermite program (Ch.1 §2, §3-5-2 (4)); grid
values beyond a line's data hold the line's end value (clamp).

The motored column of the fuel map (``motored_fuel``). §3-7 measures fuel from about 5 % load to
full load and says nothing of the engine driven by the vehicle; Attached Sheet 1's map holds a
column of zeros at -160 Nm, below its friction curve: the fuel cut while the engine is motored,
the map read between it and 0 Nm on the way there. ``"cut"`` (the default) builds that column: at
the friction curve's lowest torque rounded down to 10 Nm, fuel 0 at every speed (without a
friction file: the full-close torque line's). ``"hold"``: no such column, a negative torque
reads the 0 Nm flow (an engine that is not cut; before this, the only way, which cost the
embedded vehicle's city mode 10 % of its km/L in a round trip through examples/components).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.interpolate import PchipInterpolator

from hdhils import constants as C
from hdhils.components.common import Check, ComponentResult, count_check, decimals, read_measurements, \
    shaft_output_kw, within_speed_tolerance
from hdhils.components.fuel_volume import volume_correction_factor
from hdhils.errors import HdhilsError
from hdhils.hermite import hermite_table


def required_max_speed_rpm(full_load_speed_rpm, full_load_torque_nm, *, governor: bool,
                           unloaded_max_rpm: float | None = None) -> tuple[float, str]:
    """The speed the measurement must reach, Ch.2 §3-5-1 (2) (and §3-6-1 (2), §3-7-1 (2) 1).

    Without a governor: the smaller of 105 % of the maximum-power speed and the speed above it
    where power has dropped 3 %. With a governor: the smaller of the unloaded maximum speed and
    the speed where the full-command torque reaches zero. A speed the data never reach counts
    as infinite (the other one then decides).
    """
    n = np.asarray(full_load_speed_rpm, dtype=float)
    t = np.asarray(full_load_torque_nm, dtype=float)
    fine = np.linspace(n[0], n[-1], 4001)
    torque = PchipInterpolator(n, t)(fine)
    if governor:
        if unloaded_max_rpm is None:
            raise HdhilsError("an engine with a governor needs its unloaded maximum speed (--unloaded-max-rpm)")
        zero = fine[np.flatnonzero(torque <= 0)]
        n_zero = float(zero[0]) if zero.size else math.inf
        need = min(unloaded_max_rpm, n_zero)
        return need, f"min(unloaded maximum {unloaded_max_rpm:g}, zero full-command torque at {n_zero:g}) r/min"
    power = shaft_output_kw(torque, fine)
    k = int(np.argmax(power))
    n_pmax = float(fine[k])
    drop = np.flatnonzero(power[k:] <= (1.0 - C.ENGINE_NO_GOVERNOR_POWER_DROP) * power[k])
    n_drop = float(fine[k + drop[0]]) if drop.size else math.inf
    need = min(C.ENGINE_NO_GOVERNOR_SPEED_FACTOR * n_pmax, n_drop)
    return need, (f"min(105 % of the maximum-power speed {n_pmax:.0f}, 3 % power drop at "
                  f"{n_drop:.0f}) r/min")


def _through_transmission(m, ratio: float, efficiency: float, torque_keys=("torque",)):
    cols = dict(m.columns)
    for key in ("speed", "speed_target"):
        cols[key] = cols[key] * ratio
    for key in torque_keys:
        if key in cols:
            cols[key] = cols[key] / (efficiency * ratio)
    return cols


def _range_checks(checks, label, clause_min, clause_max, targets, idle_rpm, need, how):
    checks.append(Check(f"{label}: from the warm idle speed {idle_rpm:g} r/min", clause_min,
                        bool(targets.min() <= idle_rpm + C.FUEL_SPEED_TOLERANCE_RPM),
                        f"lowest target {targets.min():g} r/min"))
    checks.append(Check(f"{label}: up to at least {need:.0f} r/min ({how})", clause_max,
                        bool(targets.max() >= need), f"highest target {targets.max():g} r/min"))


def process_engine(torque_csv, friction_csv=None, fuel_csv=None, *, idle_rpm: float, governor: bool = False,
                   unloaded_max_rpm: float | None = None, loaded_max_rpm: float | None = None,
                   gear_ratio: float = 1.0, gear_efficiency: float = 1.0, command_grid=None,
                   fuel_torque_grid=None, zero_speed_row: bool = False, density_15_kg_l: float | None = None,
                   volume_coefficient: float | None = None, model: str = "parallel",
                   motored_fuel: str = "cut") -> ComponentResult:
    """Engine maps in the parameter-set layout from the three engine tests of Ch.2 §3."""
    if motored_fuel not in MOTORED_FUEL:
        raise HdhilsError(f"motored fuel: expected one of {', '.join(MOTORED_FUEL)}, found {motored_fuel!r}")
    if not (gear_ratio > 0 and 0 < gear_efficiency <= 1):
        raise HdhilsError("gear ratio must be > 0 and gear efficiency in (0, 1]")
    checks: list[Check] = []
    notes: list[str] = []
    inputs = [Path(p) for p in (torque_csv, friction_csv, fuel_csv) if p is not None]

    # ---- torque characteristics, §3-5
    m = read_measurements(torque_csv, {"speed_target": "speed", "speed": "speed", "command": "command",
                                       "torque": "torque"})
    t = _through_transmission(m, gear_ratio, gear_efficiency)
    targets = np.unique(t["speed_target"])
    cmds = np.unique(t["command"])
    checks.append(count_check("80 or more torque measurements", "Ch.2 §3-5-2 (3)", len(m.lines),
                              C.ENGINE_MIN_TORQUE_POINTS, "points"))
    checks.append(count_check("10 or more engine speeds", "Ch.2 §3-5-2 (3)", targets.size,
                              C.ENGINE_MIN_TORQUE_SPEEDS, "speeds"))
    checks.append(Check("8 or more command values from full-close (0 %) to full-open (100 %)", "Ch.2 §3-5-2 (3)",
                        bool(cmds.size >= C.ENGINE_MIN_TORQUE_COMMANDS and cmds[0] == 0 and cmds[-1] == 100),
                        f"{cmds.size} values, {cmds[0]:g} .. {cmds[-1]:g} %"))
    full = t["command"] == cmds[-1]
    order = np.argsort(t["speed"][full])
    fl_speed, fl_torque = t["speed"][full][order], t["torque"][full][order]
    if fl_speed.size < 2 or np.any(np.diff(fl_speed) <= 0):
        raise HdhilsError(f"{m.path}: the full-open line needs two or more distinct speeds")
    need, how = required_max_speed_rpm(fl_speed, fl_torque, governor=governor, unloaded_max_rpm=unloaded_max_rpm)
    _range_checks(checks, "torque speeds", "Ch.2 §3-5-1 (1)", "Ch.2 §3-5-1 (2)", targets, idle_rpm, need, how)
    grid_cmds = np.asarray(command_grid, dtype=float) if command_grid is not None else \
        (cmds if cmds.size >= C.ENGINE_MIN_TABLE[1] else np.linspace(0.0, 100.0, 11))
    speeds = np.concatenate([[0.0], targets]) if zero_speed_row and targets[0] > 0 else targets
    checks.append(Check("table of 10 or more speeds x 10 or more command values", "Ch.2 §3-5-2 (4)",
                        bool(speeds.size >= C.ENGINE_MIN_TABLE[0] and grid_cmds.size >= C.ENGINE_MIN_TABLE[1]),
                        f"{speeds.size} x {grid_cmds.size}"))
    result = ComponentResult("engine", model, {}, checks, notes, inputs)

    # ---- friction, §3-6
    friction = exhaust = None
    if friction_csv is not None:
        f = read_measurements(friction_csv, {"speed_target": "speed", "speed": "speed", "torque": "torque"},
                              {"exhaust_brake_torque": "torque"})
        fc = _through_transmission(f, gear_ratio, gear_efficiency, ("torque", "exhaust_brake_torque"))
        ftargets = np.unique(fc["speed_target"])
        checks.append(count_check("friction torque at 6 or more speeds", "Ch.2 §3-6-2", ftargets.size,
                                  C.ENGINE_MIN_FRICTION_SPEEDS, "speeds"))
        _range_checks(checks, "friction speeds", "Ch.2 §3-6-1 (1)", "Ch.2 §3-6-1 (2)", ftargets, idle_rpm, need,
                      how)
        positive = np.flatnonzero(fc["torque"] > 0)
        checks.append(Check("friction torque is negative (engine driven by the dynamometer)", "Ch.2 §3-6-2",
                            positive.size == 0, "all negative" if positive.size == 0 else
                            f"{fc['torque'][positive[0]]:g} Nm at {f.where(positive[0])}"))
        order = np.argsort(fc["speed"])
        friction = (fc["speed"][order], fc["torque"][order])
        if "exhaust_brake_torque" in fc:
            exhaust = (fc["speed"][order], fc["exhaust_brake_torque"][order])

    # ---- fuel map, §3-7
    fuel = None
    if fuel_csv is not None:
        fuel = _fuel_points(fuel_csv, gear_ratio, gear_efficiency, idle_rpm, governor, loaded_max_rpm, need, how,
                            fl_speed, fl_torque, targets, density_15_kg_l, volume_coefficient, checks, notes)

    if any(not c.passed for c in checks):
        return result

    table = hermite_table(t["speed"], t["command"], t["torque"], targets, grid_cmds, outside="clamp",
                          labels=("speed", "command")).values
    full_line = PchipInterpolator(fl_speed, fl_torque)(np.clip(targets, fl_speed[0], fl_speed[-1]))
    if friction is None:
        loss = table[:, 0].copy()
        notes.append("eg_loss is the full-close (0 %) torque line: no friction file (Ch.2 §3-6 allows this "
                     "when the torque measurement includes the friction torque)")
    else:
        loss = _curve(*friction, targets)
    exbr = table + (_curve(*exhaust, targets) - loss)[:, None] if exhaust is not None else table.copy()
    if exhaust is None:
        notes.append("eg_tq_exbr_map equals eg_tq_map: no exhaust-brake friction measured")
    else:
        notes.append("eg_tq_exbr_map = eg_tq_map + (exhaust-brake friction - friction) at each speed, the "
                     "construction of the Attached Sheets' maps")
    if speeds.size > targets.size:
        zeros = np.zeros((1, grid_cmds.size))
        table, exbr = np.vstack([zeros, table]), np.vstack([zeros, exbr])
        full_line, loss = np.concatenate([[0.0], full_line]), np.concatenate([[0.0], loss])
        notes.append("a 0 r/min row of zeros was added below the idle speed (Ch.1 §10-1 allows it)")
    notes.append("accessory_loss is zero: the accessory torque map is not used in the approval test (Ch.1 §10-1)")
    result.parameters = {
        "eg_rev_acc": speeds, "iil_eg_rev_acc": int(speeds.size), "eg_tq": grid_cmds,
        "eg_tq_map": table, "eg_tq_exbr_map": exbr, "eg_rev": speeds, "eg_max_trq": np.maximum(full_line, 0.0),
        "eg_loss": np.minimum(loss, 0.0), "accessory_loss": np.zeros(speeds.size),
    }
    plot_points = (t["speed"], t["command"], t["torque"])
    result.plots.append(("the engine torque map eg_tq_map, one line per command value, over the measured points and "
                         "the friction curve (Ch.2 §3-5)",
                         lambda fig: _plot_torque(fig, plot_points, speeds, grid_cmds, table, loss)))
    if fuel is not None:
        f_speed, f_target, f_torque, f_lph = fuel
        rows = np.unique(f_target)
        tq_grid = np.asarray(fuel_torque_grid, dtype=float) if fuel_torque_grid is not None else \
            np.linspace(0.0, 10.0 * math.ceil(f_torque.max() / 10.0), 11)
        fmap = hermite_table(f_torque, f_target, f_lph, tq_grid, rows, outside="clamp", single_point_lines=True,
                             labels=("torque", "speed")).values.T
        fmap = _willans_below(fmap, rows, tq_grid, f_target, f_torque, f_lph)
        notes.append("fuel_consumption below a speed's lowest measured torque follows the line of its two lowest "
                     "(a Willans line, fuel flow linear in torque), not below 0; above its highest it holds that "
                     "flow (clamp)")
        if motored_fuel == "cut" and tq_grid[0] > np.min(loss):
            motored = 10.0 * math.floor(float(np.min(loss)) / 10.0)
            tq_grid, fmap = np.concatenate([[motored], tq_grid]), np.hstack([np.zeros((rows.size, 1)), fmap])
            notes.append(f"fuel_consumption has a column of zeros at {motored:g} Nm, below the friction curve: the "
                         "fuel cut while the engine is motored, as Attached Sheet 1's map holds (--motored-fuel hold "
                         "leaves it out)")
        result.parameters.update({"eg_fuel_rev": rows, "eg_fuel_tq": tq_grid, "fuel_consumption": fmap})
        result.plots.append(("the fuel map over engine speed and torque, with the measured points (Ch.2 §3)",
                             lambda fig: _plot_fuel(fig, (f_target, f_torque, f_lph), rows, tq_grid, fmap)))
    return result


MOTORED_FUEL = ("cut", "hold")  # the fuel map's motored column (see the module)


def _willans_below(fmap, rows, tq_grid, f_target, f_torque, f_lph):
    """The fuel map below each speed's lowest measured torque (§3-7 measures from about 5 % load):
    the straight line through its two lowest points, floored at 0, in place of the clamp's held
    flow (which made the low-load region, where city and urban running spend their time, burn the
    5 %-load flow down to 0 Nm). A speed of one point (the idle) keeps its flow."""
    fmap = fmap.copy()
    for i, speed in enumerate(rows):
        at = f_target == speed
        order = np.argsort(f_torque[at])
        torque, flow = f_torque[at][order], f_lph[at][order]
        if torque.size < 2 or torque[1] <= torque[0]:
            continue
        slope = (flow[1] - flow[0]) / (torque[1] - torque[0])
        below = tq_grid < torque[0]
        fmap[i, below] = np.maximum(flow[0] + slope * (tq_grid[below] - torque[0]), 0.0)
    return fmap


def _curve(speed, value, at):
    return PchipInterpolator(speed, value)(np.clip(at, speed[0], speed[-1]))


def _fuel_points(path, ratio, efficiency, idle_rpm, governor, loaded_max_rpm, need, how, fl_speed, fl_torque,
                 torque_targets, density_15, coefficient, checks, notes):
    m = read_measurements(path, {"speed_target": "speed", "speed": "speed", "torque": "torque",
                                 "duration": "duration"},
                          {"volume": "volume", "temperature": "temperature", "mass": "mass"})
    c = _through_transmission(m, ratio, efficiency)
    if m.has("volume") == m.has("mass"):
        raise HdhilsError(f"{m.path}:1: give either volume_l (with temperature_c) or mass_kg, not "
                          f"{'both' if m.has('volume') else 'neither'} (Ch.2 §3-7-2 (3))")
    if m.has("mass"):
        if density_15 is None:
            raise HdhilsError("fuel measured as mass needs the fuel density at 15 degC (--density-15)")
        volume_15 = c["mass"] / density_15
        notes.append(f"fuel volume at 15 degC = mass / {density_15:g} kg/L")
    else:
        if coefficient is not None:
            volume_15 = c["volume"] * coefficient
            notes.append(f"fuel volume at 15 degC = measured volume x {coefficient:g} (user coefficient)")
        else:
            if not m.has("temperature") or density_15 is None:
                raise HdhilsError(f"{m.path}: converting volumes to 15 degC needs temperature_c and --density-15, "
                                  "or a --volume-coefficient (Ch.2 §3-7-2 (3))")
            volume_15 = c["volume"] * volume_correction_factor(c["temperature"], density_15)
            notes.append(f"fuel volume at 15 degC by the volume correction of ISO 91-1 / ASTM D1250 Table 54B "
                         f"(the basis of JIS K 2249 Table 2B), density {density_15:g} kg/L at 15 degC")
        short = [i for i, cell in enumerate(m.text["volume"]) if decimals(cell) < C.FUEL_RESOLUTION_DECIMALS]
        checks.append(Check("fuel volume recorded to 0.0001 L", "Ch.2 §3-7-2 (3)", not short,
                            "all to 0.0001 L" if not short else
                            f"{len(short)} coarser, first {m.where(short[0])}: {m.text['volume'][short[0]]!r}"))
    brief = np.flatnonzero(c["duration"] < C.FUEL_MIN_DURATION_S)
    checks.append(Check("each point accumulated for 40 s or more", "Ch.2 §3-7-2 (3)", brief.size == 0,
                        "all 40 s or more" if brief.size == 0 else
                        f"{brief.size} shorter, first {m.where(brief[0])}: {c['duration'][brief[0]]:g} s"))
    off = np.flatnonzero(~within_speed_tolerance(c["speed"], c["speed_target"], 0.0, C.FUEL_SPEED_TOLERANCE_RPM))
    checks.append(Check("each speed within +-10 r/min of its set value", "Ch.2 §3-7-2 (2)", off.size == 0,
                        "all within" if off.size == 0 else
                        f"{off.size} outside, first {m.where(off[0])}: {c['speed'][off[0]]:g} r/min for "
                        f"{c['speed_target'][off[0]]:g}"))
    targets = np.unique(c["speed_target"])
    idle = np.abs(targets - idle_rpm) <= C.FUEL_SPEED_TOLERANCE_RPM
    loaded = targets[~idle]
    checks.append(count_check("6 or more speeds besides idle", "Ch.2 §3-7-2 (3)", loaded.size, C.FUEL_MIN_SPEEDS,
                              "speeds"))
    full_at = PchipInterpolator(fl_speed, fl_torque)
    fl_at_targets = full_at(np.clip(torque_targets, fl_speed[0], fl_speed[-1]))
    n_tmax = torque_targets[int(np.argmax(fl_at_targets))]
    n_pmax = torque_targets[int(np.argmax(shaft_output_kw(fl_at_targets, torque_targets)))]
    missing = [f"{label} {n:g}" for label, n in (("maximum-torque speed", n_tmax), ("maximum-power speed", n_pmax))
               if not np.any(np.abs(loaded - n) <= C.FUEL_SPEED_TOLERANCE_RPM)]
    checks.append(Check("the speeds include the maximum-torque and maximum-power speeds of the full-load curve",
                        "Ch.2 §3-7-2 (3)", not missing, "included" if not missing else
                        "missing: " + ", ".join(missing) + " r/min"))
    thin, low, high = [], [], []
    for n in loaded:
        tq = c["torque"][c["speed_target"] == n]
        full = float(full_at(np.clip(n, fl_speed[0], fl_speed[-1])))
        if np.unique(tq).size < C.FUEL_MIN_TORQUES:
            thin.append(f"{n:g}")
        if tq.min() > C.FUEL_LOW_LOAD_MAX_FRACTION * full:
            low.append(f"{n:g} ({tq.min():g} of {full:.0f} Nm)")
        if tq.max() < C.FUEL_FULL_LOAD_MIN_FRACTION * full:
            high.append(f"{n:g} ({tq.max():g} of {full:.0f} Nm)")
    checks.append(Check("5 or more torques at each speed", "Ch.2 §3-7-2 (3)", not thin,
                        "all" if not thin else "fewer at " + ", ".join(thin) + " r/min"))
    checks.append(Check("torques from about 5 % load (at most 10 %) to full load (at least 90 %)", "Ch.2 §3-7-2 (3)",
                        not low and not high, "all span the range" if not (low or high) else
                        "; ".join((["lowest too high at " + ", ".join(low)] if low else []) +
                                  (["highest too low at " + ", ".join(high)] if high else []))))
    n_loaded = int(np.sum(~np.isin(c["speed_target"], targets[idle])))
    checks.append(Check("30 or more points plus the idle speed", "Ch.2 §3-7-2 (3)",
                        n_loaded >= C.FUEL_MIN_POINTS and bool(np.any(idle)),
                        f"{n_loaded} points, idle point {'present' if np.any(idle) else 'missing'}"))
    if governor:
        if loaded_max_rpm is None:
            raise HdhilsError("a fuel map with a governor needs the loaded maximum speed (--loaded-max-rpm)")
        need, how = loaded_max_rpm, "the loaded maximum speed"
    _range_checks(checks, "fuel speeds", "Ch.2 §3-7-1 (1)", "Ch.2 §3-7-1 (2)", targets, idle_rpm, need, how)
    lph = volume_15 / c["duration"] * 3600.0
    return c["speed"], c["speed_target"], c["torque"], lph


def _plot_torque(fig, points, speeds, cmds, table, loss):
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(points[0], points[2], ".", color="0.6", markersize=3, label="measured")
    for j in range(cmds.size):
        ax.plot(speeds, table[:, j], "-", linewidth=1, label=f"command {cmds[j]:g} %")
    ax.plot(speeds, loss, "k--", label="friction (eg_loss)")
    ax.set_xlabel("engine speed (r/min)")
    ax.set_ylabel("torque (Nm)")
    ax.set_title("Ch.2 §3-5: eg_tq_map, one line per command value")
    ax.grid(True)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the lines, none hidden


def _plot_fuel(fig, points, rows, tq_grid, fmap):
    ax = fig.add_subplot(1, 1, 1)
    cs = ax.contourf(rows, tq_grid, fmap.T, levels=15)
    fig.colorbar(cs, ax=ax, label="fuel (L/h)")
    ax.plot(points[0], points[1], "k.", markersize=3)
    ax.set_xlabel("engine speed (r/min)")
    ax.set_ylabel("torque (Nm)")
    ax.set_title("Ch.2 §3-7: fuel_consumption (points: measured)")
