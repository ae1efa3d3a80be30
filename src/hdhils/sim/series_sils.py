"""The series HEV model run in closed loop: driver model (Ch.1 §5), reference ECU
(:mod:`hdhils.control.ecu_series`, Ch.1 §7), engine, generator and motor models (§6-1, §6-2) and
the power train and battery of :mod:`hdhils.plant.series`, stepped at ``stepsize`` inside one
compiled loop.

:func:`simulate` follows a speed trace (a cycle, or the speed of Attached Sheet 4 for the SILS
operation check) and returns the logged channels.
"""
from __future__ import annotations

import numpy as np

from hdhils.control.ecu_constants import applied
from hdhils.control.driver import driver_params, interp_uniform
from hdhils.control.ecu_series import series_ecu_params, series_ecu_state, series_ecu_step
from hdhils.control.pedals import demand_n, full_drive_force_n, pedal_inputs
from hdhils.plant import series as S
from hdhils.plant.engine import (E_FUEL_L, ENGINE_OUTPUTS, compile_engine, engine_outputs, engine_state, engine_step,
                                 speed_interval)
from hdhils.plant.generator import (N_GENERATOR_STATE, generator_step, generator_torque_nm, power_command_nm,
                                    speed_control_nm)
from hdhils.kernel import check_log_room, inlined, kernel
from hdhils.plant.driveline import check_initial_soc, initial_soc_pct
from hdhils.plant.motor import compile_motor_limits, motor_limits_nm, rev_limited_nm
from hdhils.plant.motor_control import MODE_OFF, motor_control, motor_control_state, motor_torque_nm
from hdhils.sim.trace import (CHUNK_S, Run, checked_trace, external_commands, external_log_every, external_state,
                               kept_log, run_chunks)

EXTRA = ("Fuel_Consumption", "driver_force_N", "v_ref_kmh", "Motor_Tq_ref", "MotorDriveTqMax", "MotorRegenTqMax",
         "ECU_ref_Power", "Gen_ref_rev", "Engine_Start_active", "full_demand") + ENGINE_OUTPUTS
CHANNELS = S.OUTPUTS + EXTRA


# ``io`` of a run whose ECU is outside the compiled loop (hdhils.hil.loop): its commands, held over a
# frame: motor torque per motor Nm, brake N, firing, revolution control, its speed, generator speed
# control, its speed r/min, generator power kW, motor mode, exhaust brake
IO_COMMANDS = ("motor_nm", "brake_n", "firing", "rev_control", "rev_ref_rpm", "speed_mode", "gen_ref_rpm", "power_kw",
               "motor_mode", "exhaust_brake")
NO_IO = np.zeros(0)


@inlined
def full_demand(force_n, rd, ratio_eff, motor_num, max_drive_nm):
    """The driver's demand at or beyond the motors' largest drive torque, as the reference ECU judges
    it (:func:`hdhils.control.ecu_series.series_ecu_step`): the speed-trace check's exemption."""
    return force_n > 0.0 and force_n * rd / ratio_eff / motor_num >= max_drive_nm


