"""The parallel HEV model run in closed loop: driver model (Ch.1 §5), reference ECU (Ch.1 §7),
engine and motor models (§6-1, §6-2) and the power train and battery of
:mod:`hdhils.plant.parallel`, all stepped at ``stepsize`` inside one compiled loop.

:func:`simulate` follows a speed trace (a cycle, or the speed of Attached Sheet 3 for the SILS
operation check) and returns the logged channels.
"""
from __future__ import annotations

import numpy as np

from hdhils.control.ecu_constants import applied
from hdhils.control.driver import driver_params, held_uniform, interp_uniform
from hdhils.control.ecu_parallel import (C_GEAR, choose_gear, ecu_params, ecu_state, ecu_step,
                                        motor_torque_command_nm, rolling_start, scheduled_gear)
from hdhils.control.pedals import demand_n, full_drive_force_n, pedal_inputs
from hdhils.errors import HdhilsError
from hdhils.kernel import check_log_room, kernel
from hdhils.plant.driveline import check_initial_soc, initial_soc_pct
from hdhils.plant import parallel as P
from hdhils.plant.engine import (E_FUEL_L, E_LAG, E_THROTTLE, ENGINE_OUTPUTS, compile_engine, engine_outputs,
                                 engine_state, engine_step, speed_interval)
from hdhils.maps import CLAMP, bracket
from hdhils.plant.motor import compile_motor_levels, compile_motor_limits, levels_at, limits_at
from hdhils.plant.motor_control import MODE_OFF, motor_control, motor_control_state, motor_torque_nm
from hdhils.sim.trace import (CHUNK_S, Run, checked_trace, external_commands, external_log_every,  # noqa: F401
                               external_state, kept_log, run_chunks)  # (Run: the result type)

EXTRA = ("Fuel_Consumption", "driver_force_N", "throttle_pct", "v_ref_kmh", "Motor_Tq_ref", "EgDriveTq", "Motor_Current",
         "MotorDriveTqMax", "MotorRegenTqMax") + ENGINE_OUTPUTS
CHANNELS = P.OUTPUTS + EXTRA
MOTOR_POWER = P.OUTPUTS.index("Motor_Power")


# ``io`` of a run whose ECU is outside the compiled loop (hdhils.hil.loop): its commands, held over a
# frame: throttle %, firing, starter, revolution control, its speed, motor torque, clutch %, brake N, gear,
# motor mode, exhaust brake
IO_COMMANDS = ("throttle_pct", "firing", "starter", "rev_control", "rev_ref_rpm", "motor_nm", "clutch_pct", "brake_n",
               "gear", "motor_mode", "exhaust_brake")
NO_IO = np.zeros(0)


