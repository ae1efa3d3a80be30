"""Replay mode of the operation check: the plant driven by the commands recorded in the SILS
reference results, so that the plant's fidelity is seen apart from the ECU (Ch.1 §8).

Attached Sheet 3 records the engine and motor torques and the gear position every 0.1 s; the
replay ramps them linearly over each 0.1 s (200 steps of 0.5 ms). The sheet does not record the
motor's command, the clutch stroke or the brake force; they are reconstructed by these rules:

* motor: the command [%] at which the maps give the sheet's torque, held where the torque does not
  determine it (:func:`reconstructed_motor_command_pct`); the plant's motor then gives the maps'
  torque and power at that command and its own speed (Ch.1 §6-2, Table 2's ``Tq_Ref`` "also %"),
  so the motor torque is the model's, a judged item;
* clutch: engaged (100 %) from the first row at which the sheet's engine speed is within 30 r/min
  of the transmission input speed (motor speed / 2.88), 7.6 s, to the last, 42.2 s, the shifts
  between included (:func:`reconstructed_clutch`: the sheet's engine carries torque through them);
  open (0 %) before — the engine start (6.1-7.6 s) — and after, as the vehicle stops and the engine
  idles; it closes and opens within the interval (:func:`clutch_change_fractions`), and the gears
  change where the sheet's speed crosses the reference ECU's thresholds
  (:func:`gear_change_fractions`), not at the row that first shows them;
* brake: where the sheet decelerates while the motor does not drive, the brake force is what
  the plant's own equation of motion needs besides the recorded torques and the running
  resistance to follow the recorded deceleration (never negative); at rest it holds the vehicle.
  Vehicle speed in those intervals is therefore not an independent check of the plant. Not
  within ``SHIFT_WINDOW_S`` (1 s) of a gear change (from the row before the new gear shows): that
  equation takes the input side at the new gear's speed already, so on a downshift it would brake
  again for what the synchronizer takes from the vehicle to speed the input side up. 1 s is the
  time around a gear change that Ch.5 §6-1 lets a correlation omit; the replay's figures for other
  windows are in docs/parallel_model_notes.md (0.5 s and more fit nearly alike).

The initial state is the sheet's first row after the initialisation row (0.1 s): at rest,
SOC 60 %, gear 2. The series replay (Attached Sheet 4) feeds the recorded engine, generator and
motor torques, the brake by the same rule, the engine's start and firing at the reference ECU's
events within their intervals (:func:`series_event_fractions`), and the engine under its
revolution control over ``SERIES_REVOLUTION_CONTROL_S`` (:func:`run_series_replay`).
"""
from __future__ import annotations

# the verification items a replay feeds in from the sheet: their agreement is no check of the model.
# (The series engine torque is the model's over SERIES_REVOLUTION_CONTROL_S, the sheet's elsewhere.)
INPUT_ITEMS = {"parallel": ("engine torque",),
               "series": ("motor torque", "engine torque", "generator torque")}

import numpy as np

from hdhils.control.ecu_parallel import ecu_params
from hdhils.control.ecu_series import GENERATION_RPM
from hdhils.params import reference
from hdhils.plant.engine import compile_engine
from hdhils.plant import parallel as P
from hdhils.procedures.reference_results import reference_results
from hdhils.procedures.sils import SERIES_SHEET_COLUMNS, SHEET_COLUMNS

# read off Attached Sheet 4: from 19.3 to 34.9 s its engine throttle (the torque map's inverse of
# EgDrive Tq at Eng_Ne) is 0.104 e + 0.112 integral(e) + 45.2 % (rms 0.005 %) with e = 1500 r/min less
# Eng_Ne: Sheet 2's revolution controller (adj_EngASR_PID_P, _I = 0.1, 0.1) holding the reference
# ECU's generation speed (issue 26 cause 5). Replayed open loop there, the engine kept the +45 r/min
# it gained at the start (17.3-18.2 s: the cranking and the firing fall between the rows).
SERIES_REVOLUTION_CONTROL_S = (19.3, 34.9)
CLUTCH_SLIP_RPM = 30.0
SHIFT_WINDOW_S = 1.0  # no brake reconstructed this long after a gear change
# a motor command is held while it gives the sheet's torque within COMMAND_HOLD_NM: the sheet's torque
# is the maps' behind the motor's time constant tcm1 (10 ms in Sheet 1), off them by up to tcm1 x its
# rate, 0.7 Nm where the speed changes fastest on a plateau (39.9 s); COMMAND_HOLD_PCT: where the maps
# rise with the command (>= 1.2 Nm per %) a torque within 1 Nm gives a command within 1 %
COMMAND_HOLD_NM = 1.0
COMMAND_HOLD_PCT = 1.0


