"""Power train and electric storage shared by the parallel and series HEV models for approval
(Kokujikan No. 281, Ch.1 §6-3, §6-4), stepped at a fixed ``stepsize``.

The bodies:

* A, the engine: inertia ``j_engine``, drag ``cf5``. In the parallel model the clutch joins it
  to B; in the series model the clutch stays open and A is the engine-generator (the generator's
  reaction arrives as part of the torque on A);
* B, the transmission input side, turning with the motor (x ``motor_ratio``);
* with a motor clutch (``motor_clutch``, Table 2's ``Clutch_position`` 1), M, the motor with its
  speed-up gear (``j_motor`` at the input shaft's speed), joined to B by that clutch and part of B
  while it is locked;
* D, the transmission output and differential, at wheel speed;
* W, the wheels and vehicle body: ``j_wheel``;
* with the propeller shaft (``k_propeller``, ``c_propeller``: ``k2``, ``c2`` of §10-8), D splits into
  G, the transmission's output (``gear_j``), and D, the differential (``j_diff``), joined by the
  shaft at the propeller's speed; the differential's efficiency then acts at that joint.

The clutch joins A and B with a capacity ``clutch_pct / 100 * clutch_max_nm``, rigidly while it
is locked or, with the clutch torsion spring (``k4``, ``c4``, §10-8), through the spring; with a
fluid coupling the pump and turbine torques act between A and B and the friction coupling is the
lock-up clutch (:mod:`hdhils.plant.fluid_coupling`). The motor clutch joins M and B with a
capacity ``motor_clutch_pct / 100 * motor_clutch_max_nm`` at the input shaft. The gear joins B
and D with the ratio n x nf (n = 1 / ``gear_rate``), efficiency ``tm_eff * diff_eff`` (applied to
the torque the gear carries, divided when the wheel drives the input side), and synchronises a
new gear with the capacity ``sync_nm``. Each friction coupling is locked or slips (friction
torque at its capacity, against the slip); a slipping coupling locks when its slip changes sign.
The drive shaft joins D and W as a spring-damper (``k1``, ``c1``, Ch.1 §10-8). At rest the wheel
is held while the shaft torque does not exceed the static friction ``SEISHI_masatu_tq`` plus the
brake. Running resistance: the Attached Sheets' load formula (la + lb V + lc V^2) g plus
m g sin(theta) (§6-4 (1); :mod:`hdhils.plant.vehicle`).

Storage (§6-3): the battery current is the one that gives the electric load at the terminals
(P = (Vo - Ri I) I, accessories included), SOC by coulomb count (:mod:`hdhils.plant.battery`);
or the capacitor (:mod:`hdhils.plant.capacitor`).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hdhils.kernel import inlined, record

from hdhils.errors import HdhilsError
from hdhils.maps import CLAMP, along, bracket
from hdhils.plant.battery import current_for_power_a, soc_step_pct, terminal_voltage_v
from hdhils.plant.capacitor import SOC_READINGS, capacitor_maps, energy_soc_pct, open_voltage_by_energy_v
from hdhils.plant.fluid_coupling import coupling_torques_nm
from hdhils.plant.shaft import shaft_torque_nm
from hdhils.plant.vehicle import gradient_sine, sheet_load_n

RPM = 60.0 / (2.0 * math.pi)  # (r/min) / (rad/s)


class DrivelineParams(NamedTuple):
    dt: float
    g: float
    mass_kg: float
    rd: float
    la: float
    lb: float
    lc: float
    static_friction_nm: float
    cf1: float
    j_engine: float
    cf5: float
    j_input: float
    j_wheel: float
    j_diff: float
    k_drive_shaft: float
    c_drive_shaft: float
    nf: float
    diff_eff: float
    shift_axis: np.ndarray
    gear_rate: np.ndarray
    ratio: np.ndarray  # input speed / wheel speed per gear, nf / gear_rate (0 in neutral)
    gear_j: np.ndarray
    tm_eff: np.ndarray
    motor_ratio: float
    reduce_eff: float
    clutch_max_nm: float
    sync_nm: float
    k_clutch_spring: float  # clutch torsion spring k4, c4 (Ch.1 §10-8); 0: A and B rigid while locked
    c_clutch_spring: float
    # fluid coupling (F_coup_on, :mod:`hdhils.plant.fluid_coupling`): the coupling between A and B is
    # then the pump and turbine plus the lock-up clutch (capacity lockup_max_nm at a 100 % stroke)
    coupling: bool
    lockup_max_nm: float
    coupling_e: np.ndarray
    coupling_capacity: np.ndarray
    torque_ratio_e: np.ndarray
    torque_ratio: np.ndarray
    # the propeller shaft (k2, c2 at the propeller's speed, Ch.1 §10-8) between the transmission's
    # output and the differential; 0: the two turn as one body
    k_propeller: float = 0.0
    c_propeller: float = 0.0
    # the motor clutch between the motor's speed-up gear and the input shaft (Table 2 Motor_CL,
    # Clutch_position): capacity at the input shaft at a 100 % stroke, and the inertia it separates
    # from B (part of j_input); no clutch: the motor is always part of B
    motor_clutch: bool = False
    motor_clutch_max_nm: float = 0.0
    j_motor: float = 0.0


# the propeller shaft (k2, c2) of Ch.1 §10-8 between the transmission and the differential, in both
# models: on, as the paragraph prescribes; the replay of Attached Sheet 3 moves by < 0.003 either way
# (docs/parallel_model_notes.md)
PROPELLER_SHAFT = True


def propeller_shaft_fields(ps, propeller_shaft: bool) -> dict:
    """The record's propeller-shaft fields: the set's ``k2``, ``c2``, or none (one body)."""
    return dict(k_propeller=float(ps["k2"]), c_propeller=float(ps["c2"])) if propeller_shaft else {}


# the fields above for a rigid clutch and no fluid coupling
NO_COUPLING = dict(k_clutch_spring=0.0, c_clutch_spring=0.0, coupling=False, lockup_max_nm=0.0,
                   coupling_e=np.array([0.0, 1.0]), coupling_capacity=np.zeros(2), torque_ratio_e=np.array([0.0, 1.0]),
                   torque_ratio=np.ones(2))


class StorageParams(NamedTuple):
    """The electric storage device (Ch.1 §6-3; same names in Sheets 1 and 2): the battery's maps, or
    the capacitor read as a battery (:mod:`hdhils.plant.capacitor`), and the accessories' currents."""
    dt: float
    soc_axis: np.ndarray
    ov_dis: np.ndarray
    ov_ch: np.ndarray
    r_dis: np.ndarray
    r_ch: np.ndarray
    capacity_ah: float
    acc_v_axis: np.ndarray
    acc_current_a: np.ndarray
    max_charge_v: float  # terminal voltage limit while charging (cap_max_vol_ch; inf for the battery)
    energy_soc: bool  # the capacitor's "energy" SOC reading: Vo = cap_max_v sqrt(SOC / 100)
    cap_f: float
    cap_max_v: float
    any_accessory_current: bool = True  # False: the accessories draw 0 A at every voltage (not read)