@kernel
def run_closed_loop(plant, e, e_brake, m, lv, mc, q, d, pd, x, es, cs, ms, integral, ref_t0, ref_step, ref_v,
                    ref_grade, ref_gear, io, t0, n_steps, log_every, log, pos):
    """Advance the closed loop ``n_steps`` from time ``t0``; returns (next log row, status, steps).

    ``integral`` (1 element) is the driver's integral, ``ms`` the state of the motor's input block
    and torque lag (``mc``, :mod:`hdhils.plant.motor_control`), ``lv`` the reference ECU's motor
    levels on the axes of the motor limits ``m`` (:func:`hdhils.plant.motor.compile_motor_levels`);
    ``ref_gear`` the gear positions on the trace's time base, or nothing (the ECU shifts); ``pd`` the
    dot-sequential pedals and clutch (:class:`hdhils.control.pedals.PedalInputs`) in place of the driver
    model and the ECU's clutch, or empty; ``io`` (:data:`IO_COMMANDS`) the commands of an ECU outside the
    loop, or empty (the reference ECU steps inside); ``e_brake`` the engine with the exhaust brake on
    (``EXHB_In``), which such an ECU switches frame by frame (otherwise ``e`` holds for the run)."""
    p, b, mm = plant.drive, plant.storage, plant.motor
    check_log_room(log, pos, n_steps, log_every)
    external = io.shape[0] > 0
    for s in range(n_steps):
        t = t0 + (s + 1) * p.dt
        v_kmh = x[P.W_WHEEL] * p.rd * 3.6
        force, v_ref = demand_n(pd, d, integral, t, x[P.W_WHEEL] * p.rd, ref_t0, ref_step, ref_v, p.dt)
        if ref_gear.shape[0]:  # a pattern's gear (shift_p_in): imposed on the model, an outside ECU told it
            pattern = held_uniform(ref_t0, ref_step, ref_gear, t)
            gear = pattern if external else scheduled_gear(q, cs, pattern)
        elif external:
            gear = io[8]
        else:
            gear = choose_gear(q, cs, v_kmh, p.dt)
        k = P.gear_of(p.shift_axis, x, gear)
        ratio = p.ratio[k]
        eff = p.tm_eff[k] * p.diff_eff
        ne = x[P.W_ENGINE] * P.RPM
        ni = x[P.W_INPUT] * P.RPM
        motor_rpm = x[P.W_MOTOR] * P.RPM * p.motor_ratio
        volt = x[P.V_TERMINAL]
        sb, vb = bracket(m.speed_axis, motor_rpm, CLAMP), bracket(m.voltage_axis, volt, CLAMP)
        max_drive, max_regen = limits_at(m, sb, vb)
        ne_b = speed_interval(e, ne)
        engine_now = es[E_LAG]
        mode, ee = mc.mode, e
        if external:
            mode = int(io[9])
            if io[10] > 0.5:
                ee = e_brake
            throttle, firing, starter, rev_control, rev_ref = io[0], io[1] > 0.5, io[2] > 0.5, io[3] > 0.5, io[4]
            motor_cmd, clutch_pct, brake = io[5], io[6], io[7]
            motor_nm = motor_cmd
        else:
            assist_nm, regen_nm, least_nm = levels_at(lv, sb, vb)
            throttle, firing, starter, rev_control, rev_ref, motor_nm, clutch_pct, brake, level = ecu_step(
                q, e, cs, force, v_kmh, v_ref, ne, ne_b, ni, x[P.W_DIFF] - x[P.W_WHEEL], engine_now, max_drive,
                max_regen, assist_nm, regen_nm, p.rd, ratio, eff, p.motor_ratio, p.reduce_eff, x[P.SOC], p.dt)
            # in Nm (Table 4's MotorTqRef_Nm), as an ECU outside the loop sends it (the HIL emulator, an
            # FMU's ECU), so that the two run alike
            motor_cmd = motor_torque_command_nm(motor_nm, level, assist_nm, regen_nm, least_nm)
        if pd.clutch_pct.shape[0]:
            clutch_pct = interp_uniform(ref_t0, ref_step, pd.clutch_pct, t)
        # the reference ECU is made for a motor that is always connected: its motor clutch engaged
        motor_clutch_pct = interp_uniform(ref_t0, ref_step, pd.motor_clutch_pct, t) if pd.motor_clutch_pct.shape[0] \
            else 100.0
        t_e = engine_step(ee, es, ne, ne_b, throttle, firing, starter, rev_control, rev_ref, p.dt)
        # Table 2: the mode and switches (the reference ECU gives no Ref_Rev: 0 r/min in mode 3)
        motor_tq = motor_torque_nm(mc, mode, ms, motor_cmd, 0.0, motor_rpm, max_regen, max_drive, p.dt)
        write = (s + 1) % log_every == 0
        row = log[pos]  # read only if written
        grade = interp_uniform(ref_t0, ref_step, ref_grade, t)
        status = P.powertrain_step(p, b, mm, x, t_e, motor_tq, mode != MODE_OFF, False, 0.0, gear,
                                   clutch_pct, brake, grade, motor_clutch_pct, row, write)
        if status:
            return pos, status, s + 1
        if write:
            n = P.N_OUTPUT
            row[n] = es[E_FUEL_L]
            row[n + 1] = force
            row[n + 2] = es[E_THROTTLE]
            row[n + 3] = v_ref
            row[n + 4] = motor_nm
            row[n + 5] = t_e
            row[n + 6] = row[MOTOR_POWER] / x[P.V_TERMINAL]
            row[n + 7] = max_drive
            row[n + 8] = max_regen
            engine_outputs(ee, es, ne, row, n + 9)
            pos += 1
    return pos, 0, n_steps