def brake_for_deceleration_n(p: P.DrivelineParams, k: int, drive_nm: float, j_input: float, speed_kmh: float,
                             accel_m_s2: float, input_acc_rad_s2: float | None = None) -> float:
    """The brake force [N] at the tyres that the plant's equation of motion needs, besides the
    torque ``drive_nm`` at the transmission input (gear index ``k``) and the running resistance,
    to decelerate at ``accel_m_s2``; never negative. ``j_input`` is the inertia turning with the
    input shaft, accelerating at ``input_acc_rad_s2`` (None: with the wheel, through the gear)."""
    ratio = p.ratio[k]
    eff = p.tm_eff[k] * p.diff_eff
    e = eff if drive_nm >= 0 else 1.0 / eff
    j_wheel_side = p.j_wheel + p.j_diff + p.gear_j[k] * p.nf ** 2
    if input_acc_rad_s2 is None:
        j_wheel_side += ratio * ratio * e * j_input
        drive_left_nm = drive_nm
    else:
        drive_left_nm = drive_nm - j_input * input_acc_rad_s2
    resist = (p.la + p.lb * speed_kmh + p.lc * speed_kmh ** 2) * p.g * p.rd + p.cf1 * speed_kmh / 3.6 / p.rd
    t_brake = P.through_gear(drive_left_nm, ratio, eff) - resist - j_wheel_side * accel_m_s2 / p.rd
    return max(t_brake, 0.0) / p.rd


def parallel_replay_inputs(plant: P.ParallelPlant, ref) -> np.ndarray:
    """Inputs at each row of the sheet (rows x N_INPUT), the motor's command, clutch and brake
    reconstructed."""
    p = plant.drive
    n = ref.time_s.size
    u = np.zeros((n, P.N_INPUT))
    u[:, P.IN_ENGINE_TQ] = ref["Eng Tq"]
    u[:, P.IN_MOTOR_TQ] = ref["Motor Tq"]
    u[:, P.IN_MOTOR_PCT] = reconstructed_motor_command_pct(plant.motor, ref["Motor Rev"], ref["RESS Voltage"],
                                                           ref["Motor Tq"])
    u[:, P.IN_MOTOR_BY_COMMAND] = 1.0
    u[:, P.IN_SHIFT] = ref["shift_p"]
    input_rpm = ref["Motor Rev"] / p.motor_ratio
    engaged = reconstructed_clutch(ref["Ne_rpm Out"], input_rpm)
    u[:, P.IN_CLUTCH_PCT] = np.where(engaged, 100.0, 0.0)
    u[:, P.IN_MOTOR_CLUTCH_PCT] = 100.0  # Sheet 1 has no motor clutch (Table 4's Clutch_position 0)
    drive = np.where(engaged, ref["Eng Tq"], 0.0) + np.array([P.motor_at_input(t, p.motor_ratio, p.reduce_eff)
                                                              for t in ref["Motor Tq"]])
    gears = np.array([int(np.flatnonzero(p.shift_axis == s)[0]) for s in ref["shift_p"]])
    u[:, P.IN_BRAKE_N] = reconstructed_brake_n(p, ref.time_s, ref["Speed Out"], ref["Motor Tq"] > 0.0, gears, drive,
                                               p.j_input + np.where(engaged, p.j_engine, 0.0), input_rpm)
    return u


