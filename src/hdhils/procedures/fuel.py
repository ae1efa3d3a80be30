"""The fuel efficiency calculation-assisting program (Kokujikan No. 281, Ch.1 §2; Ch.3 §3-4, §3-5).

Fuel is read from the engine's fuel consumption map (L/h over speed and torque) at every logged
operating point and integrated over time (trapezoid); the run's distance comes from its vehicle
speed. Operating points outside the map are held at the map's edge (clamp, never zero) and
counted. The Chapter 3 relations are here too:

    km/L per mode = distance / fuel                          (§3-5)
    x 0.91 city, x 0.96 intercity, x 0.91 urban for AT        (§3-5)
    E = 1 / ((1 - a/100) / Eu + (a/100) / Eh)                (§3-5)
    dE = dAh * V_nominal * 3600,  C = Q * rho * Hu,  |dE/C| < 0.003   (§3-4)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdhils.errors import HdhilsError
from hdhils.maps import Table

AT_FACTORS = {"city": 0.91, "intercity": 0.96, "urban": 0.91}  # Ch.3 §3-5: AT with torque converter
ELECTRICITY_BALANCE_LIMIT = 0.003  # Ch.3 §3-4: |dE / C| < 0.003
# Named defaults for diesel fuel; the procedure leaves rho and Hu to the test fuel (Ch.2 §3-2):
# rho 0.835 kg/L at 15 degC lies inside the density ranges of JIS K 2204 and EN 590
# (0.820-0.845 kg/L); Hu 43.0 MJ/kg is the net calorific value of gas/diesel oil in the 2006 IPCC
# Guidelines for National Greenhouse Gas Inventories, Vol. 2, Ch. 1, Table 1.2 (43.0 TJ/Gg).
DIESEL_DENSITY_KG_L = 0.835
DIESEL_LOWER_HEATING_VALUE_J_KG = 43.0e6


@dataclass(frozen=True)
class FuelResult:
    fuel_l: float
    distance_km: float
    km_per_l: float
    duration_s: float
    points: int
    points_outside_map: int


def fuel_from_operating_points(ps, time_s, engine_speed_rpm, engine_torque_nm, speed_kmh=None) -> FuelResult:
    """Integrate the fuel map of ``ps`` over a run's engine operating points."""
    t = np.asarray(time_s, dtype=float)
    n = np.asarray(engine_speed_rpm, dtype=float)
    tq = np.asarray(engine_torque_nm, dtype=float)
    if not (t.shape == n.shape == tq.shape) or t.ndim != 1 or t.size < 2:
        raise HdhilsError("fuel calculation needs equal-length time, engine speed and torque with two or more rows")
    if np.any(np.diff(t) <= 0):
        raise HdhilsError("fuel calculation: time must increase strictly")
    for name, a in (("engine speed", n), ("engine torque", tq)):
        if not np.all(np.isfinite(a)):
            raise HdhilsError(f"fuel calculation: {name} has a non-finite value (NaN or Inf)")
    lookup = Table.from_parameters(ps, "fuel_consumption").lookup(n, tq)
    fuel_l = float(np.trapezoid(lookup.values, t) / 3600.0)
    distance = float(np.trapezoid(np.asarray(speed_kmh, dtype=float), t) / 3600.0) if speed_kmh is not None else 0.0
    km_per_l = distance / fuel_l if fuel_l > 0 else float("inf")
    return FuelResult(fuel_l, distance, km_per_l, float(t[-1] - t[0]), int(t.size), lookup.n_outside)


def at_corrected(km_per_l: float, mode: str, transmission: str) -> float:
    """Ch.3 §3-5: x 0.91 (city, urban) or x 0.96 (intercity) for an AT with torque converter."""
    if mode not in AT_FACTORS:
        raise HdhilsError(f"mode must be one of {', '.join(AT_FACTORS)}, found {mode!r}")
    return km_per_l * AT_FACTORS[mode] if transmission == "AT" else km_per_l


def combined_km_per_l(city_km_per_l: float, intercity_km_per_l: float, intercity_ratio_pct: float) -> float:
    """E = 1 / ((1 - a/100) / Eu + (a/100) / Eh) (Ch.3 §3-5); at a = 0 Eu alone (Eh may be absent)."""
    a = intercity_ratio_pct / 100.0
    if a == 0.0:
        return city_km_per_l
    return 1.0 / ((1.0 - a) / city_km_per_l + a / intercity_km_per_l)


def electricity_balance_ratio(delta_ah: float, nominal_voltage_v: float, fuel_l: float,
                              density_kg_l: float = DIESEL_DENSITY_KG_L,
                              lower_heating_value_j_kg: float = DIESEL_LOWER_HEATING_VALUE_J_KG) -> float:
    """dE / C with dE = dAh * V_nominal * 3600 [J] and C = Q * rho * Hu [J] (Ch.3 §3-4)."""
    if fuel_l <= 0:
        raise HdhilsError("electricity balance: the run consumed no fuel, so dE/C is undefined")
    return delta_ah * nominal_voltage_v * 3600.0 / (fuel_l * density_kg_l * lower_heating_value_j_kg)