@kernel
def run_closed_loop(sp, e, e_brake, m, mc, q, d, pd, x, es, gs, cs, ms, integral, ref_t0, ref_step, ref_v, ref_grade,
                    io, t0, n_steps, log_every, log, pos):
    """Advance the closed loop ``n_steps`` from time ``t0``; returns (next log row, status, steps).

    ``integral`` (1 element) is the driver's integral, ``ms`` the state of the motor's input block
    and torque lag (``mc``, :mod:`hdhils.plant.motor_control`); ``pd`` the dot-sequential pedals in
    place of the driver model, or empty (:class:`hdhils.control.pedals.PedalInputs`); ``io``
    (:data:`IO_COMMANDS`) the commands of an ECU outside the loop, or empty (the reference ECU
    steps inside); ``e_brake`` the engine with the exhaust brake on, as for the parallel model."""
    p, b, mm, g, motor_num = sp.drive, sp.storage, sp.motor, sp.gen, sp.motor_num
    check_log_room(log, pos, n_steps, log_every)
    ratio = p.ratio[0]
    eff = p.tm_eff[0] * p.diff_eff
    external = io.shape[0] > 0
    for s in range(n_steps):
        t = t0 + (s + 1) * p.dt
        v_kmh = x[S.W_WHEEL] * p.rd * 3.6
        force, v_ref = demand_n(pd, d, integral, t, x[S.W_WHEEL] * p.rd, ref_t0, ref_step, ref_v, p.dt)
        ne = x[S.W_ENGINE] * S.RPM
        gen_rpm = ne * g.ratio
        motor_rpm = x[S.W_INPUT] * S.RPM
        volt = x[S.V_TERMINAL]
        max_drive, max_regen = motor_limits_nm(m, motor_rpm, volt)
        max_drive = rev_limited_nm(max_drive, motor_rpm, q.upper_rev_rpm, q.upper_rev_taper_rpm)
        mode, ee = mc.mode, e
        if external:
            motor_cmd, brake, firing, rev_control, rev_ref = io[0], io[1], io[2] > 0.5, io[3] > 0.5, io[4]
            speed_mode, gen_ref, power_kw, mode = io[5] > 0.5, io[6], io[7], int(io[8])
            if io[9] > 0.5:
                ee = e_brake
            full = full_demand(force, p.rd, ratio * eff, motor_num, max_drive)
        else:
            motor_cmd, brake, firing, rev_control, rev_ref, speed_mode, gen_ref, power_kw, full = series_ecu_step(
                q, cs, force, v_kmh, v_ref, ne, gen_rpm, x[S.W_DIFF] - x[S.W_WHEEL], max_drive, max_regen, p.rd, ratio,
                eff, motor_num, x[S.SOC], p.dt)
        t_e = engine_step(ee, es, ne, speed_interval(ee, ne), 0.0, firing, False, rev_control, rev_ref, p.dt)
        if speed_mode:
            gen_cmd = speed_control_nm(g, gs, gen_rpm, gen_ref, q.starter_nm, p.dt)
        else:
            gen_cmd = power_command_nm(power_kw, gen_rpm)
        gen_tq = generator_torque_nm(g, gen_rpm, gen_cmd, volt)
        t_gen = generator_step(g, gs, gen_tq, p.dt)
        # Table 3: the mode and switches (the reference ECU gives no Ref_Rev: 0 r/min in mode 3)
        motor_tq = motor_torque_nm(mc, mode, ms, motor_cmd, 0.0, motor_rpm, max_regen, max_drive, p.dt)
        write = (s + 1) % log_every == 0
        row = log[pos]  # read only if written
        grade = interp_uniform(ref_t0, ref_step, ref_grade, t)
        status = S.series_step(p, b, mm, g, motor_num, x, t_e, t_gen, motor_tq, mode != MODE_OFF, brake, grade, row,
                               write)
        if status:
            return pos, status, s + 1
        if write:
            n = S.N_OUTPUT
            row[n] = es[E_FUEL_L]
            row[n + 1] = force
            row[n + 2] = v_ref
            row[n + 3] = motor_cmd
            row[n + 4] = max_drive
            row[n + 5] = max_regen
            row[n + 6] = power_kw
            row[n + 7] = gen_ref if speed_mode else 0.0
            row[n + 8] = 1.0 if speed_mode else 0.0
            row[n + 9] = 1.0 if full else 0.0
            engine_outputs(ee, es, ne, row, n + 10)
            pos += 1
    return pos, 0, n_steps


# the commands an external ECU gives, by port (Table 3; firing is Keyon_In and not Fuel_cut), in io's order
COMMAND_PORTS = ("ECU_Tq_ref_In", "BR_TQ_In", "firing", "Rev_control_demand", "Rev_demand", "Engine_Start_active",
                 "Gen_ref_rev", "ECU_ref_Power", "Reduction_ON", "EXHB_In")