def reconstructed_motor_command_pct(mm, speed_rpm, voltage_v, torque_nm) -> np.ndarray:
    """The motor's command [%, regeneration < 0] at each row: the one at which the maps give the
    row's torque at its speed and voltage (:func:`hdhils.plant.motor.command_for_torque_pct`), except
    where the last row's command gives that torque too (within ``COMMAND_HOLD_NM``) while it differs
    from the inverse by more than ``COMMAND_HOLD_PCT``: the torque does not tell the two apart, and
    the command is held. That is so on the torque maps' plateaus (Sheet 1's torque no longer rises
    with the command above 60-70 % at 6000-9000 r/min, where the power still does: 6.9-7.3 s,
    37.8-40.4 s) and at rest (no regenerative torque at 0 r/min at any command: after 43.3 s, where
    the sheet's -3.52 A is the regeneration map's -1 kW at 0 r/min). Inverting there gives 100 %
    and +30 ... +51 A, -60 ... -102 A too much current (issue 26 cause 1); held, the commands are
    Sheet 3's 65.0 % of assist and about 78 % of regeneration, which no constant of this function
    names."""
    from hdhils.plant.motor import at_command, command_for_torque_pct

    command = np.zeros(np.size(torque_nm))
    last = 0.0
    for k, (n, v, t) in enumerate(zip(speed_rpm, voltage_v, torque_nm)):
        tq_map = mm.tq_drive if t >= 0.0 else mm.tq_regen
        c = command_for_torque_pct(mm.speed_axis, mm.command_axis, mm.voltage_axis, tq_map, n, v, t)
        c = c if t >= 0.0 else -c
        if abs(c - last) > COMMAND_HOLD_PCT and abs(at_command(mm, n, v, last)[0] - t) <= COMMAND_HOLD_NM:
            c = last
        command[k] = last = c
    return command


def reconstructed_clutch(engine_rpm, input_rpm) -> np.ndarray:
    """The clutch of the parallel replay at each row (engaged or open): closed from the first row
    at which the engine and the transmission input turn together (within ``CLUTCH_SLIP_RPM``) to
    the last before the stop. The rows between at which they part are the shifts, through which the
    sheet's engine carries torque: its implied clutch torque, Eng Tq - j_engine dNe/dt, is 390-630
    Nm at the upshifts (9.6-12.5 s) and -100 ... -310 Nm at the downshifts (30.2-41.0 s), so the
    clutch did not open there (opening it at each, the rule before, made the engine race and the
    clutch chatter 0/100/0/100 % at 9.6-9.9 s)."""
    turning = (engine_rpm > 0) & (np.abs(engine_rpm - input_rpm) <= CLUTCH_SLIP_RPM)
    engaged = np.zeros(turning.size, dtype=bool)
    rows = np.flatnonzero(turning)
    if rows.size:
        engaged[rows[0]:rows[-1] + 1] = True
    return engaged


def clutch_change_fractions(engine_rpm, input_rpm, engaged) -> np.ndarray:
    """For each interval of the sheet, the fraction of it at which :func:`reconstructed_clutch`
    closes or opens the clutch (1 for none): it closes where the sheet's engine speed, linear
    between the rows, reaches the input shaft's (7.5-7.6 s: at 0.93 of it) and opens as the
    interval after its last engaged row begins (the two part after it: at 42.2 s the engine already
    turns 26 r/min below the input shaft, at 42.3 s 510 r/min above it). Ramped over the 0.1 s, a
    half-closed clutch pulled the engine down with the input side to 160 r/min below the sheet at
    42.3 s (the engine speed's error at rest, issue 26 cause 4)."""
    fraction = np.ones(engaged.size - 1)
    slip = engine_rpm - input_rpm
    for k in np.flatnonzero(np.diff(engaged.astype(int)) != 0):
        if engaged[k]:
            fraction[k] = 0.0
        elif slip[k] < 0.0 < slip[k + 1]:
            fraction[k] = -slip[k] / (slip[k + 1] - slip[k])
    return fraction