# the commands an external ECU gives, by port (Table 2; firing is IG_In and not Fuel_cut), in io's order
COMMAND_PORTS = ("ACCkaido", "firing", "ST_In", "Rev_control_demand", "Rev_demand", "Tq_Ref", "CL_q_1", "BR_TQ_N",
                 "shift_p", "Reduction_ON", "EXHB_In")
# what an external ECU can read: the logged channels (Table 2's outputs among them), the engine
# model's speed output, the driver model's pedals, the drive shaft's twist rate, the gear pattern
STATE_PORTS = CHANNELS + ("Ne_out", "accelerator_pct", "brake_pct", "twist_rate_rad_s", "shift_p_in",
                          "shift_pattern")
# the Table 2 inputs an external ECU commands frame by frame (firing: IG_In and not Fuel_cut)
FRAME_INPUTS = tuple(p for p in COMMAND_PORTS if p != "firing") + ("IG_In", "Fuel_cut")


def frame_values(row, x, full_drive_n: float, full_brake_n: float) -> dict:
    """The model's state an external ECU reads, by port (:data:`STATE_PORTS`): the log ``row`` at
    the frame's start, the driver model's demand as pedals (:mod:`hdhils.control.pedals`), and the
    drive shaft's twist rate (the differential's speed less the wheel's, rad/s) for the reference
    ECU's active damping."""
    values = external_state(CHANNELS, row, x[P.W_DIFF] - x[P.W_WHEEL], full_drive_n, full_brake_n)
    values["Ne_out"] = values["Ne_rpm_Out"]
    return values


def pattern_ports(gear: float | None) -> dict:
    """The gear pattern of a run (Table 2's ``shift_p_in``, "inputting shift pattern": an MT's or AT's
    positions of Ch.1 §11 (1), a record's of Ch.5 §5-2) as an ECU outside the model reads it:
    ``shift_pattern`` 1 and the position in ``shift_p_in``, or 0 and 0 in a run without one (the
    ECU chooses the gear). The model takes the pattern's gear whatever the ECU commands (an MT's
    gear is the driver's); the ECU reads it to shift with it (clutch, torques)."""
    return {"shift_p_in": 0.0 if gear is None else float(gear), "shift_pattern": 0.0 if gear is None else 1.0}


def _pedal_scales_n(ps, p, q) -> tuple[float, float]:
    """The pedals' full scales [N at the tyres]: the accelerator's in the lowest gear the ECU uses
    (the axis searched in numpy: a compiled function called from Python is one more cache load,
    ~0.1 s at every run), the brake's the vehicle's weight (:mod:`hdhils.control.pedals`)."""
    k_low = int(np.append(np.flatnonzero(p.shift_axis == q.gears[0]), -1)[0])  # -1 as gear_index's miss
    return (full_drive_force_n(ps, p.ratio[k_low], p.tm_eff[k_low] * p.diff_eff, p.motor_ratio, p.reduce_eff),
            ps["ms"] * ps["g"])


def pedal_scales_n(ps) -> tuple[float, float]:
    """(accelerator 100 %, brake 100 %) of dot-sequential commands as forces at the tyres [N]."""
    return _pedal_scales_n(ps, P.compile_parallel(ps).drive, ecu_params(ps, engine=compile_engine(ps)))


