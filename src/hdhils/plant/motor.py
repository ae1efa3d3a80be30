"""Electric motor model: torque command and electric power from the maps (Kokujikan No. 281,
Ch.1 §6-2).

The maps give the motor torque and the electric power over speed x command (%) x voltage, one
pair for power running and one for regeneration. :func:`command_for_torque_pct` finds the
command that gives a torque at the present speed and voltage (the maps rise with the command),
:func:`electric_power` the power at that command. Torques and powers are negative in
regeneration, as in the Attached Sheets.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hdhils.kernel import inlined, record

from hdhils.maps import CLAMP, along, along2, bracket, common_axis, interp3, on_axis, without_flat_axis


class MotorMaps(NamedTuple):
    """Torque and electric power [W] over speed x command x voltage, drive and regeneration; the
    excitation-loss current ``reiji`` [A] over speed (drawn while the motor is off)."""
    speed_axis: np.ndarray
    command_axis: np.ndarray
    voltage_axis: np.ndarray
    tq_drive: np.ndarray
    tq_regen: np.ndarray
    p_drive_w: np.ndarray
    p_regen_w: np.ndarray
    excitation_a: np.ndarray


def compile_motor_maps(ps, power_unit_w: float) -> MotorMaps:
    """The motor maps of a set; the electric power maps are in W (Sheet 1) or kW (Sheet 2):
    ``power_unit_w`` 1 or 1000."""
    a = lambda name: np.ascontiguousarray(ps[name], dtype=np.float64)  # noqa: E731
    excitation = a("reiji") if "reiji" in ps else np.zeros_like(a("motor_speed"))  # Sheet 2 has none
    voltage, maps = without_flat_axis(a("motor_vol"), a("motor_tq_drive"), a("motor_tq_reduction"),
                                      a("motor_elepower_drive") * power_unit_w,
                                      a("motor_elepower_reduction") * power_unit_w)
    return record(MotorMaps, a("motor_speed"), a("motor_ref"), voltage, *maps, excitation)


class MotorLimits(NamedTuple):
    """The motor's maximum drive and regenerative torque (§6-2) for the ECU: the limit maps
    ``motor_max_mtr_tq_lim``, ``motor_max_reg_tq`` and the torque maps at a 100 % command, all on
    one speed axis (``motor_speed_max`` and ``motor_speed`` merged, :func:`hdhils.maps.on_axis`)
    and the voltage axis ``motor_vol``, so that they share one look-up of speed and voltage."""
    speed_axis: np.ndarray
    voltage_axis: np.ndarray
    drive_nm: np.ndarray
    regen_nm: np.ndarray
    full_drive_nm: np.ndarray
    full_regen_nm: np.ndarray


def compile_motor_limits(ps) -> MotorLimits:
    """Maximum drive and regenerative torque maps (§6-2). The voltage axis is left out only where the
    torque maps, too, do not vary along it, so that any command's torque reads on these axes
    (:func:`compile_motor_levels`)."""
    a = lambda name: np.ascontiguousarray(ps[name], dtype=np.float64)  # noqa: E731
    speed = common_axis(a("motor_speed_max"), a("motor_speed"))
    voltage, maps = without_flat_axis(a("motor_vol"), on_axis(a("motor_max_mtr_tq_lim"), a("motor_speed_max"), speed),
                                      on_axis(a("motor_max_reg_tq"), a("motor_speed_max"), speed),
                                      torque_at_command(ps, "motor_tq_drive", 100.0, speed),
                                      torque_at_command(ps, "motor_tq_reduction", 100.0, speed),
                                      a("motor_tq_drive"), a("motor_tq_reduction"))
    return record(MotorLimits, speed, voltage, *maps[:4])


def torque_at_command(ps, name: str, command_pct: float, speed_axis) -> np.ndarray:
    """The torque map ``name`` at a command [%, >= 0] over ``speed_axis`` (a superset of the map's
    ``motor_speed``, :func:`hdhils.maps.on_axis`) x ``motor_vol``."""
    a = lambda key: np.ascontiguousarray(ps[key], dtype=np.float64)  # noqa: E731
    command = a("motor_ref")
    return on_axis(np.apply_along_axis(lambda line: np.interp(command_pct, command, line), 1, a(name)),
                   a("motor_speed"), speed_axis)


@inlined
def command_for_torque_pct(speed_axis, command_axis, voltage_axis, torque_map, speed_rpm, voltage_v, torque_nm):
    """The command [%] at which ``torque_map`` gives ``torque_nm`` (clamped to the command axis).

    The torque along the command axis is read at the speed and voltage, then inverted piecewise
    linearly; a torque beyond the map's range gives the end command.
    """
    n = command_axis.shape[0]
    prev, _ = interp3(speed_axis, command_axis, voltage_axis, torque_map, speed_rpm, command_axis[0], voltage_v, CLAMP)
    target = abs(torque_nm)
    if target <= abs(prev):
        return command_axis[0]
    for j in range(1, n):
        cur, _ = interp3(speed_axis, command_axis, voltage_axis, torque_map, speed_rpm, command_axis[j], voltage_v,
                         CLAMP)
        if abs(cur) >= target:
            span = abs(cur) - abs(prev)
            w = (target - abs(prev)) / span if span > 0.0 else 1.0
            return command_axis[j - 1] + w * (command_axis[j] - command_axis[j - 1])
        prev = cur
    return command_axis[n - 1]


@inlined
def electric_power(speed_axis, command_axis, voltage_axis, power_map, speed_rpm, command_pct, voltage_v):
    """Electric power from the map at speed, command and voltage (clamped); returns (value, outside)."""
    return interp3(speed_axis, command_axis, voltage_axis, power_map, speed_rpm, command_pct, voltage_v, CLAMP)


@inlined
def operating_point(speed_axis, command_axis, voltage_axis, torque_map, power_map, speed_rpm, voltage_v, torque_nm):
    """Command [%] for ``torque_nm`` and the electric power there, in one pass.

    The fast path of :func:`command_for_torque_pct` followed by :func:`electric_power`: the speed
    and voltage intervals are found once and every command column is read from them (tested to
    give the same numbers). Returns (command, power, outside).
    """
    i0, i1, t, o_s = bracket(speed_axis, speed_rpm, CLAMP)
    k0, k1, w, o_v = bracket(voltage_axis, voltage_v, CLAMP)
    n = command_axis.shape[0]
    target = abs(torque_nm)
    j_hi = n - 1
    frac = 1.0
    prev = _bilinear(torque_map, i0, i1, t, 0, k0, k1, w)
    if target <= abs(prev):
        j_hi, frac = 0, 0.0
    else:
        for j in range(1, n):
            cur = _bilinear(torque_map, i0, i1, t, j, k0, k1, w)
            if abs(cur) >= target:
                span = abs(cur) - abs(prev)
                j_hi, frac = j, ((target - abs(prev)) / span if span > 0.0 else 1.0)
                break
            prev = cur
    if j_hi == 0:
        command = command_axis[0]
        power = _bilinear(power_map, i0, i1, t, 0, k0, k1, w)
    else:
        command = command_axis[j_hi - 1] + frac * (command_axis[j_hi] - command_axis[j_hi - 1])
        a = _bilinear(power_map, i0, i1, t, j_hi - 1, k0, k1, w)
        b = _bilinear(power_map, i0, i1, t, j_hi, k0, k1, w)
        power = a + frac * (b - a)
    return command, power, o_s or o_v


@inlined
def _bilinear(table, i0, i1, t, j, k0, k1, w):
    """table[i, j, k] interpolated at (i0..i1, t) and (k0..k1, w) for a fixed command column j."""
    if k0 == k1:  # a one-point voltage axis (:func:`hdhils.maps.without_flat_axis`)
        return table[i0, j, k0] + t * (table[i1, j, k0] - table[i0, j, k0])
    a = table[i0, j, k0] + w * (table[i0, j, k1] - table[i0, j, k0])
    b = table[i1, j, k0] + w * (table[i1, j, k1] - table[i1, j, k0])
    return a + t * (b - a)


@inlined
def motor_power_w(mm, speed_rpm, voltage_v, torque_nm, motor_on):
    """Electric power [W] for ``torque_nm`` (drive maps when positive, regeneration maps when
    negative) at speed and voltage; with the motor off (mode 0,
    :mod:`hdhils.plant.motor_control`) its excitation-loss current at the voltage."""
    if not motor_on:
        return along(mm.excitation_a, bracket(mm.speed_axis, abs(speed_rpm), CLAMP)) * voltage_v
    if torque_nm >= 0.0:
        _, power, _ = operating_point(mm.speed_axis, mm.command_axis, mm.voltage_axis, mm.tq_drive, mm.p_drive_w,
                                      speed_rpm, voltage_v, torque_nm)
    else:
        _, power, _ = operating_point(mm.speed_axis, mm.command_axis, mm.voltage_axis, mm.tq_regen, mm.p_regen_w,
                                      speed_rpm, voltage_v, torque_nm)
    return power


@inlined
def at_command(mm, speed_rpm, voltage_v, command_pct):
    """(torque [Nm], electric power [W]) at a motor command [%] (Ch.1 §6-2: both maps are over
    "the electric motor torque command value" and the speed): a positive command reads the drive
    maps, a negative one the regeneration maps at its magnitude; clamped to the maps' axes (a
    negative speed reads as 0 r/min)."""
    return read_pair(mm, intervals(mm, speed_rpm, voltage_v), command_pct)


@inlined
def read_pair(mm, iv, command_pct):
    """(torque [Nm], electric power [W]) at a command [%, regeneration < 0] and the :func:`intervals`
    ``iv``, the command's interval found once."""
    i0, i1, t, k0, k1, w = iv
    j0, j1, u, _ = bracket(mm.command_axis, abs(command_pct), CLAMP)
    tq_map, p_map = (mm.tq_drive, mm.p_drive_w) if command_pct >= 0.0 else (mm.tq_regen, mm.p_regen_w)
    tq, pw = _bilinear(tq_map, i0, i1, t, j0, k0, k1, w), _bilinear(p_map, i0, i1, t, j0, k0, k1, w)
    return (tq + u * (_bilinear(tq_map, i0, i1, t, j1, k0, k1, w) - tq),
            pw + u * (_bilinear(p_map, i0, i1, t, j1, k0, k1, w) - pw))