def run_parallel_replay(ps=None):
    """Replay Attached Sheet 3 on the plant: (time, channels under the sheet's column names)."""
    ps = ps or reference("parallel")
    ref = reference_results("parallel")
    plant = P.compile_parallel(ps)
    p = plant.drive
    u = parallel_replay_inputs(plant, ref)
    x = P.initial_state(plant, ref["RESS SOC"][0], ref["shift_p"][0])
    x[P.V_TERMINAL] = ref["RESS Voltage"][0]
    log = np.zeros((ref.time_s.size, P.N_OUTPUT))
    P.initial_outputs(log[0], plant, x, ref["shift_p"][0])
    q = ecu_params(ps)
    change_at = np.minimum(gear_change_fractions(ref, q.shift_speeds_kmh, q.gears),
                           clutch_change_fractions(ref["Ne_rpm Out"], ref["Motor Rev"] / p.motor_ratio,
                                                   u[:, P.IN_CLUTCH_PCT] > 0.0))  # the reconstructed clutch
    _replay(P, plant, p.dt, x, u, ref, log, change_at)
    return ref.time_s, {sheet: log[:, P.OUTPUTS.index(name)] for sheet, name in SHEET_COLUMNS.items()}


def reconstructed_brake_n(p: P.DrivelineParams, time_s, speed_kmh, motor_drives, gear_index, drive_nm,
                          j_input, input_rpm=None) -> np.ndarray:
    """The brake of both replays at each row (the rule of the module docstring): where the sheet
    decelerates while the motor does not drive, the force :func:`brake_for_deceleration_n` gives
    for the row's gear index, drive torque at the transmission input and input-side inertia, but
    none within ``SHIFT_WINDOW_S`` after a gear change; 5000 N holding the vehicle at rest after 10 s.
    With the sheet's input-shaft speed ``input_rpm`` the input side's inertia takes the torque of
    its own acceleration there (after the clutch opens at 42.2 s the sheet's input side swings on
    the drive shaft, 305 r/min at 42.4 s where the gear would turn it at 810, and speeds up while
    the vehicle slows: taken as turning with the wheel it made the brake 40 % too strong and the
    vehicle stop 0.1 s early)."""
    v = speed_kmh / 3.6
    w_input = None if input_rpm is None else np.asarray(input_rpm) / (60.0 / (2.0 * np.pi))
    brake = np.zeros(time_s.size)
    changes = time_s[np.flatnonzero(np.diff(gear_index) != 0)]  # the row before the new gear shows
    for k in range(time_s.size - 1):
        a = (v[k + 1] - v[k]) / (time_s[k + 1] - time_s[k])
        if a >= 0.0 or motor_drives[k] or np.any((changes <= time_s[k]) & (time_s[k] < changes + SHIFT_WINDOW_S)):
            continue
        acc_input = None if w_input is None else (w_input[k + 1] - w_input[k]) / (time_s[k + 1] - time_s[k])
        brake[k] = brake_for_deceleration_n(p, int(gear_index[k]), drive_nm[k], j_input[k], speed_kmh[k], a, acc_input)
    brake[(speed_kmh <= 0.0) & (time_s > 10.0)] = 5000.0  # holding at the end
    return brake


