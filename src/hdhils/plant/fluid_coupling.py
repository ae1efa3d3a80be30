"""Fluid coupling / torque converter (Kokujikan No. 281, Ch.1 §6-4 (2); Table 2 input ``F_coup_on``,
Table 4 switch ``F_coup_ON``; maps of Attached Sheet 1).

The pump turns with the engine, the turbine (``jt``) with the transmission input. With the speed
ratio e = N_turbine / N_pump (r/min), the pump absorbs

    T_pump = C(e) x N_pump^2          (capacity ``tq_y_y`` [Nm/(r/min)^2] over ``tq_y_e``)

and the turbine gives T_turbine = t(e) x T_pump (torque ratio ``tq_t_t`` over ``tq_t_e``; 1 for a
fluid coupling, above 1 at low e for a torque converter). When the turbine runs faster than the
pump (coasting) the flow reverses: e = N_pump / N_turbine, the turbine is braked by
C(e) x N_turbine^2 and the pump driven by the same torque (torque ratio 1; the document gives no
reverse maps). The lock-up clutch (``Lock_up``, ``Lock_Up_TQ_MAX``) bridges pump and turbine as a
friction clutch (:mod:`hdhils.plant.driveline`). Attached Sheet 1's capacity map is all zeros (the
sheets' vehicle has no coupling: ``F_coup_ON`` fixed 0), so a vehicle with a coupling brings its
own maps.
"""
from __future__ import annotations


from hdhils.kernel import inlined

from hdhils.maps import CLAMP, along, bracket


@inlined
def coupling_torques_nm(e_axis, capacity, ratio_axis, torque_ratio, n_p, n_t):
    """(torque the pump takes from the engine, torque the turbine gives the input side) [Nm] at the
    pump's and the turbine's speeds ``n_p``, ``n_t`` [r/min]."""
    if n_p >= n_t:
        if n_p <= 0.0:
            return 0.0, 0.0
        e = max(n_t, 0.0) / n_p
        t_pump = along(capacity, bracket(e_axis, e, CLAMP)) * n_p * n_p
        return t_pump, along(torque_ratio, bracket(ratio_axis, e, CLAMP)) * t_pump
    e = max(n_p, 0.0) / n_t
    t = -along(capacity, bracket(e_axis, e, CLAMP)) * n_t * n_t  # reversed flow: the turbine drives the pump
    return t, t