class ClosedLoop:
    """The records and state of one closed-loop run on ``trace`` (what :func:`simulate` sets up;
    ``external``: the commands come from an ECU outside the loop through ``io``, as in a HILS run
    and the plant FMU, :mod:`hdhils.fmi.slave_plant`). Options as for :func:`simulate`."""

    def __init__(self, ps, plant, trace, *, soc_pct=None, ress="battery", motor_switches=None, engine_switches=None,
                 matched_shifts=True, gear_schedule=None, driver_commands=None, motor_clutch_nm=None,
                 driver_options=None, ecu_constants=None, external=False):
        if driver_commands is not None and driver_commands.motor_clutch_pct is not None and motor_clutch_nm is None:
            raise HdhilsError(f"{driver_commands.source}: column 'motor_clutch_pct': the run has no motor clutch "
                              f"(Clutch_position 0); give its capacity (--motor-clutch-nm)")
        p = plant.drive
        self.plant, self.trace = plant, trace
        self.e, self.m = compile_engine(ps, **(engine_switches or {})), compile_motor_limits(ps)
        self.d = driver_params(ps, **(driver_options or {}))
        self.q = applied(ecu_params(ps, matched_shifts=matched_shifts, engine=self.e), ecu_constants)
        self.lv = compile_motor_levels(ps, self.m, self.q.assist_pct, self.q.regen_pct)
        self.mc, self.ms = motor_control(ps, **(motor_switches or {})), motor_control_state()
        soc = initial_soc_pct(ps, ress) if soc_pct is None else soc_pct
        check_initial_soc(soc)
        self.es, self.cs, self.integral = engine_state(self.e), ecu_state(2.0), np.zeros(1)
        if driver_commands is not None and driver_commands.shift_p is not None:
            gear_schedule = driver_commands.shift_p
        self.full_drive_n, self.full_brake_n = _pedal_scales_n(ps, p, self.q)
        self.pd = pedal_inputs(driver_commands, self.full_drive_n, self.full_brake_n)
        self.gears = np.zeros(0) if gear_schedule is None else np.ascontiguousarray(gear_schedule, dtype=float)
        if self.gears.size and self.gears.shape != trace.time_s.shape:
            raise HdhilsError("the gear schedule must give a gear for every sample of the reference speed")
        if trace.speed_kmh[0] > 0.0:
            rolling_start(self.q, self.cs, trace.speed_kmh[0])
        if self.gears.size:
            self.cs[C_GEAR] = self.gears[0]
        self.x = P.initial_state(plant, soc, self.cs[C_GEAR], trace.speed_kmh[0], trace.grade_pct[0])
        self.io = np.zeros(len(IO_COMMANDS)) if external else NO_IO
        self.e_brake = compile_engine(ps, **{**(engine_switches or {}), "exhaust_brake": True}) if external else self.e

    def initial_row(self, row) -> None:
        """The log's first row: the state before any step."""
        P.initial_outputs(row, self.plant, self.x, self.cs[C_GEAR])
        row[CHANNELS.index("v_ref_kmh")] = self.trace.speed_kmh[0]  # the reference at the start

    def values(self, row, t0: float = 0.0) -> dict:
        """What an ECU outside the loop reads at the start ``t0`` of a frame, by port
        (:func:`frame_values`), with the gear pattern's position for the frame (:func:`pattern_ports`)."""
        values = frame_values(row, self.x, self.full_drive_n, self.full_brake_n)
        gear = None
        if self.gears.size:  # as the compiled loop holds it (held_uniform) at the frame's first step
            i = int((t0 + self.plant.drive.dt - self.trace.time_s[0]) / self.trace.step_s + 1e-9)
            gear = self.gears[min(max(i, 0), self.gears.size - 1)]
        values.update(pattern_ports(gear))
        return values

    def advance(self, t0: float, n: int, log, pos: int):
        """``n`` steps from ``t0``, logging into ``log`` from row ``pos``: (next row, status, steps)."""
        trace = self.trace
        return run_closed_loop(self.plant, self.e, self.e_brake, self.m, self.lv, self.mc, self.q, self.d, self.pd,
                               self.x, self.es, self.cs, self.ms, self.integral, trace.time_s[0], trace.step_s,
                               trace.speed_kmh, trace.grade_pct, self.gears, self.io, t0, n, trace.steps_per_log,
                               log, pos)