def _replay(model, plant, dt: float, x: np.ndarray, u: np.ndarray, ref, log: np.ndarray, change_at=None,
            governed=None, hold_to_change: bool = False) -> None:
    """Advance ``model``'s plant (:mod:`hdhils.plant.parallel` or ``.series``) row by row of the
    sheet, the inputs ramped over each 0.1 s; ``log`` gets a row per sheet row after its first.
    ``change_at[k]``: the fraction of the interval after row ``k`` at which its gear change or the
    clutch's falls (1: at its end, where the sheet shows it); the interval is then run in two parts,
    the gear and the clutch's stroke of row ``k + 1`` from there on (not ramped), or with
    ``hold_to_change`` (the series' events) row ``k``'s inputs held to there and ramped to row
    ``k + 1``'s over the rest. ``governed``
    (series): (engine record, first row, last row, speed): between the two rows the engine runs
    under its revolution control to that speed (:func:`hdhils.plant.series.advance_governed`), taking
    over bumpless from the sheet's torque at the first."""
    steps = int(round((ref.time_s[1] - ref.time_s[0]) / dt))
    pos = 1
    for k in range(ref.time_s.size - 1):
        first = steps if change_at is None else min(max(int(round(change_at[k] * steps)), 1), steps)
        if governed is not None and governed[1] <= k < governed[2]:
            engine, start, _, rev_ref_rpm = governed
            if k == start:
                es = governed_engine_state(engine, x[model.W_ENGINE] * model.RPM, u[k][model.IN_ENGINE_TQ], rev_ref_rpm)
            pos, status, done = model.advance_governed(plant, engine, es, x, u[k], u[k + 1], rev_ref_rpm, steps, steps,
                                                       log, pos)
        elif first < steps:
            if hold_to_change:  # the row's inputs held to the event, then ramped to the next row's
                before = after = u[k]
            else:  # the gear from the first part's last step, the clutch's stroke from the second's first
                before = u[k] + (u[k + 1] - u[k]) * first / steps
                before[model.IN_SHIFT] = u[k + 1][model.IN_SHIFT]
                before[model.IN_CLUTCH_PCT] = u[k][model.IN_CLUTCH_PCT]
                after = before.copy()
                after[model.IN_CLUTCH_PCT] = u[k + 1][model.IN_CLUTCH_PCT]
            _, status, done = model.advance(plant, x, u[k], before, first, steps, log, pos)
            model.check_status(status, ref.time_s[k] + done * dt)
            pos, status, more = model.advance(plant, x, after, u[k + 1], steps - first, steps - first, log, pos)
            done += more
        else:
            pos, status, done = model.advance(plant, x, u[k], u[k + 1], steps, steps, log, pos)
        model.check_status(status, ref.time_s[k] + done * dt)


def gear_change_fractions(ref, shift_speeds_kmh, gears) -> np.ndarray:
    """For each interval of the sheet, the fraction of it at which its gear change happened: where
    the sheet's vehicle speed, linear between the rows, crosses the reference ECU's threshold
    between the two gears (``shift_speeds_kmh`` between ``gears``: 20, 30, 40, 50 km/h, the
    thresholds Attached Sheet 3 shows, docs/parallel_model_notes.md); 1 for an interval without a
    change or whose speeds do not cross it. The sheet shows a gear in the row after its change
    (issue 26 cause 4: applied at that row, each upshift came 0.01-0.09 s late and the vehicle gained
    0.1-0.3 km/h driving on in the old gear)."""
    gear, v = ref["shift_p"], ref["Speed Out"]
    fraction = np.ones(gear.size - 1)
    for k in np.flatnonzero(np.diff(gear) != 0):
        a, b = (np.flatnonzero(gears == g) for g in (gear[k], gear[k + 1]))
        if a.size == 0 or b.size == 0 or abs(int(a[0]) - int(b[0])) != 1 or v[k + 1] == v[k]:
            continue
        f = (shift_speeds_kmh[min(int(a[0]), int(b[0]))] - v[k]) / (v[k + 1] - v[k])
        if 0.0 < f <= 1.0:
            fraction[k] = f
    return fraction


def series_replay_inputs(sp, ref) -> np.ndarray:
    """Inputs at each row of Attached Sheet 4 (rows x N_INPUT): the recorded engine, generator and
    motor torques; the brake reconstructed by the rule of the parallel replay (the force the
    plant's equation of motion needs besides the recorded motor torque and the running resistance
    to follow a recorded deceleration, never negative; holding at rest at the end)."""
    from hdhils.plant import series as S

    p = sp.drive
    n = ref.time_s.size
    u = np.zeros((n, S.N_INPUT))
    u[:, S.IN_ENGINE_TQ] = ref["EgDrive Tq"]
    u[:, S.IN_GEN_TQ] = ref["Gen_Tq Nm"]
    u[:, S.IN_MOTOR_TQ] = ref["Motor Tq"]
    t_m = ref["Motor Tq"] * sp.motor_num
    u[:, S.IN_BRAKE_N] = reconstructed_brake_n(p, ref.time_s, ref["Vehicle Speed"], t_m > 0.0, np.zeros(n, dtype=int),
                                               t_m, np.full(n, p.j_input))
    return u


