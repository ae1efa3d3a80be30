"""The typed schema of the HEV models' parameter sets (Kokujikan No. 281, Ch.1 §6, §10).

Every variable of Attached Sheet 1 (parallel) and Attached Sheet 2 (series) has a spec here:
its Attached-Sheet name, the component group it belongs to, its kind (integer, real, axis, or
table over named axes), its unit, its meaning, and the physical range it must lie in. The
order of each model's list is the order of the Attached Sheet (set file, then map file).

Units are those of the Attached Sheets (r/min, %, Nm, kgf ...), because the sheets are the
interface engineers hold parameter files against; the plant converts to SI when it compiles.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MODELS = ("parallel", "series")
GROUPS = ("control", "vehicle", "driveline", "engine", "motor", "generator", "battery", "capacitor")


@dataclass(frozen=True)
class Rule:
    """An allowed range (each bound open or closed) or a set of allowed values."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[float, ...] = ()

    def describe(self) -> str:
        if self.choices:
            return "one of " + ", ".join(f"{c:g}" for c in self.choices)
        if self.lo is not None and self.hi is not None:
            return f"in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"
        if self.lo is not None:
            return f"{'>' if self.lo_open else '>='} {self.lo:g}"
        return f"{'<' if self.hi_open else '<='} {self.hi:g}"

    def violations(self, values: np.ndarray) -> np.ndarray:
        """Boolean mask of the elements outside the rule."""
        v = np.asarray(values, dtype=float)
        if self.choices:
            return ~np.isin(v, self.choices)
        bad = np.zeros(v.shape, dtype=bool)
        if self.lo is not None:
            bad |= (v <= self.lo) if self.lo_open else (v < self.lo)
        if self.hi is not None:
            bad |= (v >= self.hi) if self.hi_open else (v > self.hi)
        return bad


