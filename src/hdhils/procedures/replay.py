"""Replay mode of the operation check: the plant driven by the commands recorded in the SILS
reference results, so that the plant's fidelity is seen apart from the ECU (Ch.1 §8).

Attached Sheet 3 records the engine and motor torques and the gear position every 0.1 s; the
replay ramps them linearly over each 0.1 s (200 steps of 0.5 ms). The sheet does not record the
clutch stroke or the brake force; they are reconstructed by these rules:

* clutch: engaged (100 %) from the first row at which the sheet's engine speed is within 30 r/min
  of the transmission input speed (motor speed / 2.88), 7.6 s, to the last, 42.2 s, the shifts
  between included (:func:`reconstructed_clutch`: the sheet's engine carries torque through them);
  open (0 %) before — the engine start (6.1-7.6 s) — and after, as the vehicle stops and the engine
  idles;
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
SOC 60 %, gear 2.
"""
from __future__ import annotations

# the verification items a replay feeds in from the sheet: their agreement is no check of the model
INPUT_ITEMS = {"parallel": ("motor torque", "engine torque"),
               "series": ("motor torque", "engine torque", "generator torque")}

import numpy as np

from hdhils.params import reference
from hdhils.plant import parallel as P
from hdhils.procedures.reference_results import reference_results
from hdhils.procedures.sils import SERIES_SHEET_COLUMNS, SHEET_COLUMNS

CLUTCH_SLIP_RPM = 30.0
SHIFT_WINDOW_S = 1.0  # no brake reconstructed this long after a gear change


def brake_for_deceleration_n(p: P.DrivelineParams, k: int, drive_nm: float, j_input: float, speed_kmh: float,
                             accel_m_s2: float) -> float:
    """The brake force [N] at the tyres that the plant's equation of motion needs, besides the
    torque ``drive_nm`` at the transmission input (gear index ``k``) and the running resistance,
    to decelerate at ``accel_m_s2``; never negative. ``j_input`` is the inertia turning with the
    input shaft."""
    ratio = p.ratio[k]
    eff = p.tm_eff[k] * p.diff_eff
    e = eff if drive_nm >= 0 else 1.0 / eff
    j_wheel_side = p.j_wheel + p.j_diff + p.gear_j[k] * p.nf ** 2 + ratio * ratio * e * j_input
    resist = (p.la + p.lb * speed_kmh + p.lc * speed_kmh ** 2) * p.g * p.rd + p.cf1 * speed_kmh / 3.6 / p.rd
    t_brake = P.through_gear(drive_nm, ratio, eff) - resist - j_wheel_side * accel_m_s2 / p.rd
    return max(t_brake, 0.0) / p.rd


def parallel_replay_inputs(p: P.DrivelineParams, ref) -> np.ndarray:
    """Inputs at each row of the sheet (rows x N_INPUT), clutch and brake reconstructed."""
    n = ref.time_s.size
    u = np.zeros((n, P.N_INPUT))
    u[:, P.IN_ENGINE_TQ] = ref["Eng Tq"]
    u[:, P.IN_MOTOR_TQ] = ref["Motor Tq"]
    u[:, P.IN_SHIFT] = ref["shift_p"]
    engaged = reconstructed_clutch(ref["Ne_rpm Out"], ref["Motor Rev"] / p.motor_ratio)
    u[:, P.IN_CLUTCH_PCT] = np.where(engaged, 100.0, 0.0)
    u[:, P.IN_MOTOR_CLUTCH_PCT] = 100.0  # Sheet 1 has no motor clutch (Table 4's Clutch_position 0)
    drive = np.where(engaged, ref["Eng Tq"], 0.0) + np.array([P.motor_at_input(t, p.motor_ratio, p.reduce_eff)
                                                              for t in ref["Motor Tq"]])
    gears = np.array([int(np.flatnonzero(p.shift_axis == s)[0]) for s in ref["shift_p"]])
    u[:, P.IN_BRAKE_N] = reconstructed_brake_n(p, ref.time_s, ref["Speed Out"], ref["Motor Tq"] > 0.0, gears, drive,
                                               p.j_input + np.where(engaged, p.j_engine, 0.0))
    return u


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