def series_event_fractions(ref) -> np.ndarray:
    """For each interval of Attached Sheet 4, the fraction of it at which the engine's start or its
    firing happened (1 for the others), by the series reference ECU's rules: the generator starts
    cranking (its torque leaves 0) where the SOC, linear between the rows, falls through
    ``SOC_START_PCT`` (52 %: 52.06 -> 51.99 % at 17.3-17.4 s, at 0.86 of it), and the engine fires (its
    torque turns from motored to driving) where its speed rises through ``FIRE_RPM`` (500 r/min:
    480.7 -> 519.0 r/min at 18.1-18.2 s, at 0.50). Ramped from the row before, the cranking and the
    firing came early and the engine ran 14 and then 58 r/min ahead of the sheet (issue 26 cause 4)."""
    from hdhils.control.ecu_series import FIRE_RPM, SOC_START_PCT

    fraction = np.ones(ref.time_s.size - 1)
    gen, engine, soc, ne = ref["Gen_Tq Nm"], ref["EgDrive Tq"], ref["RESS SOC"], ref["Eng_Ne"]
    for k in range(fraction.size):
        if gen[k] == 0.0 != gen[k + 1] and soc[k] > SOC_START_PCT >= soc[k + 1]:
            fraction[k] = (soc[k] - SOC_START_PCT) / (soc[k] - soc[k + 1])
        elif engine[k] < 0.0 < engine[k + 1] and ne[k] < FIRE_RPM <= ne[k + 1]:
            fraction[k] = (FIRE_RPM - ne[k]) / (ne[k + 1] - ne[k])
    return fraction


def governed_engine_state(e, speed_rpm: float, torque_nm: float, rev_ref_rpm: float) -> np.ndarray:
    """The engine model's state taking over at ``torque_nm`` under the revolution control to
    ``rev_ref_rpm`` at ``speed_rpm``, bumpless: the delay block full of that torque, the
    controller's integral where its output is the throttle that gives it."""
    from hdhils.plant import engine as E

    es = E.engine_state(e)
    sb = E.speed_interval(e, speed_rpm)
    throttle = E.throttle_for_torque_pct(e, sb, torque_nm - float(np.interp(speed_rpm, e.speed_axis, e.accessory)))
    error = rev_ref_rpm - speed_rpm
    es[E.N_ENGINE_STATE:] = es[E.E_LAG] = torque_nm
    es[E.E_ASR_INT] = (throttle - e.asr_p * error) / e.asr_i
    es[E.E_ASR_ERR], es[E.E_ASR_REF] = error, rev_ref_rpm
    return es


def run_series_replay(ps=None, revolution_control: bool = True, constants: dict | None = None):
    """Replay Attached Sheet 4 on the series plant: (time, channels under the sheet's column names).
    ``revolution_control``: over ``SERIES_REVOLUTION_CONTROL_S`` the engine runs under its
    revolution control to the reference ECU's ``GENERATION_RPM`` (1500 r/min) instead of the sheet's
    engine torque (False: the sheet's torque throughout, open loop). ``constants``: the plant's
    options among them (``generator_inertia``, ``body_inertia_kgm2``, :mod:`hdhils.control.ecu_constants`)."""
    from hdhils.plant import series as S
    from hdhils.sim.series_sils import plant_options

    ps = ps or reference("series")
    ref = reference_results("series")
    sp = S.compile_series(ps, **plant_options(constants))
    u = series_replay_inputs(sp, ref)
    x = S.series_initial_state(sp, ref["RESS SOC"][0])
    x[S.V_TERMINAL] = ref["RESS Voltage"][0]
    log = np.zeros((ref.time_s.size, S.N_OUTPUT))
    S.initial_outputs(log[0], sp, x)
    governed = None
    if revolution_control:
        rows = [int(np.argmin(np.abs(ref.time_s - t))) for t in SERIES_REVOLUTION_CONTROL_S]
        governed = (compile_engine(ps), *rows, GENERATION_RPM)
    _replay(S, sp, sp.drive.dt, x, u, ref, log, series_event_fractions(ref), governed=governed, hold_to_change=True)
    return ref.time_s, {sheet: log[:, S.OUTPUTS.index(name)] for sheet, name in SERIES_SHEET_COLUMNS.items()}