RESS = ("battery", "capacitor")  # RESS_change 0 / 1 (Table 4)


def overall_ratios(nf: float, gear_rate: np.ndarray) -> np.ndarray:
    """Input speed / wheel speed for each gear, nf / gear_rate; 0 for a neutral (gear_rate 0)."""
    rate = np.asarray(gear_rate, dtype=np.float64)
    return np.where(rate > 0.0, nf / np.where(rate > 0.0, rate, 1.0), 0.0)


def compile_storage(ps, ress: str = "battery", capacitor_soc: str = "voltage",
                    accessories: tuple[bool, bool] = (True, True)) -> StorageParams:
    """The storage record for the switch settings of Table 4: ``ress`` (``RESS_change``) the battery
    or the capacitor (with its SOC reading, :mod:`hdhils.plant.capacitor`), ``accessories`` the
    switches ``Accessory1_ON``, ``Accessory2_ON``."""
    if ress not in RESS:
        raise HdhilsError(f"RESS_change: expected one of {', '.join(RESS)}, found {ress!r}")
    if capacitor_soc not in SOC_READINGS:
        raise HdhilsError(f"capacitor SOC reading: expected one of {', '.join(SOC_READINGS)}, found {capacitor_soc!r}")
    a = lambda name: np.ascontiguousarray(ps[name], dtype=np.float64)  # noqa: E731
    acc = a("curr_accessory1") * accessories[0] + a("curr_accessory2") * accessories[1]
    drawn = bool(np.any(acc != 0.0))  # Attached Sheet 1's are 0 A: the step skips their look-up
    if ress == "capacitor":
        c = capacitor_maps(ps)
        return record(StorageParams,
                      ps["stepsize"], c["soc_axis"], c["ov_dis"], c["ov_ch"], c["r_dis"], c["r_ch"],
                      c["capacity_ah"], a("vol_accessory"), acc, float(ps["cap_max_vol_ch"]),
                      capacitor_soc == "energy", float(ps["capacity"]), float(ps["cap_max_vol"]), drawn)
    return record(StorageParams,
                  ps["stepsize"], a("SOC"), a("disch_open_voltage"), a("ch_open_voltage"),
                  a("disch_inside_resi"), a("ch_inside_resi"), ps["batt_capacity"], a("vol_accessory"), acc,
                  math.inf, False, 0.0, 0.0, drawn)


