"""The electric motor model's input block (Kokujikan No. 281, Ch.1 §6-2; Table 2 motor inputs,
Table 4 switch settings): which torque the motor is commanded, from

* ``Reduction_ON`` / ``Motor_cont_mode``, the motor mode: 0 off, 1 power running,
  2 regeneration, 3 revolution control;
* ``Command change`` / ``Command_change``: the torque command ``Tq_Ref`` is signed (0) or
  unsigned (1);
* ``Reduction_SW`` / ``Reduction_switch``: 0, the regeneration switch signal (the mode, 1 or 2)
  decides between power running and regeneration; 1, the sign of the torque command does
  ("automatic switching").

Readings (the document gives the settings' names, not their logic): in mode 1 or 2 the command is
taken with its sign when it is signed and the switching automatic, otherwise its magnitude drives
(mode 1) or regenerates (mode 2); an unsigned command cannot switch by its sign, so the mode
decides. Mode 0 commands no torque and the motor draws its excitation-loss current ``reiji`` at
its speed (:func:`hdhils.plant.motor.motor_power_w`, ``motor_on``). Mode 3 is a PID on the speed
error to ``Ref_Rev`` with the gains ``adj_MotorASR_PID_P/I`` [Nm per r/min, per r/min s] (and
``adj_MotorASR_PID_D`` where a set has it), within +-``Motor_Tq_Max``, the integral held while the
torque is at that limit. Table 4's sample settings, which the reference ECUs use, are mode 2, a
signed command, automatic switching: the command passes as it is.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hdhils.kernel import inlined, record

from hdhils.errors import HdhilsError

MODE_OFF, MODE_DRIVE, MODE_REGEN, MODE_REVOLUTION = range(4)
# state: revolution control's integral and last error, the torque behind the time constant tcm1
M_INT, M_ERR, M_TORQUE, N_MOTOR_CONTROL_STATE = range(4)


class MotorControl(NamedTuple):
    mode: int
    unsigned: bool
    auto_direction: bool
    asr_p: float
    asr_i: float
    asr_d: float
    tq_max_nm: float
    tau_s: float  # tcm1, the time constant of the generated torque (§6-2)
    denormal: float  # |torque| below it is 0 (the set's denormalNumber, as the generator's)


def motor_control(ps, mode: int = MODE_REGEN, command_change: int = 0, reduction_switch: int = 1) -> MotorControl:
    """The switch settings (Table 4's sample by default) with the set's revolution-control constants."""
    for name, value, allowed in (("Motor_cont_mode", mode, (0, 1, 2, 3)), ("Command_change", command_change, (0, 1)),
                                 ("Reduction_switch", reduction_switch, (0, 1))):
        if value not in allowed:
            raise HdhilsError(f"{name}: expected one of {', '.join(map(str, allowed))}, found {value!r}")
    get = lambda name: float(ps[name]) if name in ps else None  # noqa: E731
    gains = [get(n) for n in ("adj_MotorASR_PID_P", "adj_MotorASR_PID_I", "adj_MotorASR_PID_D", "Motor_Tq_Max")]
    if mode == MODE_REVOLUTION and None in (gains[0], gains[1], gains[3]):
        raise HdhilsError("Motor_cont_mode 3 (revolution control) needs adj_MotorASR_PID_P, adj_MotorASR_PID_I and "
                          f"Motor_Tq_Max, which the {ps.model} set does not have")
    p, i, d, tq_max = (g or 0.0 for g in gains)
    return record(MotorControl, mode, command_change == 1, reduction_switch == 1, p, i, d, tq_max, float(ps["tcm1"]),
                  float(ps["denormalNumber"]))


def motor_control_state() -> np.ndarray:
    return np.zeros(N_MOTOR_CONTROL_STATE)


@inlined
def motor_command_nm(c, mode, s, tq_ref_nm, ref_rpm, speed_rpm, dt):
    """The motor's torque command [Nm, drive > 0] for the inputs ``Tq_Ref`` and ``Ref_Rev`` at its
    speed in the motor mode ``mode`` (``Reduction_ON``: ``c.mode``, or an external ECU's for the
    frame); ``s`` is the revolution control's state."""
    if mode == MODE_OFF:
        return 0.0
    if mode == MODE_REVOLUTION:
        error = ref_rpm - speed_rpm
        derivative = (error - s[M_ERR]) / dt
        s[M_ERR] = error
        u = c.asr_p * error + c.asr_i * (s[M_INT] + error * dt) + c.asr_d * derivative
        if -c.tq_max_nm < u < c.tq_max_nm:
            s[M_INT] += error * dt
        return min(max(u, -c.tq_max_nm), c.tq_max_nm)
    if c.auto_direction and not c.unsigned:
        return tq_ref_nm
    return abs(tq_ref_nm) if mode == MODE_DRIVE else -abs(tq_ref_nm)


@inlined
def motor_torque_nm(c, mode, s, tq_ref_nm, ref_rpm, speed_rpm, max_regen_nm, max_drive_nm, dt):
    """The motor's generated torque for one step: the command of :func:`motor_command_nm`, within
    what the motor can drive and regenerate at its speed and voltage (its maximum torque maps,
    §6-2: an ECU's command beyond them gives the map's torque), behind the time constant ``tcm1``.

    A torque decaying to a command of 0 Nm (at rest) reaches subnormal magnitudes within a long stop,
    where every operation on it costs the processor a microcode assist: below the set's
    ``denormalNumber`` it is 0 (Ch.1's parameter files: "since calculation of denormal numbers may
    become slow, their threshold shall be provided", 1e-15). JE05's stops made the parallel loop
    about 15 % slower without it; and a vanishing regenerative torque (-1e-40 Nm) kept reading the
    regeneration maps through a whole stop after braking to rest: Sheet 1's give 0 Nm at 0 r/min at
    every command and -1 kW from 10 % on, so the torque, beyond them, was read at 100 %: 3.5 A into
    the battery at rest."""
    command = min(max(motor_command_nm(c, mode, s, tq_ref_nm, ref_rpm, speed_rpm, dt), -max_regen_nm), max_drive_nm)
    s[M_TORQUE] += (command - s[M_TORQUE]) * dt / max(c.tau_s, dt)
    if abs(s[M_TORQUE]) < c.denormal:
        s[M_TORQUE] = 0.0
    return s[M_TORQUE]