STATE_PORTS = CHANNELS + ("accelerator_pct", "brake_pct", "twist_rate_rad_s")  # what an external ECU reads
FRAME_INPUTS = tuple(p for p in COMMAND_PORTS if p != "firing") + ("Keyon_In", "Fuel_cut")  # what it commands


def frame_values(row, x, full_drive_n: float, full_brake_n: float) -> dict:
    """The model's state an external ECU reads, by port (:data:`STATE_PORTS`): the log ``row`` at
    the frame's start, the driver model's demand as pedals, and the drive shaft's twist rate (rad/s)
    for the reference ECU's active damping."""
    return external_state(CHANNELS, row, x[S.W_DIFF] - x[S.W_WHEEL], full_drive_n, full_brake_n)


def _pedal_scales_n(ps, sp) -> tuple[float, float]:
    """The pedals' full scales [N at the tyres]: the traction motors' largest drive torque through
    the reduction, the vehicle's weight (:mod:`hdhils.control.pedals`)."""
    p = sp.drive
    return full_drive_force_n(ps, p.ratio[0], p.tm_eff[0] * p.diff_eff, 1.0, 1.0, sp.motor_num), ps["ms"] * ps["g"]


def pedal_scales_n(ps) -> tuple[float, float]:
    """(accelerator 100 %, brake 100 %) of dot-sequential commands as forces at the tyres [N]."""
    return _pedal_scales_n(ps, S.compile_series(ps))


def series_driver_params(ps, sp, driver_options=None):
    """The driver model's gains on the series vehicle's equivalent mass (its rotating parts through
    the reduction)."""
    p = sp.drive
    ratio = p.ratio[0]
    mass_eq = (p.j_wheel + p.j_diff + p.gear_j[0] * p.nf ** 2 + p.j_input * ratio ** 2) / p.rd ** 2
    return driver_params(ps, mass_eq_kg=mass_eq, **(driver_options or {}))


class ClosedLoop:
    """The records and state of one closed-loop run on ``trace``, as for the parallel model
    (:class:`hdhils.sim.parallel_sils.ClosedLoop`). Options as for :func:`simulate`."""

    def __init__(self, ps, sp, trace, *, soc_pct=None, ress="battery", motor_switches=None, engine_switches=None,
                 driver_commands=None, driver_options=None, ecu_constants=None, external=False):
        self.sp, self.trace = sp, trace
        self.e, self.m = compile_engine(ps, **(engine_switches or {})), compile_motor_limits(ps)
        self.q = applied(series_ecu_params(ps), ecu_constants)
        self.mc, self.ms = motor_control(ps, **(motor_switches or {})), motor_control_state()
        self.d = series_driver_params(ps, sp, driver_options)
        soc = initial_soc_pct(ps, ress) if soc_pct is None else soc_pct
        check_initial_soc(soc)
        self.es, self.integral = engine_state(self.e), np.zeros(1)
        self.gs, self.cs = np.zeros(N_GENERATOR_STATE), series_ecu_state()
        self.full_drive_n, self.full_brake_n = _pedal_scales_n(ps, sp)
        self.pd = pedal_inputs(driver_commands, self.full_drive_n, self.full_brake_n)
        self.x = S.series_initial_state(sp, soc, trace.speed_kmh[0], trace.grade_pct[0])
        self.io = np.zeros(len(IO_COMMANDS)) if external else NO_IO
        self.e_brake = compile_engine(ps, **{**(engine_switches or {}), "exhaust_brake": True}) if external else self.e

    def initial_row(self, row) -> None:
        """The log's first row: the state before any step."""
        S.initial_outputs(row, self.sp, self.x)
        row[CHANNELS.index("v_ref_kmh")] = self.trace.speed_kmh[0]  # the reference at the start

    def values(self, row) -> dict:
        """What an ECU outside the loop reads at a frame's start, by port (:func:`frame_values`)."""
        return frame_values(row, self.x, self.full_drive_n, self.full_brake_n)

    def advance(self, t0: float, n: int, log, pos: int):
        """``n`` steps from ``t0``, logging into ``log`` from row ``pos``: (next row, status, steps)."""
        trace = self.trace
        return run_closed_loop(self.sp, self.e, self.e_brake, self.m, self.mc, self.q, self.d, self.pd, self.x,
                               self.es, self.gs, self.cs, self.ms, self.integral, trace.time_s[0], trace.step_s,
                               trace.speed_kmh, trace.grade_pct, self.io, t0, n, trace.steps_per_log, log, pos)


