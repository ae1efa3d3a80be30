"""Generator of the series HEV's engine-generator (Kokujikan No. 281, Ch.1 §6-2, Table 3 engine-
generator block; maps of Attached Sheet 2).

The generator's maps are read over speed [r/min] x torque command [Nm] x voltage [V]: the
torque it gives (``gen_tq_drive`` motoring, ``gen_tq_reduction`` generating) and its electric
power [kW] (``gen_elepower_drive`` / ``gen_elepower_reduction``). Along the torque axis the maps
are extrapolated linearly, the speed and voltage axes are clamped: Attached Sheet 4 generates at
120 Nm, beyond the 0-100 Nm axis, and its battery current (-113.5 A at 30.0 s, with the motor's
49.8 kW and 3 A of accessories) needs the -85.7 kW that the extrapolated map gives at 3345 r/min
(clamping would give -65.7 kW).

Two modes (Table 3): speed control, the PID ``adj_GenASR_PID_P/I/D`` [Nm per r/min, per
r/min·s, per r/min/s] on the error to ``Gen_ref_rev`` with the torque limited to ``ST_Tq`` (the
engine start, ``Engine_Start_active``); and power control, the torque for ``ECU_ref Power`` [kW,
negative = generating] at the present speed. The torque follows its command with the time
constant ``tcg1``.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hdhils.kernel import inlined, record

from hdhils.maps import CLAMP, EXTRAPOLATE, bracket, without_flat_axis

KW = 1000.0


class GeneratorParams(NamedTuple):
    rpm_axis: np.ndarray
    torque_axis: np.ndarray
    voltage_axis: np.ndarray
    tq_drive: np.ndarray
    tq_regen: np.ndarray
    p_drive_w: np.ndarray
    p_regen_w: np.ndarray
    ratio: float  # generator speed / engine speed
    eff: float
    tau_s: float
    pid_p: float
    pid_i: float
    pid_d: float
    denormal: float  # |torque| below it is zero (denormalNumber: denormal numbers slow the calculation)
    # the maps are 0 at a 0 Nm command at every speed and voltage (Attached Sheet 2's are), so a step
    # without torque need not read them (the engine-generator is off two thirds of JE05)
    zero_without_torque: bool


def compile_generator(ps) -> GeneratorParams:
    a = lambda name: np.ascontiguousarray(ps[name], dtype=np.float64)  # noqa: E731
    voltage, maps = without_flat_axis(a("gen_vol"), *(a(n) for n in ("gen_tq_drive", "gen_tq_reduction",
                                                                      "gen_elepower_drive", "gen_elepower_reduction")))
    torque_axis = a("gen_trq")
    zero = bool(torque_axis[0] == 0.0 and all(np.all(m[:, 0, :] == 0.0) for m in maps))
    return record(GeneratorParams,
                  a("gen_rpm"), torque_axis, voltage, maps[0], maps[1], maps[2] * KW, maps[3] * KW,
                  float(ps["gen_gear_ratio"]), float(ps["gen_gear_efficiency"]), float(ps["tcg1"]),
                  float(ps["adj_GenASR_PID_P"]), float(ps["adj_GenASR_PID_I"]), float(ps["adj_GenASR_PID_D"]),
                  float(ps["denormalNumber"]), zero)


# generator state: torque behind its time constant, speed-control integral and last error
G_TORQUE, G_INT, G_ERR, N_GENERATOR_STATE = range(4)


@inlined
def _trilinear(table, i0, i1, t, j0, j1, u, k0, k1, w):
    out = 0.0
    for i, wi in ((i0, 1.0 - t), (i1, t)):
        for j, wj in ((j0, 1.0 - u), (j1, u)):
            out += wi * wj * (table[i, j, k0] + w * (table[i, j, k1] - table[i, j, k0]))
    return out


@inlined
def _read(g, table, speed_rpm, torque_cmd_nm, voltage_v):
    """``table`` over speed x |torque command| x voltage, the torque axis extrapolated."""
    i0, i1, t, _ = bracket(g.rpm_axis, speed_rpm, CLAMP)
    j0, j1, u, _ = bracket(g.torque_axis, abs(torque_cmd_nm), EXTRAPOLATE)
    k0, k1, w, _ = bracket(g.voltage_axis, voltage_v, CLAMP)
    return _trilinear(table, i0, i1, t, j0, j1, u, k0, k1, w)


@inlined
def generator_torque_nm(g, speed_rpm, torque_cmd_nm, voltage_v):
    """The torque [Nm] for the torque command at speed and voltage: the drive map for a positive
    command (motoring), the regeneration map for a negative one."""
    if torque_cmd_nm == 0.0 and g.zero_without_torque:
        return 0.0
    return _read(g, g.tq_drive if torque_cmd_nm >= 0.0 else g.tq_regen, speed_rpm, torque_cmd_nm, voltage_v)


@inlined
def generator_power_w(g, speed_rpm, torque_cmd_nm, voltage_v):
    """The electric power [W] for the torque command, as :func:`generator_torque_nm`."""
    if torque_cmd_nm == 0.0 and g.zero_without_torque:
        return 0.0
    return _read(g, g.p_drive_w if torque_cmd_nm >= 0.0 else g.p_regen_w, speed_rpm, torque_cmd_nm, voltage_v)


@inlined
def speed_control_nm(g, s, speed_rpm, ref_rpm, limit_nm, dt):
    """Torque command of the speed control (PID on ``ref_rpm - speed_rpm``), within +-``limit_nm``;
    the integral is held while the command is at the limit."""
    error = ref_rpm - speed_rpm
    derivative = (error - s[G_ERR]) / dt
    s[G_ERR] = error
    u = g.pid_p * error + g.pid_i * (s[G_INT] + error * dt) + g.pid_d * derivative
    if -limit_nm < u < limit_nm:
        s[G_INT] += error * dt
    return min(max(u, -limit_nm), limit_nm)


@inlined
def power_command_nm(power_kw, speed_rpm):
    """Torque [Nm] for the power command [kW] at the generator's speed (none at rest)."""
    omega = speed_rpm / 60.0 * 2.0 * np.pi
    return power_kw * KW / omega if omega > 1.0 else 0.0


@inlined
def generator_step(g, s, torque_cmd_nm, dt):
    """The torque behind the time constant ``tcg1`` for this step's command."""
    s[G_TORQUE] += (torque_cmd_nm - s[G_TORQUE]) * dt / max(g.tau_s, dt)
    if abs(s[G_TORQUE]) < g.denormal:
        s[G_TORQUE] = 0.0
    return s[G_TORQUE]