def initial_soc_pct(ps, ress: str = "battery") -> float:
    """The set's initial SOC of the storage device: ``initial_batt_capacity`` or ``initial_capa_capacity``."""
    return float(ps["initial_capa_capacity"] if ress == "capacitor" else ps["initial_batt_capacity"])


def check_initial_soc(soc_pct: float) -> None:
    if not 0.0 <= soc_pct <= 100.0:
        raise HdhilsError(f"initial SOC: expected 0-100 %, found {soc_pct:g}")


def open_voltage_v(b: StorageParams, soc_pct: float) -> float:
    """The open voltage at ``soc_pct`` (discharge map), for the state at rest."""
    if b.energy_soc:
        return open_voltage_by_energy_v(soc_pct, b.cap_max_v)
    return float(np.interp(soc_pct, b.soc_axis, b.ov_dis))


# The kernel's records are split by component because every array of a record passed to an inlined
# function is reference-counted at the call (an atomic increment and decrement each): passing the
# whole power train's record to the mechanics and to the battery cost the parallel step 420 ns more
# (benchmarks/plant_step.py: 810 -> 420 ns once split). Pass a function only the record it reads.

# ---- state: one float64 vector
# (the last three hold the step's wheel acceleration, running resistance and the torque the clutch
# takes from the engine, for the outputs: a tuple returned from an inlined function costs the kernel
# ~15 % of its speed)
# STORAGE_LIMITED_S counts the time the storage spent at a limit (the battery's maximum power, the
# capacitor's charging voltage)
W_ENGINE, W_INPUT, W_WHEEL, SOC, V_TERMINAL, CLUTCH_LOCKED, GEAR_LOCKED, GEAR_PREV, DISTANCE_M, AH_OUT, \
    W_DIFF, TWIST_DRIVE_SHAFT, ACC_WHEEL, RESIST_N, CLUTCH_NM, STORAGE_LIMITED_S, TWIST_CLUTCH, W_GEAR_OUT, \
    TWIST_PROPELLER, W_MOTOR, MOTOR_CLUTCH_LOCKED, GEAR_INDEX, N_STATE = range(23)