def run_parallel_replay(ps=None):
    """Replay Attached Sheet 3 on the plant: (time, channels under the sheet's column names)."""
    ps = ps or reference("parallel")
    ref = reference_results("parallel")
    plant = P.compile_parallel(ps)
    p = plant.drive
    u = parallel_replay_inputs(p, ref)
    x = P.initial_state(plant, ref["RESS SOC"][0], ref["shift_p"][0])
    x[P.V_TERMINAL] = ref["RESS Voltage"][0]
    log = np.zeros((ref.time_s.size, P.N_OUTPUT))
    P.initial_outputs(log[0], plant, x, ref["shift_p"][0])
    _replay(P, plant, p.dt, x, u, ref, log)
    return ref.time_s, {sheet: log[:, P.OUTPUTS.index(name)] for sheet, name in SHEET_COLUMNS.items()}


def reconstructed_brake_n(p: P.DrivelineParams, time_s, speed_kmh, motor_drives, gear_index, drive_nm,
                          j_input) -> np.ndarray:
    """The brake of both replays at each row (the rule of the module docstring): where the sheet
    decelerates while the motor does not drive, the force :func:`brake_for_deceleration_n` gives
    for the row's gear index, drive torque at the transmission input and input-side inertia, but
    none within ``SHIFT_WINDOW_S`` after a gear change; 5000 N holding the vehicle at rest after 10 s."""
    v = speed_kmh / 3.6
    brake = np.zeros(time_s.size)
    changes = time_s[np.flatnonzero(np.diff(gear_index) != 0)]  # the row before the new gear shows
    for k in range(time_s.size - 1):
        a = (v[k + 1] - v[k]) / (time_s[k + 1] - time_s[k])
        if a >= 0.0 or motor_drives[k] or np.any((changes <= time_s[k]) & (time_s[k] < changes + SHIFT_WINDOW_S)):
            continue
        brake[k] = brake_for_deceleration_n(p, int(gear_index[k]), drive_nm[k], j_input[k], speed_kmh[k], a)
    brake[(speed_kmh <= 0.0) & (time_s > 10.0)] = 5000.0  # holding at the end
    return brake


def _replay(model, plant, dt: float, x: np.ndarray, u: np.ndarray, ref, log: np.ndarray) -> None:
    """Advance ``model``'s plant (:mod:`hdhils.plant.parallel` or ``.series``) row by row of the
    sheet, the inputs ramped over each 0.1 s; ``log`` gets a row per sheet row after its first."""
    steps = int(round((ref.time_s[1] - ref.time_s[0]) / dt))
    pos = 1
    for k in range(ref.time_s.size - 1):
        pos, status, done = model.advance(plant, x, u[k], u[k + 1], steps, steps, log, pos)
        model.check_status(status, ref.time_s[k] + done * dt)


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


def run_series_replay(ps=None):
    """Replay Attached Sheet 4 on the series plant: (time, channels under the sheet's column names)."""
    from hdhils.plant import series as S

    ps = ps or reference("series")
    ref = reference_results("series")
    sp = S.compile_series(ps)
    u = series_replay_inputs(sp, ref)
    x = S.series_initial_state(sp, ref["RESS SOC"][0])
    x[S.V_TERMINAL] = ref["RESS Voltage"][0]
    log = np.zeros((ref.time_s.size, S.N_OUTPUT))
    S.initial_outputs(log[0], sp, x)
    _replay(S, sp, sp.drive.dt, x, u, ref, log)
    return ref.time_s, {sheet: log[:, S.OUTPUTS.index(name)] for sheet, name in SERIES_SHEET_COLUMNS.items()}
