"""Electric storage device: capacitor (Kokujikan No. 281, Ch.1 §6-3; ``RESS_change`` = 1 of the
switch settings of Table 4).

The document gives the equations of the battery and, for the capacitor, only its parameters
(Attached Sheets 1 and 2): capacity ``capacity`` [F], maximum voltage in regular use
``cap_max_vol`` [V], maximum voltage while charging ``cap_max_vol_ch`` [V], internal resistance
``capa_r`` [Ohm] and the initial state of charge ``initial_capa_capacity`` [%]. hdhils models an
ideal capacitor behind its internal resistance, with the power equation of §6-3:

    P = Vs I = (Vo - R I) I,    dVo/dt = -I / C

and, while charging, the terminal voltage held at ``cap_max_vol_ch`` (the current limited; the
time at the limit is counted, see :mod:`hdhils.plant.driveline`).

SOC, which the document does not define for a capacitor, has two readings (``soc_reading``):

``"voltage"`` (default)
    SOC = Vo / cap_max_vol x 100. The capacitor is then exactly the battery model with an open
    voltage rising linearly from 0 to ``cap_max_vol`` over 0-100 %, the resistance ``capa_r`` and
    a rated capacity of C x cap_max_vol / 3600 Ah (the coulomb count of §6-3 moves Vo by I dt / C).
    Attached Sheet 1's 93 % gives 306.9 V, inside its motor maps' 210-350 V and beside its
    battery's 285 V.
``"energy"``
    SOC = (Vo / cap_max_vol)^2 x 100, the stored energy over the energy at ``cap_max_vol``
    (93 % is then 318.2 V).
"""
from __future__ import annotations

import math

import numpy as np

from hdhils.kernel import inlined

SOC_READINGS = ("voltage", "energy")


@inlined
def open_voltage_by_energy_v(soc_pct, max_v):
    """Vo for an energy SOC: max_v x sqrt(SOC / 100)."""
    return max_v * math.sqrt(max(soc_pct, 0.0) / 100.0)


@inlined
def energy_soc_pct(open_voltage_v, max_v):
    """SOC = (Vo / max_v)^2 x 100."""
    r = open_voltage_v / max_v
    return r * r * 100.0


def capacitor_maps(ps) -> dict:
    """The storage record's fields for the capacitor of ``ps`` read as a battery (the "voltage"
    reading): SOC axis 0/100 %, open voltage 0/cap_max_vol, resistance capa_r, capacity in Ah."""
    max_v, r = float(ps["cap_max_vol"]), float(ps["capa_r"])
    return {"soc_axis": np.array([0.0, 100.0]), "ov_dis": np.array([0.0, max_v]), "ov_ch": np.array([0.0, max_v]),
            "r_dis": np.array([r, r]), "r_ch": np.array([r, r]), "capacity_ah": float(ps["capacity"]) * max_v / 3600.0}