STATE_COMPONENTS = ("engine speed", "transmission input speed", "vehicle (wheel) speed", "storage SOC",
                    "storage voltage", "clutch", "gear", "gear", "vehicle distance", "storage coulomb count",
                    "differential speed", "drive shaft twist", "vehicle acceleration", "running resistance",
                    "clutch torque", "storage limit time", "clutch spring twist", "transmission output speed",
                    "propeller shaft twist", "motor speed", "motor clutch", "gear")


def initial_state(b: StorageParams, soc_pct: float, shift_p: float) -> np.ndarray:
    """At rest in ``shift_p``, SOC ``soc_pct``, terminal voltage the open voltage."""
    x = np.zeros(N_STATE)
    x[SOC] = soc_pct
    x[V_TERMINAL] = open_voltage_v(b, soc_pct)
    x[GEAR_PREV] = shift_p
    x[GEAR_INDEX] = -1.0  # not yet looked up
    x[GEAR_LOCKED] = 1.0
    x[MOTOR_CLUTCH_LOCKED] = 1.0
    return x


def roll(p: DrivelineParams, x: np.ndarray, k: int, speed_kmh: float, grade_pct: float) -> None:
    """Set ``x`` rolling at ``speed_kmh`` in gear index ``k``: wheel, differential and input at
    their speeds, the drive shaft (and the propeller shaft) twisted by the running resistance there."""
    w_wheel = speed_kmh / 3.6 / p.rd
    x[W_WHEEL] = x[W_DIFF] = x[W_GEAR_OUT] = w_wheel
    x[W_INPUT] = x[W_MOTOR] = w_wheel * p.ratio[k]
    resist_nm = sheet_load_n(speed_kmh, p.la, p.lb, p.lc, p.mass_kg, gradient_sine(grade_pct), p.g) * p.rd \
        + p.cf1 * w_wheel
    x[TWIST_DRIVE_SHAFT] = resist_nm / p.k_drive_shaft
    if p.k_propeller > 0.0:  # the propeller's torque is the wheel's over nf and the differential's efficiency
        x[TWIST_PROPELLER] = resist_nm / p.diff_eff / (p.k_propeller * p.nf * p.nf)


@inlined
def through_gear(torque, ratio, eff):
    """Torque at the wheel side of a gear carrying ``torque`` on its input side."""
    return ratio * torque * (eff if torque >= 0.0 else 1.0 / eff)


@inlined
def motor_at_input(t_m, motor_ratio, reduce_eff):
    """Motor torque as the transmission input sees it, through the speed-up gear and its losses."""
    return t_m * motor_ratio * (reduce_eff if t_m >= 0.0 else 1.0 / reduce_eff)


@inlined
def friction_nm(capacity_nm, way):
    """A slipping coupling's friction torque: its capacity, turned the way ``way`` (its slip, or at a
    breakaway the torque it could not carry) points; none without a direction."""
    return capacity_nm if way > 0.0 else -capacity_nm if way < 0.0 else 0.0


@inlined
def gear_index(axis, shift):
    for k in range(axis.shape[0]):
        if axis[k] == shift:
            return k
    return -1


@inlined
def gear_of(axis, x, shift):
    """:func:`gear_index` of ``shift``, the last step's while the gear stays (``x[GEAR_INDEX]``, kept
    by the plant's step): the search of the axis, twice a step, was ~2 % of a closed-loop step."""
    if shift == x[GEAR_PREV] and x[GEAR_INDEX] >= 0.0:
        return int(x[GEAR_INDEX])
    return gear_index(axis, shift)