def plant_options(constants: dict | None) -> dict:
    """The keywords of :func:`hdhils.plant.series.compile_series` among a run's constants."""
    c = constants or {}
    return dict(generator_inertia=bool(c.get("generator_inertia", False)), body_inertia_kgm2=c.get("body_inertia_kgm2"))


def simulate(ps, ref_time_s, ref_speed_kmh, *, grade_pct=None, soc_pct: float | None = None,
             log_rate_hz: float = 10.0, chunk_s: float = CHUNK_S, ress: str = "battery",
             capacitor_soc: str = "voltage", motor_switches: dict | None = None, engine_switches: dict | None = None,
             driver_commands=None, driver_options: dict | None = None, ecu_constants: dict | None = None,
             external_ecu=None, frame_s: float = 0.01, frame_row=None, progress=None) -> Run:
    """Follow the speed trace (and the road's ``grade_pct``, the ``koubai`` input, on the same time
    base) with the reference ECU and the driver model (``driver_options``: its ``response_s`` and
    ``preview_s``, :func:`hdhils.control.driver.driver_params`). A trace that starts above 0 km/h starts
    rolling at that speed. ``motor_switches``, ``engine_switches``: as for the parallel model
    (:func:`hdhils.plant.motor_control.motor_control`, :func:`hdhils.plant.engine.compile_engine`);
    ``driver_commands``: the pedals in place of the driver model (as for the parallel model, no gear
    or clutch). ``ecu_constants``: the reference ECU's constants in place of its defaults, and the
    plant's options ``generator_inertia``, ``body_inertia_kgm2`` (:mod:`hdhils.control.ecu_constants`).
    ``external_ecu``, ``frame_s``,
    ``frame_row``: an ECU outside the compiled loop, as for the parallel model (its state by
    :func:`frame_values`, its commands by :data:`COMMAND_PORTS`). ``progress(fraction)`` is called
    after every chunk."""
    sp = S.compile_series(ps, ress=ress, capacitor_soc=capacitor_soc, **plant_options(ecu_constants))
    every = 1
    if external_ecu is not None:
        every, log_rate_hz = external_log_every(frame_s, log_rate_hz), 1.0 / frame_s
    trace = checked_trace(sp.drive.dt, ref_time_s, ref_speed_kmh, grade_pct, log_rate_hz)
    loop = ClosedLoop(ps, sp, trace, soc_pct=soc_pct, ress=ress, motor_switches=motor_switches,
                      engine_switches=engine_switches, driver_commands=driver_commands, driver_options=driver_options,
                      ecu_constants=ecu_constants, external=external_ecu is not None)
    log = trace.new_log(len(CHANNELS))
    loop.initial_row(log[0])
    p, x, es = sp.drive, loop.x, loop.es

    def advance(t0, n, pos):
        if external_ecu is not None:  # one frame: the ECU's commands for it from the state at its start
            external_commands(external_ecu, frame_row, t0, log[pos - 1], loop.values(log[pos - 1]), COMMAND_PORTS,
                              loop.io)
        return loop.advance(t0, n, log, pos)

    rows = run_chunks(trace, p.dt, frame_s if external_ecu is not None else chunk_s, advance, S.check_status, progress)
    time_s, channels = kept_log(trace, p.dt, log, rows, every, CHANNELS)
    if driver_commands is not None:
        del channels["v_ref_kmh"]  # no reference speed: the pedals drive
    return Run(time_s, channels, float(es[E_FUEL_L]), float(x[S.AH_OUT]),
               float(x[S.STORAGE_LIMITED_S]))