@inlined
def intervals(mm, speed_rpm, voltage_v):
    """The speed's and the voltage's intervals on the maps' axes (clamped), for the reads of one step
    at one operating point (:func:`read_pair`)."""
    i0, i1, t, _ = bracket(mm.speed_axis, speed_rpm, CLAMP)
    k0, k1, w, _ = bracket(mm.voltage_axis, voltage_v, CLAMP)
    return i0, i1, t, k0, k1, w


@inlined
def motor_limits_nm(m, motor_rpm, voltage_v):
    """(maximum drive torque, maximum regenerative torque magnitude) at speed and voltage: each the
    lesser of its limit map and the torque map at 100 % (``m``, :class:`MotorLimits`)."""
    return limits_at(m, bracket(m.speed_axis, motor_rpm, CLAMP), bracket(m.voltage_axis, voltage_v, CLAMP))


@inlined
def limits_at(m, sb, vb):
    """:func:`motor_limits_nm` at the speed's and voltage's intervals ``sb``, ``vb`` on ``m``'s axes."""
    return (min(along2(m.drive_nm, sb, vb), abs(along2(m.full_drive_nm, sb, vb))),
            min(along2(m.regen_nm, sb, vb), abs(along2(m.full_regen_nm, sb, vb))))


def compile_motor_levels(ps, m: MotorLimits, assist_pct: float, regen_pct: float) -> np.ndarray:
    """The torques of a reference ECU's motor levels (:mod:`hdhils.control.ecu_parallel`) at every
    point of ``m``'s speed and voltage axes, one array [3, speed, voltage]: the drive torque at
    ``assist_pct``, the regenerative torque's magnitude at ``regen_pct``, the drive torque at 0 %.
    (One array, not a record of three: every array passed into the step's functions costs it.)"""
    # m's voltage axis is the set's, or its first point where no torque map varies along it
    at = lambda name, pct: torque_at_command(ps, name, pct, m.speed_axis)[:, :m.voltage_axis.size]  # noqa: E731
    return np.ascontiguousarray(np.stack([at("motor_tq_drive", assist_pct), np.abs(at("motor_tq_reduction", regen_pct)),
                                          at("motor_tq_drive", 0.0)]))


@inlined
def levels_at(lv, sb, vb):
    """(assist torque, regenerative torque magnitude, least drive torque) of
    :func:`compile_motor_levels`' array at the intervals ``sb``, ``vb`` of :class:`MotorLimits`' axes."""
    return along2(lv[0], sb, vb), along2(lv[1], sb, vb), along2(lv[2], sb, vb)


@inlined
def rev_limited_nm(max_drive_nm, motor_rpm, upper_rev_rpm, taper_rpm):
    """The maximum drive torque at the motor's positive rotation limit ``upper_rev`` (Attached
    Sheet 2): none at or above it, falling linearly to none over the ``taper_rpm`` below it.

    The document names the limit only. A hard cut (``taper_rpm`` 0) makes the drive torque jump
    between full and none from one step to the next where a trace asks more speed than the limit
    allows, an energy that depends on the rate the ECU decides at; the taper gives the vehicle a
    top speed at which the torque meets the road load instead (docs/series_model_notes.md)."""
    if motor_rpm >= upper_rev_rpm:
        return 0.0
    if motor_rpm > upper_rev_rpm - taper_rpm:
        return max_drive_nm * (upper_rev_rpm - motor_rpm) / taper_rpm
    return max_drive_nm
