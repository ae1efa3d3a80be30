"""Electric storage device: battery (Kokujikan No. 281, Ch.1 §6-3).

    P = Vs * I = (Vo - Ri * I) * I
    SOC = SOC_initial - integral(I / (C_nominal * 3600) dt) * 100

P charged/discharged power [W] (discharge > 0), Vs terminal voltage [V], I current [A]
(discharge > 0), Vo open voltage [V] and Ri internal resistance [Ohm] from their maps vs SOC
(separate discharge and charge maps), C_nominal rated capacity [Ah]; coulomb efficiency 100 %.
"""
from __future__ import annotations

import math


from hdhils.kernel import inlined


@inlined
def current_for_power_a(power_w, open_voltage_v, resistance_ohm):
    """The current I that delivers ``power_w`` at the terminals: the root of
    Ri*I^2 - Vo*I + P = 0 nearer zero, (Vo - sqrt(Vo^2 - 4*Ri*P)) / (2*Ri).

    Returns (current, limited): above the largest power the battery can give, Vo^2 / (4*Ri),
    the current of that maximum, Vo / (2*Ri), and ``limited`` True.
    """
    if resistance_ohm <= 0.0:
        return power_w / open_voltage_v, False
    disc = open_voltage_v * open_voltage_v - 4.0 * resistance_ohm * power_w
    if disc < 0.0:
        return open_voltage_v / (2.0 * resistance_ohm), True
    # written as 2P / (Vo + sqrt(disc)) to keep precision when Ri*P << Vo^2; no power, no current (an
    # empty capacitor at rest: Vo = 0)
    den = open_voltage_v + math.sqrt(disc)
    return (2.0 * power_w / den if den > 0.0 else 0.0), False


@inlined
def terminal_voltage_v(open_voltage_v, resistance_ohm, current_a):
    """Vs = Vo - Ri * I."""
    return open_voltage_v - resistance_ohm * current_a


@inlined
def soc_step_pct(soc_pct, current_a, dt_s, capacity_ah):
    """One step of the coulomb count: SOC - I * dt / (C * 3600) * 100."""
    return soc_pct - current_a * dt_s / (capacity_ah * 3600.0) * 100.0
