"""Synthetic component measurements sampled from a parameter set, with stated noise.

They stand in for bench data in the examples (``examples/components/``) and in the tests: the
maps the procedures rebuild from them can be held against the maps they were sampled from.
Every generator takes a seeded ``numpy.random.Generator`` and returns CSV text in the formats
of :mod:`hdhils.components.engine`, :mod:`~hdhils.components.motor` and
:mod:`~hdhils.components.battery`.
"""
from __future__ import annotations

from hdhils.components.battery import table1_currents_a
from hdhils.components.fuel_volume import volume_correction_factor
from hdhils.maps import Table

ENGINE_TORQUE_SPEEDS_RPM = (570.0, 800.0, 1100.0, 1400.0, 1800.0, 2200.0, 2600.0, 3000.0, 3200.0, 3400.0)
ENGINE_COMMANDS_PCT = tuple(float(c) for c in range(0, 101, 10))
FUEL_IDLE_RPM = 600.0
FUEL_SPEEDS_RPM = (900.0, 1400.0, 2000.0, 2600.0, 3000.0, 3200.0)
FUEL_TEMPERATURE_C = 25.0
DIESEL_DENSITY_15_KG_L = 0.835


def _csv(header, rows, formats):
    lines = [",".join(header)]
    for row in rows:
        lines.append(",".join(f.format(v) if isinstance(f, str) else f(v) for f, v in zip(formats, row)))
    return "\n".join(lines) + "\n"


def engine_torque_csv(ps, rng, *, torque_noise_nm=0.5, speed_jitter_rpm=5.0) -> str:
    """``eg_tq_map`` sampled at 10 speeds x 11 command values (Ch.2 §3-5-2 (3))."""
    table = Table.from_parameters(ps, "eg_tq_map")
    rows = []
    for c in ENGINE_COMMANDS_PCT:
        for n in ENGINE_TORQUE_SPEEDS_RPM:
            measured = n + rng.uniform(-speed_jitter_rpm, speed_jitter_rpm)
            rows.append((n, measured, c, table(measured, c) + rng.normal(0.0, torque_noise_nm)))
    return _csv(("speed_target_rpm", "speed_rpm", "command_pct", "torque_nm"), rows,
                ("{:g}", "{:.1f}", "{:g}", "{:.3f}"))


def engine_friction_csv(ps, rng, *, torque_noise_nm=0.5, speed_jitter_rpm=5.0) -> str:
    """``eg_loss`` and the exhaust-brake friction (``eg_tq_exbr_map - eg_tq_map`` at 0 %)."""
    loss = Table.from_parameters(ps, "eg_loss")
    extra = Table("exhaust brake", (ps["eg_rev_acc"],), ps["eg_tq_exbr_map"][:, 0] - ps["eg_tq_map"][:, 0])
    rows = []
    for n in ENGINE_TORQUE_SPEEDS_RPM:
        m = n + rng.uniform(-speed_jitter_rpm, speed_jitter_rpm)
        f = loss(m) + rng.normal(0.0, torque_noise_nm)
        rows.append((n, m, min(f, 0.0), min(f + extra(m), 0.0)))
    return _csv(("speed_target_rpm", "speed_rpm", "torque_nm", "exhaust_brake_torque_nm"), rows,
                ("{:g}", "{:.1f}", "{:.3f}", "{:.3f}"))


def fuel_torques_nm(full_load_nm: float, grid) -> list[float]:
    """About 5 % load, the grid torques below full load, and full load (Ch.2 §3-7-2 (3))."""
    inside = [float(t) for t in grid if 0.06 * full_load_nm < t < full_load_nm]
    return [0.05 * full_load_nm] + inside + [full_load_nm]


def engine_fuel_csv(ps, rng, *, flow_noise_l_h=0.02, speed_jitter_rpm=3.0, duration_s=60.0) -> str:
    """``fuel_consumption`` sampled at the fuel speeds, volumes as measured at 25 degC to 0.0001 L."""
    fuel = Table.from_parameters(ps, "fuel_consumption")
    full = Table.from_parameters(ps, "eg_tq_map")
    vcf = float(volume_correction_factor(FUEL_TEMPERATURE_C, DIESEL_DENSITY_15_KG_L))
    points = [(FUEL_IDLE_RPM, 0.0)]
    for n in FUEL_SPEEDS_RPM:
        points += [(n, t) for t in fuel_torques_nm(full(n, 100.0), ps["eg_fuel_tq"])]
    rows = []
    for n, t in points:
        m = n + rng.uniform(-speed_jitter_rpm, speed_jitter_rpm)
        flow_15 = max(fuel(m, t) + rng.normal(0.0, flow_noise_l_h), 0.0)
        rows.append((n, m, t, duration_s, flow_15 * duration_s / 3600.0 / vcf, FUEL_TEMPERATURE_C))
    return _csv(("speed_target_rpm", "speed_rpm", "torque_nm", "duration_s", "volume_l", "temperature_c"), rows,
                ("{:g}", "{:.1f}", "{:.2f}", "{:g}", "{:.4f}", "{:g}"))


def motor_csv(ps, rng, *, torque_noise_nm=0.2, power_noise_kw=0.05, speed_jitter_pct=0.3) -> str:
    """Motor maps sampled at their own speeds, commands and voltages, drive and regeneration."""
    unit_kw = {"W": 1e-3, "kW": 1.0}[ps.spec("motor_elepower_drive").unit]
    tables = {name: Table.from_parameters(ps, name) for name in
              ("motor_tq_drive", "motor_tq_reduction", "motor_elepower_drive", "motor_elepower_reduction")}
    rows = []
    for v in ps["motor_vol"]:
        for mode, tq, p in (("drive", "motor_tq_drive", "motor_elepower_drive"),
                            ("regen", "motor_tq_reduction", "motor_elepower_reduction")):
            for c in ps["motor_ref"]:
                for n in ps["motor_speed"]:
                    m = n * (1.0 + rng.uniform(-speed_jitter_pct, speed_jitter_pct) / 100.0)
                    rows.append((v, mode, c, n, m, tables[tq](m, c, v) + rng.normal(0.0, torque_noise_nm),
                                 tables[p](m, c, v) * unit_kw + rng.normal(0.0, power_noise_kw)))
    return _csv(("voltage_v", "mode", "command_pct", "speed_target_rpm", "speed_rpm", "torque_nm", "power_kw"), rows,
                ("{:g}", "{}", "{:g}", "{:g}", "{:.2f}", "{:.4f}", "{:.5f}"))


def battery_csv(ps, rng, *, units=25, connection_ohm=0.0002, voltage_noise_v=0.0001, depths=(20, 40, 60, 80),
                hour_rate_h=3.0) -> str:
    """10-second pulse voltages of one unit battery of ``units`` in series, at the Table 1 currents."""
    _, levels = table1_currents_a(ps["batt_capacity"], hour_rate_h)
    rows = []
    for side, sign, ov, r in (("discharge", 1.0, "disch_open_voltage", "disch_inside_resi"),
                              ("charge", -1.0, "ch_open_voltage", "ch_inside_resi")):
        v0, ri = Table.from_parameters(ps, ov), Table.from_parameters(ps, r)
        for d in depths:
            soc = 100.0 - d
            r_unit = (ri(soc) - connection_ohm) / units
            for current in levels:
                i = sign * current
                rows.append((d, i, v0(soc) / units - r_unit * i + rng.normal(0.0, voltage_noise_v)))
    return _csv(("depth_pct", "current_a", "voltage_v"), rows, ("{:g}", "{:g}", "{:.6f}"))