def simulate(ps, ref_time_s, ref_speed_kmh, *, grade_pct=None, soc_pct: float | None = None,
             log_rate_hz: float = 10.0, chunk_s: float = CHUNK_S, ress: str = "battery",
             capacitor_soc: str = "voltage", fluid_coupling: bool = False, motor_switches: dict | None = None,
             engine_switches: dict | None = None, matched_shifts: bool = True, gear_schedule=None,
             driver_commands=None, motor_clutch_nm: float | None = None, driver_options: dict | None = None,
             ecu_constants: dict | None = None, external_ecu=None, frame_s: float = 0.01, frame_row=None,
             progress=None) -> Run:
    """Follow the speed trace (and the road's ``grade_pct``, the ``koubai`` input, on the same time
    base) with the reference ECU and the driver model (``driver_options``: its ``response_s`` and
    ``preview_s``, :func:`hdhils.control.driver.driver_params`; ``matched_shifts``: see
    :mod:`hdhils.control.ecu_parallel`). A trace that starts above 0 km/h starts rolling at that
    speed, engine running, clutch closed. ``gear_schedule``: a gear position for every sample of the
    trace (Ch.1 §11 (1)) in place of the ECU's choice. ``fluid_coupling`` (``F_coup_ON``): the
    engine drives through the set's fluid coupling, the ECU's clutch command working its lock-up
    clutch (:mod:`hdhils.plant.fluid_coupling`). ``motor_switches``: the motor's mode and
    switches (keywords of :func:`hdhils.plant.motor_control.motor_control`; Table 4's sample by
    default, the settings the reference ECU is made for); ``engine_switches`` the engine's
    (keywords of :func:`hdhils.plant.engine.compile_engine`: exhaust brake, torque limit, revolution
    limit, idle adjustment). ``driver_commands`` (:mod:`hdhils.control.pedals`; on the trace's time
    base, whose speeds are then unused, :func:`hdhils.sim.drive`): the pedals, and the gear and
    clutch if it has them, in place of the driver model and the ECU's choices. ``motor_clutch_nm``:
    a motor clutch of that capacity (Table 2 ``Clutch_position`` 1,
    :func:`hdhils.plant.parallel.compile_driveline`), engaged unless ``driver_commands`` work it
    (``motor_clutch_pct``). ``ecu_constants``: the reference ECU's constants in place of its defaults
    (:mod:`hdhils.control.ecu_constants`). ``external_ecu(t, values) -> commands``: an ECU outside
    the compiled loop, called every ``frame_s`` with the model's state by port name
    (:func:`frame_values`) and giving its commands by port name (:data:`COMMAND_PORTS`), held over
    the frame (:mod:`hdhils.hil.loop`); ``frame_row(t, row)``, if given, is called before it with the
    logged row (:data:`CHANNELS`) at the frame's start. ``progress(fraction)`` is called after every
    chunk."""
    plant = P.compile_parallel(ps, ress=ress, capacitor_soc=capacitor_soc, fluid_coupling=fluid_coupling,
                               motor_clutch_nm=motor_clutch_nm)
    every = 1
    if external_ecu is not None:
        every, log_rate_hz = external_log_every(frame_s, log_rate_hz), 1.0 / frame_s
    trace = checked_trace(plant.drive.dt, ref_time_s, ref_speed_kmh, grade_pct, log_rate_hz)
    loop = ClosedLoop(ps, plant, trace, soc_pct=soc_pct, ress=ress, motor_switches=motor_switches,
                      engine_switches=engine_switches, matched_shifts=matched_shifts, gear_schedule=gear_schedule,
                      driver_commands=driver_commands, motor_clutch_nm=motor_clutch_nm, driver_options=driver_options,
                      ecu_constants=ecu_constants, external=external_ecu is not None)
    log = trace.new_log(len(CHANNELS))
    loop.initial_row(log[0])
    p, x, es = plant.drive, loop.x, loop.es

    def advance(t0, n, pos):
        if external_ecu is not None:  # one frame: the ECU's commands for it from the state at its start
            external_commands(external_ecu, frame_row, t0, log[pos - 1], loop.values(log[pos - 1], t0), COMMAND_PORTS,
                              loop.io)
        return loop.advance(t0, n, log, pos)

    rows = run_chunks(trace, p.dt, frame_s if external_ecu is not None else chunk_s, advance, P.check_status, progress)
    time_s, channels = kept_log(trace, p.dt, log, rows, every, CHANNELS)
    channels.update(P.derived_outputs(ps, channels))
    if driver_commands is not None:
        del channels["v_ref_kmh"]  # no reference speed: the pedals drive
    return Run(time_s, channels, float(es[E_FUEL_L]), float(x[P.AH_OUT]),
               float(x[P.STORAGE_LIMITED_S]))
