"""Fuel volume at 15 degC from a volume measured at the fuel's temperature (Ch.2 §3-7-2 (3)).

The procedure converts the measured flow "to the volume at the fuel temperature of 288 K
(15 degC), using Table 2B ... of JIS K 2249-1987". JIS K 2249 tabulates the petroleum
measurement tables of ISO 91-1 (= API/ASTM D1250-80), whose Table 54B (generalized products)
is given by the formula implemented here:

    VCF = exp(-a15 * dt * (1 + 0.8 * a15 * dt)),   dt = t - 15 degC,
    a15 = K0 / rho15^2 + K1 / rho15              (rho15 in kg/m3)

with the constants of the product ranges below (transition zone: a15 = A + B / rho15^2).
V15 = V_t * VCF. The table itself is not reproduced in the text we have; a user who must use
the JIS table's own values can pass its coefficient instead (``--volume-coefficient``).
"""
from __future__ import annotations

import numpy as np

from hdhils.constants import FUEL_REFERENCE_TEMPERATURE_C
from hdhils.errors import HdhilsError

# ASTM D1250-80 / ISO 91-1 Table 54B: (lowest density, K0, K1) per product range, kg/m3
_RANGES = (
    (838.5, 186.9696, 0.4862),  # fuel oils (838.5 .. 1163.5)
    (787.5, 594.5418, 0.0),  # jet fuels, kerosene, light diesel (787.5 .. 838.5)
    (770.5, None, None),  # transition zone (770.5 .. 787.5): a15 = A + B / rho^2
    (653.0, 346.4228, 0.4388),  # gasolines (653 .. 770.5)
)
_TRANSITION_A, _TRANSITION_B = -0.00336312, 2680.3206


def thermal_expansion_coefficient(density_15_kg_m3: float) -> float:
    """a15 [1/K] of Table 54B for a product of this density at 15 degC."""
    rho = float(density_15_kg_m3)
    if rho >= 1163.5:
        raise HdhilsError(f"fuel density {rho / 1000:g} kg/L at 15 degC is above the range of Table 54B")
    for lowest, k0, k1 in _RANGES:
        if rho >= lowest:
            if k0 is None:
                return _TRANSITION_A + _TRANSITION_B / rho ** 2
            return k0 / rho ** 2 + k1 / rho
    raise HdhilsError(f"fuel density {rho / 1000:g} kg/L at 15 degC is below the range of Table 54B")


def volume_correction_factor(temperature_c, density_15_kg_l: float):
    """V15 / V_t for fuel at ``temperature_c`` with density ``density_15_kg_l`` [kg/L] at 15 degC."""
    if not 0.6 < density_15_kg_l < 1.2:
        raise HdhilsError(f"fuel density at 15 degC must be given in kg/L (0.6 .. 1.2), found {density_15_kg_l:g}")
    a15 = thermal_expansion_coefficient(density_15_kg_l * 1000.0)
    dt = np.asarray(temperature_c, dtype=float) - FUEL_REFERENCE_TEMPERATURE_C
    return np.exp(-a15 * dt * (1.0 + 0.8 * a15 * dt))
