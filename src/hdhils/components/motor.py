"""Electric motor (or generator) torque and electric power maps (Kokujikan No. 281, Ch.2 §4).

Input: one or more CSV files (for example one per supply voltage), one row per operating point::

    voltage_v, mode, command_pct, speed_target_rpm, speed_rpm, torque_nm, power_kw
    290, drive, 60, 3000, 3004, 79.2, 28.1
    290, regen, 60, 3000, 2998, -79.0, -24.9

``voltage_v`` is the supply voltage set point (§4-1 (3)-(4)), ``mode`` ``drive`` (power
running) or ``regen`` (regeneration), ``power_kw`` (or ``power_w``) the controller input power
(§4-4-2 (3)); instead of a power column, ``current_a`` gives it as voltage x current. Torque
and power are negative in regeneration, as in the Attached Sheets.

On each line of constant command (per voltage and mode) the measured points are interpolated
to the target speeds, then across command values, by the Hermite program (Ch.1 §2).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hdhils import constants as C
from hdhils.components.common import Check, ComponentResult, count_check, read_measurements, \
    shaft_output_kw, within_speed_tolerance
from hdhils.errors import HdhilsError
from hdhils.hermite import hermite_table
from hdhils.params.schema import SCHEMAS

NAMES = {
    "motor": {"speed": "motor_speed", "command": "motor_ref", "voltage": "motor_vol",
              "tq_drive": "motor_tq_drive", "tq_regen": "motor_tq_reduction",
              "p_drive": "motor_elepower_drive", "p_regen": "motor_elepower_reduction"},
    "generator": {"speed": "gen_rpm", "command": "gen_trq", "voltage": "gen_vol",
                  "tq_drive": "gen_tq_drive", "tq_regen": "gen_tq_reduction",
                  "p_drive": "gen_elepower_drive", "p_regen": "gen_elepower_reduction"},
}
MODES = ("drive", "regen")


def _read(paths):
    parts = []
    for path in paths:
        m = read_measurements(path, {"voltage": "voltage", "command": "command", "speed_target": "speed",
                                     "speed": "speed", "torque": "torque"},
                              {"power": "power", "current": "current"}, text_columns=("mode",))
        if m.has("power"):
            power = m["power"]
        elif m.has("current"):
            power = m["voltage"] * m["current"] / 1000.0  # §4-4-2 (3): voltage x current
        else:
            raise HdhilsError(f"{path}:1: missing column power_kw, power_w or current_a (Ch.2 §4-4-2 (3))")
        for i, mode in enumerate(m.text["mode"]):
            if mode not in MODES:
                raise HdhilsError(f"{m.where(i)}: column 'mode': expected drive or regen, found {mode!r}")
        parts.append((m, power))
    cols = {k: np.concatenate([m[k] for m, _ in parts]) for k in ("voltage", "command", "speed_target", "speed",
                                                                    "torque")}
    cols["power"] = np.concatenate([p for _, p in parts])
    cols["mode"] = np.array([mode for m, _ in parts for mode in m.text["mode"]])
    where = [m.where(i) for m, _ in parts for i in range(len(m.lines))]
    return cols, where


def process_motor(paths, *, max_speed_rpm: float, min_speed_rpm: float = 0.0, model: str = "parallel",
                  kind: str = "motor", command_grid=None) -> ComponentResult:
    """Torque and electric power maps vs speed, command and voltage from bench measurements."""
    if kind not in NAMES:
        raise HdhilsError(f"kind must be motor or generator, found {kind!r}")
    if kind == "generator" and model != "series":
        raise HdhilsError("generator maps belong to the series HEV model (use --model series)")
    paths = [Path(p) for p in paths]
    d, where = _read(paths)
    names = NAMES[kind]
    checks: list[Check] = []
    notes: list[str] = []

    volts = np.unique(d["voltage"])
    checks.append(Check(f"1 to {C.MOTOR_MAX_VOLTAGES} supply voltages (maximum, minimum and medium)",
                        "Ch.2 §4-1 (4)", 1 <= volts.size <= C.MOTOR_MAX_VOLTAGES,
                        f"{volts.size}: {', '.join(f'{v:g}' for v in volts)} V"))
    for mode in MODES:
        for v in volts:
            cmds = np.unique(d["command"][(d["mode"] == mode) & (d["voltage"] == v)])
            ok = cmds.size >= C.MOTOR_MIN_COMMANDS and cmds.size and cmds[0] == 0.0 and cmds[-1] == 100.0
            checks.append(Check(f"{C.MOTOR_MIN_COMMANDS} or more {mode} command levels from 0 % to 100 % at {v:g} V",
                                "Ch.2 §4-4-1 (1)", bool(ok),
                                f"{cmds.size} levels" + (f", {cmds[0]:g} .. {cmds[-1]:g} %" if cmds.size else "")))
    speeds = np.unique(d["speed_target"])
    checks.append(count_check("6 or more target speeds", "Ch.2 §4-4-1 (2)", speeds.size, C.MOTOR_MIN_SPEEDS,
                              "speeds"))
    checks.append(Check(f"target speeds from {min_speed_rpm:g} r/min to the maximum design speed "
                        f"{max_speed_rpm:g} r/min", "Ch.2 §4-4-1 (2)",
                        bool(speeds[0] <= min_speed_rpm and speeds[-1] >= max_speed_rpm),
                        f"{speeds[0]:g} .. {speeds[-1]:g} r/min"))
    ok = within_speed_tolerance(d["speed"], d["speed_target"], C.MOTOR_SPEED_TOLERANCE_PCT,
                                C.MOTOR_SPEED_TOLERANCE_RPM)
    bad = np.flatnonzero(~ok)
    checks.append(Check("each speed within +-1 % or +-10 r/min (the larger) of its target", "Ch.2 §4-4-1 (2)",
                        bad.size == 0, "all within" if bad.size == 0 else
                        f"{bad.size} outside, first {where[bad[0]]}: {d['speed'][bad[0]]:g} r/min for target "
                        f"{d['speed_target'][bad[0]]:g}"))
    top = d["command"] == np.max(d["command"])
    drive, regen = d["torque"][top & (d["mode"] == "drive")], d["torque"][top & (d["mode"] == "regen")]
    signs_ok = bool(drive.size and regen.size and drive.mean() > 0 and regen.mean() < 0)
    checks.append(Check("full-command torque positive in drive and negative in regeneration (on average)",
                        "Ch.2 §4-4-2 (1), sign convention of Attached Sheets 1-2", signs_ok,
                        f"means {drive.mean() if drive.size else 0:.1f} / {regen.mean() if regen.size else 0:.1f} Nm"))
    result = ComponentResult(kind, model, {}, checks, notes, paths)
    if any(not c.passed for c in checks):
        return result

    commands = np.unique(d["command"][d["mode"] == "drive"]) if command_grid is None else np.asarray(command_grid)
    spec_unit = SCHEMAS[model][names["p_drive"]].unit
    power_factor = {"W": 1000.0, "kW": 1.0}[spec_unit]
    maps = {k: np.empty((speeds.size, commands.size, volts.size)) for k in ("tq_drive", "tq_regen", "p_drive",
                                                                          "p_regen")}
    for k, v in enumerate(volts):
        for mode in MODES:
            sel = (d["voltage"] == v) & (d["mode"] == mode)
            for quantity, scale in (("tq", 1.0), ("p", power_factor)):
                z = d["torque"][sel] if quantity == "tq" else d["power"][sel] * scale
                table = hermite_table(d["speed"][sel], d["command"][sel], z, speeds, commands, outside="clamp",
                                      labels=("speed", "command"))
                maps[f"{quantity}_{'drive' if mode == 'drive' else 'regen'}"][:, :, k] = table.values
    params = {names["speed"]: speeds, names["command"]: commands, names["voltage"]: volts,
              names["tq_drive"]: maps["tq_drive"], names["tq_regen"]: maps["tq_regen"],
              names["p_drive"]: maps["p_drive"], names["p_regen"]: maps["p_regen"]}
    if kind == "motor":
        params["motor_speed_max"] = speeds
        # the limit curves are magnitudes: noise around 0 Nm (at standstill) must not make them negative
        params["motor_max_mtr_tq_lim"] = np.maximum(maps["tq_drive"][:, -1, :], 0.0)
        params["motor_max_reg_tq"] = np.maximum(-maps["tq_regen"][:, -1, :], 0.0)
    peak = shaft_output_kw(d["torque"], d["speed"])
    notes.append(f"peak shaft output {peak.max():.1f} kW driving, {peak.min():.1f} kW regenerating (Ch.2 §4-4-3)")
    notes.append(f"electric power in {spec_unit}, the unit of {names['p_drive']} in the {model} model")
    result.parameters = params
    result.plots.append(("the motor's torque and electric power maps over speed, one line per command value and "
                         "mode (Ch.2 §4)", lambda fig: _plot_maps(fig, d, speeds, commands, volts, maps, power_factor,
                                                                  spec_unit)))
    return result


def _plot_maps(fig, d, speeds, commands, volts, maps, power_factor, unit):
    axes = fig.subplots(2, 1, sharex=True)
    v = volts[len(volts) // 2]
    k = int(np.flatnonzero(volts == v)[0])
    for ax, quantity, label in ((axes[0], "tq", "torque (Nm)"), (axes[1], "p", f"electric power ({unit})")):
        for mode, style in (("drive", "-"), ("regen", "--")):
            sel = (d["voltage"] == v) & (d["mode"] == mode)
            z = d["torque"][sel] if quantity == "tq" else d["power"][sel] * power_factor
            ax.plot(d["speed"][sel], z, ".", color="0.6", markersize=3)
            table = maps[f"{quantity}_{mode}"][:, :, k]
            for j in range(0, commands.size, max(1, commands.size // 5)):
                ax.plot(speeds, table[:, j], style, linewidth=1, label=f"{mode} {commands[j]:g} %")
        ax.set_ylabel(label)
        ax.grid(True)
    axes[0].set_title(f"Ch.2 §4: maps at {v:g} V (points: measured)")
    axes[0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the lines, none hidden
    axes[1].set_xlabel("speed (r/min)")