POSITIVE = Rule(lo=0.0, lo_open=True)
NON_NEGATIVE = Rule(lo=0.0)
NON_POSITIVE = Rule(hi=0.0)
EFFICIENCY = Rule(lo=0.0, hi=1.0, lo_open=True)
PERCENT = Rule(lo=0.0, hi=100.0)
FRACTION = Rule(lo=0.0, hi=1.0)
SWITCH = Rule(choices=(0.0, 1.0))


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: ``kind`` is ``int``, ``real``, ``axis`` (strictly increasing vector) or
    ``table`` (an array whose dimensions are the ``axes``, named by parameter)."""

    name: str
    group: str
    kind: str
    unit: str
    meaning: str
    rule: Rule | None = None
    axes: tuple[str, ...] = ()

    @property
    def ndim(self) -> int:
        return {"int": 0, "real": 0, "axis": 1}.get(self.kind, len(self.axes))


def _int(name, group, unit, meaning, rule=None):
    return ParamSpec(name, group, "int", unit, meaning, rule)


def _real(name, group, unit, meaning, rule=None):
    return ParamSpec(name, group, "real", unit, meaning, rule)


def _axis(name, group, unit, meaning, rule=None):
    return ParamSpec(name, group, "axis", unit, meaning, rule)


def _table(name, group, unit, meaning, axes, rule=None):
    return ParamSpec(name, group, "table", unit, meaning, rule, tuple(axes))


_MOTOR_MAP = ("motor_speed", "motor_ref", "motor_vol")
_GEN_MAP = ("gen_rpm", "gen_trq", "gen_vol")

# Parameters that mean the same in both sheets.
_SHARED = {s.name: s for s in [
    # control
    _int("ECU", "control", "-", "ECU switch: 1 = actual ECU, 0 = reference ECU model for SILS (Ch.1 §7)", SWITCH),
    _real("denormalNumber", "control", "-", "threshold below which values are treated as zero "
          "(denormal numbers slow the calculation down)", NON_NEGATIVE),
    _real("stepsize", "control", "s", "fixed calculation step (sampling)", POSITIVE),
    # vehicle
    _real("g", "vehicle", "m/s2", "acceleration of gravity (Ch.1 §6-4 (1): 9.80665)", POSITIVE),
    _real("ms", "vehicle", "kg", "vehicle mass at time of test", POSITIVE),
    _real("rd", "vehicle", "m", "tyre radius", POSITIVE),
    _real("mu", "vehicle", "kg/kg", "rolling resistance coefficient", NON_NEGATIVE),
    _real("W", "vehicle", "N", "vehicle weight ms*g", POSITIVE),
    _real("A", "vehicle", "m2", "frontal projected area", POSITIVE),
    _real("Cd", "vehicle", "N/(m2*(km/h)2)", "air resistance coefficient (lc = Cd*A/g)", NON_NEGATIVE),
    _real("la", "vehicle", "kgf", "running resistance, constant term of Fr = la + lb*V + lc*V^2 "
          "(V in km/h)", NON_NEGATIVE),
    _real("lb", "vehicle", "kgf/(km/h)", "running resistance, term proportional to V", NON_NEGATIVE),
    _real("lc", "vehicle", "kgf/(km/h)2", "running resistance, term proportional to V^2", NON_NEGATIVE),
    _real("j1", "vehicle", "kgm2", "inertia moment of vehicle body and tyres", NON_NEGATIVE),
    _real("cf1", "vehicle", "Nms/rad", "drag resistance of vehicle body", NON_NEGATIVE),
    _real("SEISHI_masatu_tq", "vehicle", "Nm", "static friction torque while the vehicle is stopped "
          "(la*g*rd*1.1)", NON_NEGATIVE),
    # driveline
    _real("nf", "driveline", "-", "final (differential) gear ratio", POSITIVE),
    _real("j2", "driveline", "kgm2", "inertia moment of differential gear", NON_NEGATIVE),
    _real("j4", "driveline", "kgm2", "inertia moment of transmission input side", NON_NEGATIVE),
    _real("diff_efficiency", "driveline", "-", "transmission efficiency of differential gear "
          "(Ch.1 §10-4 (2): 0.95)", EFFICIENCY),
    _real("cf2", "driveline", "Nms/rad", "drag resistance of differential gear", NON_NEGATIVE),
    _real("cf4", "driveline", "Nms/rad", "drag resistance of transmission", NON_NEGATIVE),
    _real("k1", "driveline", "Nm/rad", "torsional stiffness of drive shaft (Ch.1 §10-8: 5000)", NON_NEGATIVE),
    _real("k2", "driveline", "Nm/rad", "torsional stiffness of propeller shaft (Ch.1 §10-8: 60000)", NON_NEGATIVE),
    _real("k4", "driveline", "Nm/rad", "torsional stiffness of clutch torsion spring (Ch.1 §10-8: 2000)",
          NON_NEGATIVE),
    _real("c1", "driveline", "Nms/rad", "attenuation coefficient of drive shaft (Ch.1 §10-8: 300)", NON_NEGATIVE),
    _real("c2", "driveline", "Nms/rad", "attenuation coefficient of propeller shaft (Ch.1 §10-8: 40)",
          NON_NEGATIVE),
    _real("c4", "driveline", "Nms/rad", "attenuation coefficient of clutch torsion spring (Ch.1 §10-8: 20)",
          NON_NEGATIVE),
    _real("cl_TQ_MAX", "driveline", "Nm", "maximum transmitted torque of the clutch (Ch.1 §10-7)", POSITIVE),
    # engine
    _real("eng_const1", "engine", "-", "engine model setting value 1 (2006.07.18; not explained in the "
          "document)"),
    _real("eng_const2", "engine", "-", "engine model setting value 2 (2006.07.18; not explained in the "
          "document)"),
    _real("j5", "engine", "kgm2", "inertia moment of engine (engine + flywheel)", NON_NEGATIVE),
    _real("cf5", "engine", "Nms/rad", "drag (viscosity) resistance of engine", NON_NEGATIVE),
    _real("Rev_limit", "engine", "r/min", "engine limit revolution speed", POSITIVE),
    _real("ST_TQ", "engine", "Nm", "starter (generator) torque applied at engine start", NON_NEGATIVE),
    _real("tce1", "engine", "s", "engine time constant 1", POSITIVE),
    _real("adj_EngASR_PID_P", "engine", "-", "engine revolution speed control, proportional gain", NON_NEGATIVE),
    _real("adj_EngASR_PID_I", "engine", "-", "engine revolution speed control, integral gain", NON_NEGATIVE),
    _real("adj_EngASR_PID_D", "engine", "-", "engine revolution speed control, derivative gain", NON_NEGATIVE),
    _real("cons_0", "engine", "-", "engine revolution speed controlling constant (2006.12.28; not explained "
          "in the document)"),
    _axis("eg_tq", "engine", "%", "ECU commanded throttle valve opening angle: command axis of the torque maps",
          PERCENT),
    _axis("eg_rev", "engine", "r/min", "engine revolution speed axis of the limit curves and friction maps"),
    _int("iil_eg_rev_acc", "engine", "-", "number of points of eg_rev_acc (index helper of the sheets)",
         Rule(lo=1.0)),
    _axis("eg_rev_acc", "engine", "r/min", "engine revolution speed axis of the torque maps"),
    _axis("eg_tq_lim_rate", "engine", "-", "torque limit rate axis (0 - 1)", FRACTION),
    _axis("isc", "engine", "%", "throttle valve opening angle axis for idle-speed adjustment and driver "
          "demand", PERCENT),
    _axis("eg_idle_ref", "engine", "r/min", "idle-speed command axis"),
    _axis("eg_fuel_rev", "engine", "r/min", "engine revolution speed axis of the fuel consumption map"),
    _axis("eg_fuel_tq", "engine", "Nm", "engine torque axis of the fuel consumption map"),
    _table("eg_tq_exbr_map", "engine", "Nm", "actual engine torque with the auxiliary (exhaust) brake ON",
           ("eg_rev_acc", "eg_tq")),
    _table("eg_tq_map", "engine", "Nm", "actual engine torque with the auxiliary brake OFF (Ch.1 §10-1)",
           ("eg_rev_acc", "eg_tq")),
    _table("eg_max_trq", "engine", "Nm", "engine maximum torque curve", ("eg_rev",), NON_NEGATIVE),
    _table("eg_loss", "engine", "Nm", "engine friction torque (negative)", ("eg_rev",), NON_POSITIVE),
    _table("accessory_loss", "engine", "Nm", "friction torque of accessories (negative; not used in the "
           "approval test, Ch.1 §10-1)", ("eg_rev",), NON_POSITIVE),
    _table("eg_tq_limit_map", "engine", "Nm", "engine torque limit", ("eg_rev", "eg_tq_lim_rate")),
    _table("acc_rev_map", "engine", "mm3/st", "driver demand combustion injection amount",
           ("eg_idle_ref", "isc")),
    _table("idle_rev_map", "engine", "mm3/st", "injection amount for idle-speed control", ("eg_idle_ref", "isc")),
    _table("fuel_consumption", "engine", "L/h", "fuel consumption rate map", ("eg_fuel_rev", "eg_fuel_tq"),
           NON_NEGATIVE),
    _axis("eg_time_SIM", "engine", "s", "time axis of the engine response delay schedule", NON_NEGATIVE),
    _table("eg_m_SIM", "engine", "s", "engine response delay time (Ch.1 §10-9: 0.01)", ("eg_time_SIM",),
           NON_NEGATIVE),
    _table("eg_j_SIM", "engine", "s", "engine response time constant (Ch.1 §10-9: 0.01)", ("eg_time_SIM",),
           NON_NEGATIVE),
    # motor
    _real("motor_j", "motor", "kgm2", "inertia moment of electric motor", NON_NEGATIVE),
    _real("tcm1", "motor", "s", "electric motor time constant 1", POSITIVE),
    _real("tcm2", "motor", "s", "electric motor time constant 2", POSITIVE),
    _real("tcm3", "motor", "s", "electric motor time constant 3", POSITIVE),
    _real("tcm4", "motor", "s", "electric motor time constant 4", POSITIVE),
    _axis("motor_speed", "motor", "r/min", "electric motor revolution speed axis of the torque and power maps"),
    _axis("motor_speed_max", "motor", "r/min", "electric motor revolution speed axis of the maximum torque "
          "maps"),
    _axis("motor_ref", "motor", "%", "electric motor command axis"),
    _axis("motor_vol", "motor", "V", "electric motor voltage axis", POSITIVE),
    _real("map_max", "motor", "V", "electric motor maximum voltage", POSITIVE),
    _real("map_min", "motor", "V", "electric motor minimum voltage", POSITIVE),
    _table("motor_tq_drive", "motor", "Nm", "electric motor drive (power running) torque", _MOTOR_MAP),
    _table("motor_tq_reduction", "motor", "Nm", "electric motor regenerative torque", _MOTOR_MAP),
    _table("motor_max_mtr_tq_lim", "motor", "Nm", "electric motor maximum power running (drivable) torque",
           ("motor_speed_max", "motor_vol"), NON_NEGATIVE),
    _table("motor_max_reg_tq", "motor", "Nm", "electric motor maximum regenerative (regeneratable) torque",
           ("motor_speed_max", "motor_vol"), NON_NEGATIVE),
    # battery
    _real("initial_batt_capacity", "battery", "%", "initial state of charge of the battery", PERCENT),
    _real("batt_capacity", "battery", "Ah", "battery rated capacity", POSITIVE),
    _axis("SOC", "battery", "%", "battery state of charge (remaining capacity) axis", PERCENT),
    _table("open_voltage", "battery", "V", "battery open voltage", ("SOC",), NON_NEGATIVE),
    _table("disch_open_voltage", "battery", "V", "battery open voltage while discharging", ("SOC",),
           NON_NEGATIVE),
    _table("ch_open_voltage", "battery", "V", "battery open voltage while charging", ("SOC",), NON_NEGATIVE),
    _table("disch_inside_resi", "battery", "Ohm", "battery internal resistance while discharging", ("SOC",),
           NON_NEGATIVE),
    _table("ch_inside_resi", "battery", "Ohm", "battery internal resistance while charging", ("SOC",),
           NON_NEGATIVE),
    _axis("vol_accessory", "battery", "V", "accessory voltage axis of the accessory current maps", NON_NEGATIVE),
    _table("curr_accessory1", "battery", "A", "accessory 1 consumption current", ("vol_accessory",)),
    _table("curr_accessory2", "battery", "A", "accessory 2 consumption current", ("vol_accessory",)),
    # capacitor
    _real("initial_capa_capacity", "capacitor", "%", "initial state of charge of the capacitor", PERCENT),
    _real("capacity", "capacitor", "F", "capacitor capacity", POSITIVE),
    _real("cap_max_vol", "capacitor", "V", "capacitor maximum voltage in regular use", POSITIVE),
    _real("cap_max_vol_ch", "capacitor", "V", "capacitor maximum voltage while charging", POSITIVE),
    _real("capa_r", "capacitor", "Ohm", "capacitor internal resistance", NON_NEGATIVE),
]}

_PARALLEL_ONLY = {s.name: s for s in [
    _real("tm_gear_ratio", "motor", "-", "speed-up gear ratio, transmission side", POSITIVE),
    _real("mo_gear_ratio", "motor", "-", "speed-up gear ratio, electric motor side", POSITIVE),
    _real("mo_gear_ratio_in", "motor", "-", "electric motor internal gear ratio", POSITIVE),
    _real("nc", "driveline", "-", "counter gear ratio", POSITIVE),
    *[_real(f"n{k}", "driveline", "-", f"gear ratio of gear {k}", POSITIVE) for k in range(1, 7)],
    _table("gear_rate", "driveline", "-", "inverse gear ratio 1/n per shift position (0 where no gear)",
           ("shift_p",), NON_NEGATIVE),
    _axis("shift_p", "driveline", "-", "shift positions of gear_rate, gear_j and tm_efficiency "
          "(-1 reverse, 0 neutral, 1-6 gears)"),
    *[_real(f"j3_{k}", "driveline", "kgm2", f"inertia moment of transmission output side in gear {k}",
            NON_NEGATIVE) for k in range(1, 7)],
    _table("gear_j", "driveline", "kgm2", "inertia moment of transmission output side per shift position",
           ("shift_p",), NON_NEGATIVE),
    _real("jt", "driveline", "kgm2", "turbine inertia (between fluid coupling and transmission clutch)",
          NON_NEGATIVE),
    _real("reduce_j", "motor", "kgm2", "inertia moment of the speed-up gear", NON_NEGATIVE),
    _table("tm_efficiency", "driveline", "-", "transmission efficiency per shift position (Ch.1 §10-4 (1): "
           "0.98 direct, 0.95 others)", ("shift_p",), EFFICIENCY),
    _real("reduce_efficiency", "motor", "-", "transmission efficiency of the speed-up gear", EFFICIENCY),
    _int("cylinder", "engine", "-", "number of cylinders (for conversion of fuel flow rate)", Rule(lo=1.0)),
    _real("k_Lc", "driveline", "Nm/rad", "torsional stiffness of the lock-up clutch", NON_NEGATIVE),
    _real("c_Lc", "driveline", "Nms/rad", "attenuation coefficient of the lock-up clutch", NON_NEGATIVE),
    _real("Lock_Up_TQ_MAX", "driveline", "Nm", "maximum transmitted torque of the lock-up clutch", POSITIVE),
    _real("Sync_yoryo", "driveline", "Nm", "synchronizer capacity (maximum transmitted torque, Ch.1 §10-7)",
          POSITIVE),
    _real("ch_time_tm_MT", "driveline", "s", "shift change operating time (Ch.1 §10-10 prescribes 1 s for "
          "the approval test)", NON_NEGATIVE),
    _real("tcm5", "motor", "s", "electric motor time constant 5", POSITIVE),
    _real("adj_MotorASR_PID_P", "motor", "-", "electric motor revolution speed control, proportional gain",
          NON_NEGATIVE),
    _real("adj_MotorASR_PID_I", "motor", "-", "electric motor revolution speed control, integral gain",
          NON_NEGATIVE),
    _real("Motor_Tq_Max", "motor", "Nm", "maximum torque while the motor revolution speed is controlled",
          NON_NEGATIVE),
    _table("reiji", "motor", "A", "excitation loss current", ("motor_speed",), NON_NEGATIVE),
    _table("motor_elepower_drive", "motor", "W", "electric motor electric power while driving", _MOTOR_MAP),
    _table("motor_elepower_reduction", "motor", "W", "electric motor electric power while regenerating "
           "(negative)", _MOTOR_MAP),
    _axis("tq_t_e", "driveline", "-", "fluid coupling revolution ratio (low / high revolution) axis of the "
          "torque ratio", NON_NEGATIVE),
    _table("tq_t_t", "driveline", "-", "fluid coupling torque ratio", ("tq_t_e",), NON_NEGATIVE),
    _axis("tq_y_e", "driveline", "-", "fluid coupling revolution ratio axis of the torque capacity",
          NON_NEGATIVE),
    _table("tq_y_y", "driveline", "Nm/(r/min)2", "fluid coupling torque capacity", ("tq_y_e",), NON_NEGATIVE),
]}

_SERIES_ONLY = {s.name: s for s in [
    _real("reduction_gear_ratio", "driveline", "-", "reduction gear ratio between motor and final gear",
          POSITIVE),
    _real("tire_j", "vehicle", "kgm2", "inertia moment of tyres", NON_NEGATIVE),
    _real("j3", "driveline", "kgm2", "inertia moment of transmission output side", NON_NEGATIVE),
    _real("engine_j", "engine", "kgm2", "engine inertia (the sheet prints the unit as kg2)", NON_NEGATIVE),
    _real("reduce_efficiency", "driveline", "-", "transmission efficiency of the reduction gear", EFFICIENCY),
    _real("gen_gear_eff", "generator", "-", "gear efficiency between engine and generator", EFFICIENCY),
    _real("gen_gear_efficiency", "generator", "-", "gear efficiency between engine and generator",
          EFFICIENCY),
    _real("gen_gear_ratio", "generator", "-", "gear ratio between engine and generator", POSITIVE),
    _real("Gen2Eg_ratio", "generator", "-", "generator to engine speed ratio (= gen_gear_ratio)", POSITIVE),
    _int("motor_num", "motor", "-", "number of electric motors", Rule(lo=1.0)),
    _real("upper_rev", "motor", "r/min", "electric motor positive rotation limit", POSITIVE),
    _real("lower_rev", "motor", "r/min", "electric motor negative rotation limit (magnitude)", NON_NEGATIVE),
    _real("generator_j", "generator", "kgm2", "inertia moment of generator", NON_NEGATIVE),
    *[_real(f"tcg{k}", "generator", "s", f"generator time constant {k}", POSITIVE) for k in range(1, 6)],
    _real("tcg6", "generator", "s", "differential time constant", POSITIVE),
    _real("starter_rev_limit", "engine", "r/min", "engine revolution speed up to which the starter torque "
          "is added", POSITIVE),
    _real("adj_GenASR_PID_P", "generator", "-", "generator revolution speed control, proportional gain",
          NON_NEGATIVE),
    _real("adj_GenASR_PID_I", "generator", "-", "generator revolution speed control, integral gain",
          NON_NEGATIVE),
    _real("adj_GenASR_PID_D", "generator", "-", "generator revolution speed control, derivative gain",
          NON_NEGATIVE),
    _table("motor_elepower_drive", "motor", "kW", "electric motor electric power while driving", _MOTOR_MAP),
    _table("motor_elepower_reduction", "motor", "kW", "electric motor electric power while regenerating "
           "(negative)", _MOTOR_MAP),
    _axis("gen_rpm", "generator", "r/min", "generator revolution speed axis"),
    _axis("gen_trq", "generator", "Nm", "generator torque axis"),
    _axis("gen_vol", "generator", "V", "generator voltage axis", POSITIVE),
    _table("gen_elepower_drive", "generator", "kW", "generator electric power while driving", _GEN_MAP),
    _table("gen_elepower_reduction", "generator", "kW", "generator electric power while generating "
           "(negative)", _GEN_MAP),
    _table("gen_tq_drive", "generator", "Nm", "generator drive torque", _GEN_MAP),
    _table("gen_tq_reduction", "generator", "Nm", "generator regenerative torque", _GEN_MAP),
]}

# Attached-Sheet order (set file, then map file).
_PARALLEL_ORDER = """
ECU denormalNumber eng_const1 eng_const2 stepsize g ms rd mu W A Cd la lb lc
tm_gear_ratio mo_gear_ratio mo_gear_ratio_in nc nf n1 n2 n3 n4 n5 n6 gear_rate shift_p
j1 j2 j3_1 j3_2 j3_3 j3_4 j3_5 j3_6 gear_j j4 j5 jt motor_j reduce_j
diff_efficiency tm_efficiency reduce_efficiency cf1 cf2 cf4 cf5 cylinder Rev_limit ST_TQ
SEISHI_masatu_tq initial_capa_capacity capacity cap_max_vol cap_max_vol_ch capa_r
initial_batt_capacity batt_capacity k1 k2 k4 k_Lc c1 c2 c4 c_Lc cl_TQ_MAX Lock_Up_TQ_MAX Sync_yoryo
ch_time_tm_MT tcm1 tcm2 tcm3 tcm4 tcm5 tce1 adj_EngASR_PID_P adj_EngASR_PID_I adj_EngASR_PID_D cons_0
adj_MotorASR_PID_P adj_MotorASR_PID_I Motor_Tq_Max
SOC open_voltage disch_open_voltage ch_open_voltage disch_inside_resi ch_inside_resi
motor_speed motor_speed_max motor_ref motor_vol map_max map_min reiji motor_tq_drive motor_tq_reduction
motor_elepower_drive motor_elepower_reduction motor_max_mtr_tq_lim motor_max_reg_tq
eg_tq eg_rev iil_eg_rev_acc eg_rev_acc eg_tq_lim_rate isc eg_idle_ref eg_fuel_rev eg_fuel_tq
eg_tq_exbr_map eg_tq_map eg_max_trq eg_loss accessory_loss eg_tq_limit_map acc_rev_map idle_rev_map
fuel_consumption eg_time_SIM eg_m_SIM eg_j_SIM vol_accessory curr_accessory1 curr_accessory2
tq_t_e tq_t_t tq_y_e tq_y_y
"""
_SERIES_ORDER = """
ECU denormalNumber stepsize g ms rd mu W A Cd la lb lc reduction_gear_ratio nf
j1 tire_j j2 j3 j4 engine_j j5 diff_efficiency reduce_efficiency gen_gear_eff gen_gear_efficiency
gen_gear_ratio Gen2Eg_ratio cf1 cf2 cf4 cf5 Rev_limit ST_TQ eng_const1 eng_const2 SEISHI_masatu_tq
initial_capa_capacity capacity cap_max_vol cap_max_vol_ch capa_r initial_batt_capacity batt_capacity
SOC open_voltage disch_open_voltage ch_open_voltage disch_inside_resi ch_inside_resi
motor_num motor_j upper_rev lower_rev generator_j k1 k2 k4 c1 c2 c4 tcm1 tcm2 tcm3 tcm4 tce1
adj_EngASR_PID_P adj_EngASR_PID_I adj_EngASR_PID_D cl_TQ_MAX tcg1 tcg2 tcg3 tcg4 tcg5 tcg6 cons_0
starter_rev_limit adj_GenASR_PID_P adj_GenASR_PID_I adj_GenASR_PID_D
motor_speed motor_speed_max motor_ref motor_vol map_max map_min motor_max_mtr_tq_lim motor_max_reg_tq
motor_tq_drive motor_tq_reduction motor_elepower_drive motor_elepower_reduction
gen_rpm gen_trq gen_vol gen_elepower_drive gen_elepower_reduction gen_tq_drive gen_tq_reduction
eg_tq eg_rev iil_eg_rev_acc eg_rev_acc eg_tq_lim_rate isc eg_idle_ref eg_fuel_rev eg_fuel_tq
eg_tq_exbr_map eg_tq_map eg_max_trq eg_loss accessory_loss eg_tq_limit_map acc_rev_map idle_rev_map
fuel_consumption eg_time_SIM eg_m_SIM eg_j_SIM vol_accessory curr_accessory1 curr_accessory2
"""


def _build(order: str, own: dict[str, ParamSpec]) -> dict[str, ParamSpec]:
    specs = {}
    for name in order.split():
        specs[name] = own.get(name) or _SHARED[name]
    return specs


SCHEMAS: dict[str, dict[str, ParamSpec]] = {
    "parallel": _build(_PARALLEL_ORDER, _PARALLEL_ONLY),
    "series": _build(_SERIES_ORDER, _SERIES_ONLY),
}

# Spellings of the published sheets that name a parameter of the schema differently. The
# MATLAB importer reads them as the canonical name and says so (see reference/ERRATA.md).
ALIASES: dict[str, dict[str, str]] = {
    "parallel": {"Ia": "la", "Ib": "lb", "Ic": "lc", "tcel": "tce1"},
    "series": {"Motor_max_mtr_tq_lim": "motor_max_mtr_tq_lim", "ill_eg_rev_acc": "iil_eg_rev_acc"},
}

# Which set file and map file each model's MATLAB parameters live in.
MATLAB_FILES = {"parallel": ("set_parame_p", "map_para_p"), "series": ("set_parame_s", "map_para_s")}


def is_map_file_parameter(spec: ParamSpec) -> bool:
    """Axes and tables go to the map file on export; constants to the set file."""
    return spec.kind in ("axis", "table") and spec.name not in ("shift_p", "gear_rate", "gear_j",
                                                                 "tm_efficiency")


def cross_checks(model: str, values: dict) -> list[tuple[str, str]]:
    """Relations between parameters that a valid set must satisfy: (key, message) per failure."""
    out = []
    if len(values["eg_rev_acc"]) != values["iil_eg_rev_acc"]:
        out.append(("iil_eg_rev_acc", f"must equal the number of points of eg_rev_acc "
                                      f"({len(values['eg_rev_acc'])}), found {values['iil_eg_rev_acc']}"))
    if values["map_min"] > values["map_max"]:
        out.append(("map_min", f"must not exceed map_max ({values['map_max']:g}), found {values['map_min']:g}"))
    if values["cap_max_vol"] > values["cap_max_vol_ch"]:
        out.append(("cap_max_vol", f"must not exceed cap_max_vol_ch ({values['cap_max_vol_ch']:g}), "
                                   f"found {values['cap_max_vol']:g}"))
    if model == "parallel":
        shift = values["shift_p"]
        if not np.all(shift == np.round(shift)):
            out.append(("shift_p", "shift positions must be whole numbers"))
    return out