@inlined
def mechanics_step(p, x, t_e, t_m, k, clutch_pct, brake_n, slope_pct, motor_clutch_pct):
    """One step of the bodies for the torque ``t_e`` on A and the motor torque ``t_m`` in gear
    index ``k`` (``motor_clutch_pct``: the motor clutch's stroke, unread without one); the wheel
    acceleration [rad/s2] and the running resistance [N] go to ``x[ACC_WHEEL]``, ``x[RESIST_N]``.
    Returns 0, or 1 + the index of the first speed that became NaN or Inf (the step is then void).
    The torque the clutch (and the fluid coupling's pump) takes from the engine goes to
    ``x[CLUTCH_NM]``. With a fluid coupling (``p.coupling``) ``clutch_pct`` is the lock-up
    clutch's stroke and the transmission clutch behind the turbine stays closed."""
    dt = p.dt
    ratio = p.ratio[k]
    w_a, w_b, w_d, w_w, w_m = x[W_ENGINE], x[W_INPUT], x[W_DIFF], x[W_WHEEL], x[W_MOTOR]
    j_a, j_w = p.j_engine, p.j_wheel
    nf2 = p.nf * p.nf
    # G, the body the gear drives: the transmission's output with the differential, or (with the
    # propeller shaft, in a gear with an output inertia) the output alone; all at wheel speed
    propeller = p.k_propeller > 0.0 and p.gear_j[k] > 0.0
    if propeller:
        w_g, j_g, eff = x[W_GEAR_OUT], p.gear_j[k] * nf2, p.tm_eff[k]
    else:
        w_g, j_g, eff = w_d, p.j_diff + p.gear_j[k] * nf2, p.tm_eff[k] * p.diff_eff

    # external torques on each body; the drive shaft (Ch.1 §10-8) joins the differential D and the wheel W
    ta = t_e - p.cf5 * w_a
    t_motor = motor_at_input(t_m, p.motor_ratio, p.reduce_eff)
    t_pump = t_turbine = 0.0
    if p.coupling:  # the pump loads the engine, the turbine drives the input side
        t_pump, t_turbine = coupling_torques_nm(p.coupling_e, p.coupling_capacity, p.torque_ratio_e, p.torque_ratio,
                                                w_a * RPM, w_b * RPM)
        ta -= t_pump
    t_shaft = shaft_torque_nm(x[TWIST_DRIVE_SHAFT], w_d, w_w, p.k_drive_shaft, p.c_drive_shaft)
    # the torque leaving G at the wheel's speed: the propeller's (x nf; its twist at wheel speed is
    # the propeller's / nf, so k and c scale by nf^2), or the drive shaft's
    t_out = t_shaft
    acc_d = 0.0
    if propeller:
        # the light differential (j2) between the two shafts is stepped implicitly (backward Euler):
        # the shafts' torques on it are those at the step's end, with their twists advanced by its
        # new speed, and both shafts pass those torques on to G and W. Explicit, its mode is unstable
        # at 0.5 ms (~300 Hz with Attached Sheet 1's k2, c2, c1: the replay of Attached Sheet 3
        # diverged within 2 s of 6th gear; ~1 kHz with Attached Sheet 2's k2).
        k_out, c_out = p.k_propeller * nf2, p.c_propeller * nf2
        t_out = shaft_torque_nm(x[TWIST_PROPELLER], w_g, w_d, k_out, c_out) + k_out * dt * (w_g - w_d)
        t_shaft += p.k_drive_shaft * dt * (w_d - w_w)
        e_d = p.diff_eff if t_out >= 0.0 else 1.0 / p.diff_eff
        stiff_out, stiff_shaft = c_out + k_out * dt, p.c_drive_shaft + p.k_drive_shaft * dt
        acc_d = (e_d * t_out - t_shaft) / (p.j_diff + dt * (e_d * stiff_out + stiff_shaft))
        t_out -= stiff_out * acc_d * dt
        t_shaft += stiff_shaft * acc_d * dt
    v_kmh = w_w * p.rd * 3.6
    resist_n = sheet_load_n(v_kmh, p.la, p.lb, p.lc, p.mass_kg, gradient_sine(slope_pct), p.g)
    t_resist = resist_n * p.rd + p.cf1 * w_w
    t_brake = brake_n * p.rd
    cap_cl = clutch_pct / 100.0 * (p.lockup_max_nm if p.coupling else p.clutch_max_nm)
    gear_open = ratio == 0.0

    clutch_locked = x[CLUTCH_LOCKED] > 0.5 and cap_cl > 0.0
    # the motor clutch: without one, or locked, M is part of B; slipping, it carries its capacity
    cap_mc = motor_clutch_pct / 100.0 * p.motor_clutch_max_nm
    motor_locked = not p.motor_clutch or (x[MOTOR_CLUTCH_LOCKED] > 0.5 and cap_mc > 0.0)
    t_mc = friction_nm(cap_mc, w_m - w_b)
    gear_locked = x[GEAR_LOCKED] > 0.5 and not gear_open
    # torques the friction couplings carry while slipping (against the slip)
    t_cl = friction_nm(cap_cl, w_a - w_b)
    slip_g = w_b - ratio * w_g
    t_g = 0.0 if gear_open else friction_nm(p.sync_nm, slip_g)
    # with the clutch torsion spring (k4, c4) a locked clutch joins A and B through the spring; it
    # slips when the spring's torque exceeds its capacity
    spring = p.k_clutch_spring > 0.0
    t_spring = shaft_torque_nm(x[TWIST_CLUTCH], w_a, w_b, p.k_clutch_spring, p.c_clutch_spring)
    if spring and clutch_locked and abs(t_spring) > cap_cl:
        clutch_locked = False  # it breaks loose the way the spring pulls
        t_cl = friction_nm(cap_cl, t_spring)
    t_ab = t_spring if clutch_locked else t_cl  # (with the spring) the torque from A into B

    for _ in range(3):  # a locked clutch that cannot hold is re-solved slipping (each clutch once)
        tb = (t_motor if motor_locked else t_mc) + t_turbine
        j_b = p.j_input if motor_locked else p.j_input - p.j_motor
        if spring:
            drive, j_in = t_ab + tb, j_b
        else:
            drive = (ta if clutch_locked else t_cl) + tb  # torque into the input side from A and the motor
            j_in = j_b + (j_a if clutch_locked else 0.0)
        if gear_locked:
            # the gear carries drive - j_in acc_b from the input side; G gets ratio e times that,
            # e = eff when it is positive, 1 / eff when the wheel drives the input side
            e = eff
            acc_g = (ratio * e * drive - t_out) / (j_g + ratio * ratio * e * j_in)
            if drive - j_in * ratio * acc_g < 0.0:
                e = 1.0 / eff
                acc_g = (ratio * e * drive - t_out) / (j_g + ratio * ratio * e * j_in)
            acc_b = ratio * acc_g
        else:
            acc_b = (drive - t_g) / j_in
            acc_g = (through_gear(t_g, ratio, eff) - t_out) / j_g
        if p.motor_clutch and motor_locked and abs(t_motor - p.j_motor * acc_b) > cap_mc:
            motor_locked = False  # it breaks loose, slipping the way the torque it could not carry turns
            t_mc = friction_nm(cap_mc, t_motor - p.j_motor * acc_b)
            continue
        if spring:
            acc_a = (ta - t_ab) / j_a
            break
        acc_a = acc_b if clutch_locked else (ta - t_cl) / j_a
        if clutch_locked and abs(ta - j_a * acc_a) > cap_cl:
            clutch_locked = False  # it breaks loose the way the torque it could not carry turns
            t_cl = friction_nm(cap_cl, ta - j_a * acc_a)
            continue
        break
    clutch_was_locked = clutch_locked  # during this step (for the clutch torque)

    # the wheel: the shaft drives it against the running resistance and the brake; at rest it is held
    # while the shaft torque is within the static friction plus the brake
    acc_w = (t_shaft - t_resist - t_brake) / j_w
    held = w_w <= 0.0 and t_shaft <= p.static_friction_nm + t_brake
    if held:
        acc_w = 0.0

    w_a_new = max(w_a + acc_a * dt, 0.0)
    w_b_new = w_b + acc_b * dt
    w_m_new = w_m if motor_locked else w_m + (t_motor - t_mc) / p.j_motor * dt
    w_g_new = w_g + acc_g * dt
    w_d_new = w_d + acc_d * dt if propeller else w_g_new
    w_w_new = max(w_w + acc_w * dt, 0.0)
    if gear_locked:
        w_b_new = ratio * w_g_new
    if clutch_locked and not spring:
        if w_b_new < 0.0:  # the engine cannot turn backwards: the clutch slips instead
            clutch_locked = False
            w_a_new = 0.0
        else:
            w_a_new = w_b_new
    # slipping couplings lock when their slip ends: it turns against the friction torque (at a
    # breakaway the slip starts from 0, the way the friction torque turns)
    if not clutch_locked and cap_cl > 0.0 and t_cl * (w_a_new - w_b_new) <= 0.0:
        if spring:
            pass  # the spring takes up the slip's end
        elif gear_locked:
            w_a_new = w_b_new
        else:
            w_a_new = w_b_new = (j_a * w_a_new + j_b * w_b_new) / (j_a + j_b)
        clutch_locked = True
    if not gear_locked and not gear_open and (w_b - ratio * w_g) * (w_b_new - ratio * w_g_new) <= 0.0:
        w_b_new = ratio * w_g_new
        if clutch_locked and not spring:
            w_a_new = w_b_new
        gear_locked = True
    if motor_locked:
        w_m_new = w_b_new
    elif cap_mc > 0.0 and t_mc * (w_m_new - w_b_new) <= 0.0:  # its slip ended within the step
        w_m_new = w_b_new
        motor_locked = True
    if spring:  # locked, the spring winds by the slip; slipping, it carries the friction torque
        x[TWIST_CLUTCH] = x[TWIST_CLUTCH] + (w_a_new - w_b_new) * dt if clutch_was_locked else \
            t_cl / p.k_clutch_spring
    # at rest the driveline stops with the wheel (issue 26 cause 3): Attached Sheet 3's motor speed
    # falls from 820 r/min to 0 within about 25 ms of the stop at 43.3 s (its -5.92 Nm there is the
    # regenerative torque at 15 r/min behind tcm1 from the -65.5 Nm of 43.2 s), where a drive shaft of
    # k1 = 5000 Nm/rad twisted 0.7 rad by the regeneration would fling the input side round several
    # turns on release. Held, the shafts carry what the drive puts through the gear at rest, while
    # that is within the wheel's hold; not with the engine joined (the clutch locked)
    if held and not clutch_locked:
        t_at_gear = through_gear(drive if gear_locked else t_g, ratio, eff)
        t_at_wheel = through_gear(t_at_gear, 1.0, p.diff_eff) if propeller else t_at_gear  # through the differential
        if t_at_wheel <= p.static_friction_nm + t_brake:
            if propeller:
                x[TWIST_PROPELLER] = t_at_gear / (p.k_propeller * nf2)
            x[TWIST_DRIVE_SHAFT] = t_at_wheel / p.k_drive_shaft
            w_g_new = w_d_new = 0.0
            if gear_locked:
                w_b_new = 0.0
                if motor_locked:
                    w_m_new = 0.0
    for j, w_new in ((W_ENGINE, w_a_new), (W_INPUT, w_b_new), (W_GEAR_OUT, w_g_new), (W_DIFF, w_d_new),
                     (W_WHEEL, w_w_new), (W_MOTOR, w_m_new)):
        if not math.isfinite(w_new):
            return 1 + j
    x[TWIST_DRIVE_SHAFT] += (w_d_new - w_w_new) * dt
    # in neutral (no output inertia) the output turns with the differential and the shaft unwinds
    x[TWIST_PROPELLER] = x[TWIST_PROPELLER] + (w_g_new - w_d_new) * dt if propeller else 0.0
    x[W_ENGINE], x[W_INPUT], x[W_GEAR_OUT], x[W_DIFF], x[W_WHEEL] = w_a_new, w_b_new, w_g_new, w_d_new, w_w_new
    x[W_MOTOR] = w_m_new
    x[CLUTCH_LOCKED] = 1.0 if clutch_locked else 0.0
    x[MOTOR_CLUTCH_LOCKED] = 1.0 if motor_locked else 0.0
    x[GEAR_LOCKED] = 1.0 if gear_locked else 0.0
    x[DISTANCE_M] += w_w_new * p.rd * dt
    x[ACC_WHEEL] = acc_w
    x[RESIST_N] = resist_n
    x[CLUTCH_NM] = (t_ab if spring else ta - j_a * acc_a if clutch_was_locked else t_cl) + t_pump
    return 0


