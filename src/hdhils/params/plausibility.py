"""Physical plausibility of a parameter set beyond its schema: maps that convert more power than
they take in.

A motor map pair gives, at each speed, command and voltage, a shaft torque and an electric power.
Motoring (the ``*_drive`` maps) takes the electric power in and gives the shaft power out;
generating (``*_reduction``) the other way. An efficiency (out / in) above 1 is impossible: a
figure computed on such a set is not a vehicle's. These are warnings, not errors: both reference
sets have such maps (Sheet 1's regeneration map at every point, Sheet 2's four maps at many;
docs/fuel_economy.md), the operation check needs them as published, and a user must be able to
run and inspect a set that has them.
"""
from __future__ import annotations

import numpy as np

# (what, speed axis, torque map, electric power map, motoring)
CONVERSION_MAPS = (
    ("motor, driving", "motor_speed", "motor_tq_drive", "motor_elepower_drive", True),
    ("motor, regenerating", "motor_speed", "motor_tq_reduction", "motor_elepower_reduction", False),
    ("generator, driving", "gen_rpm", "gen_tq_drive", "gen_elepower_drive", True),
    ("generator, generating", "gen_rpm", "gen_tq_reduction", "gen_elepower_reduction", False),
)
POWER_UNITS_W = {"W": 1.0, "kW": 1000.0}
# points where both powers are below this share of the map's largest are left out: there the ratio
# is of two roundings of zero
NEGLIGIBLE_SHARE = 0.01


def conversion_warnings(ps) -> list[str]:
    """One line for each map of ``ps`` with an efficiency above 1 at a grid point, at its worst point."""
    lines = []
    for what, speed_name, torque_name, power_name, motoring in CONVERSION_MAPS:
        if torque_name not in ps or power_name not in ps:
            continue
        speed = np.asarray(ps[speed_name], dtype=float)
        torque = np.asarray(ps[torque_name], dtype=float)
        electric_w = np.abs(np.asarray(ps[power_name], dtype=float)) * POWER_UNITS_W[ps.spec(power_name).unit]
        shaft_w = np.abs(torque) * (speed * 2.0 * np.pi / 60.0).reshape((-1,) + (1,) * (torque.ndim - 1))
        floor = NEGLIGIBLE_SHARE * max(float(np.max(electric_w)), float(np.max(shaft_w)))
        counted = (electric_w > floor) & (shaft_w > floor)
        out_w, in_w = (shaft_w, electric_w) if motoring else (electric_w, shaft_w)
        efficiency = np.where(counted, out_w / np.where(counted, in_w, 1.0), 0.0)
        worst = np.unravel_index(int(np.argmax(efficiency)), efficiency.shape)
        if efficiency[worst] > 1.0:
            at = f"{speed[worst[0]]:g} r/min, {torque[worst]:g} Nm (grid point {tuple(int(i) for i in worst)})"
            lines.append(f"{torque_name} / {power_name} ({what}): efficiency {efficiency[worst]:.3f} > 1 at {at}: "
                         f"{out_w[worst] / 1000:.1f} kW out of {in_w[worst] / 1000:.1f} kW in, at "
                         f"{int(np.sum(efficiency > 1.0))} of {int(np.sum(counted))} grid points: "
                         "physically impossible")
    return lines