@inlined
def storage_step(b, x, load_w):
    """One step of the storage device for the electric load ``load_w`` [W, discharge > 0] plus the
    accessories at the present voltage (Ch.1 §6-3); returns the current [A]. Beyond the battery's
    largest power, or above the capacitor's charging voltage, the current is limited and the step
    counted in ``x[STORAGE_LIMITED_S]``."""
    volt = x[V_TERMINAL]
    p_batt = load_w + along(b.acc_current_a, bracket(b.acc_v_axis, volt, CLAMP)) * volt if b.any_accessory_current \
        else load_w
    soc = x[SOC]
    sb = bracket(b.soc_axis, soc, CLAMP)  # one interval for the open voltage and the resistance
    if p_batt >= 0.0:
        vo, ri = along(b.ov_dis, sb), along(b.r_dis, sb)
    else:
        vo, ri = along(b.ov_ch, sb), along(b.r_ch, sb)
    if b.energy_soc:
        vo = open_voltage_by_energy_v(soc, b.cap_max_v)
    current, limited = current_for_power_a(p_batt, vo, ri)
    if ri > 0.0 and vo - ri * current > b.max_charge_v:
        current = (vo - b.max_charge_v) / ri  # charging held at the voltage limit
        limited = True
    x[V_TERMINAL] = terminal_voltage_v(vo, ri, current)
    if b.energy_soc:
        x[SOC] = energy_soc_pct(vo - current * b.dt / b.cap_f, b.cap_max_v)
    else:
        x[SOC] = soc_step_pct(soc, current, b.dt, b.capacity_ah)
    x[AH_OUT] += current * b.dt / 3600.0
    if limited:
        x[STORAGE_LIMITED_S] += b.dt
    return current


@inlined
def state_status(x, n):
    """0, or 1 + the index of the first of ``x[:n]`` that is NaN or Inf, ``n + 1`` when the SOC
    left 0-100 %, ``n + 2`` when the terminal voltage fell to 0 V (an empty capacitor; a run beyond
    either means nothing)."""
    for j in range(n):
        if not math.isfinite(x[j]):
            return j + 1
    if x[SOC] < 0.0 or x[SOC] > 100.0:
        return 1 + n
    if x[V_TERMINAL] <= 0.0:
        return 2 + n
    return 0


def status_error(status: int, time_s: float, components: tuple[str, ...]):
    """The error for a non-zero step status (see :func:`state_status`), or None for 0."""
    if not status:
        return None
    if status == 1 + len(components):
        return HdhilsError(f"simulation stopped at t = {time_s:.4f} s: the storage SOC left 0-100 %")
    if status == 2 + len(components):
        return HdhilsError(f"simulation stopped at t = {time_s:.4f} s: the storage's terminal voltage fell to 0 V")
    return HdhilsError(f"simulation stopped at t = {time_s:.4f} s: the {components[status - 1]} state "
                       f"became NaN or Inf")
