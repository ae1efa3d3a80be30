"""The reference ECU model for SILS (Ch.1 §7) as an ECU outside the model: it reads the model's
state by port name, as an actual ECU reads it from the bus, and gives its commands by port name,
once per frame (its timers advance by the frame, not by the model's 0.5 ms step). The "actual ECU"
for demos, tests and a lab's commissioning; parallel model only in this version.
"""
from __future__ import annotations

import numpy as np

from hdhils.control.ecu_constants import applied
from hdhils.control.ecu_parallel import choose_gear, ecu_params, ecu_state, ecu_step, rolling_start
from hdhils.errors import HdhilsError
from hdhils.plant import parallel as P
from hdhils.plant.engine import compile_engine, speed_interval
from hdhils.plant.motor_control import motor_control
from hdhils.sim.parallel_sils import _pedal_scales_n


class ReferenceEcu:
    """``step(values) -> commands`` every ``frame_s``; ``values`` by the ports of
    :func:`hdhils.sim.parallel_sils.frame_values`, commands by :data:`COMMAND_PORTS` and Table 2's
    names (``IG_In``, ``Fuel_cut`` besides ``firing``)."""

    def __init__(self, ps, frame_s: float = 0.01, ecu_constants: dict | None = None, start_speed_kmh: float = 0.0):
        if ps.model != "parallel":
            raise HdhilsError(f"the ECU emulator has the parallel reference ECU only; the {ps.model} one is not in "
                              "this version")
        self.p = P.compile_parallel(ps).drive
        self.e = compile_engine(ps)
        self.q = applied(ecu_params(ps, engine=self.e), ecu_constants)
        self.c = ecu_state(2.0)
        if start_speed_kmh > 0.0:
            rolling_start(self.q, self.c, start_speed_kmh)
        self.frame_s = float(frame_s)
        self.full_drive_n, self.full_brake_n = _pedal_scales_n(ps, self.p, self.q)
        self.motor_mode = float(motor_control(ps).mode)  # Table 4's sample, which the reference ECU is made for

    def step(self, values: dict) -> dict:
        p, q = self.p, self.q
        force = values["accelerator_pct"] / 100.0 * self.full_drive_n - values["brake_pct"] / 100.0 * self.full_brake_n
        v_kmh = values["Speed_Out"]
        gear = float(choose_gear(q, self.c, v_kmh, self.frame_s))
        k = int(np.flatnonzero(p.shift_axis == gear)[0])
        ne = values["Ne_out"]
        throttle, firing, starter, rev_control, rev_ref, motor_nm, clutch_pct, brake = ecu_step(
            q, self.e, self.c, force, v_kmh, values["v_ref_kmh"], ne, speed_interval(self.e, ne), values["Ni_rpm"],
            values["twist_rate_rad_s"], values["Eng_Tq"], values["MotorDriveTqMax"], values["MotorRegenTqMax"], p.rd,
            p.ratio[k], p.tm_eff[k] * p.diff_eff, p.motor_ratio, p.reduce_eff, values["RESS_SOC"], self.frame_s)
        return {"ACCkaido": throttle, "firing": float(firing), "IG_In": 1.0, "Fuel_cut": 0.0 if firing else 1.0,
                "ST_In": float(starter), "Rev_control_demand": float(rev_control), "Rev_demand": rev_ref,
                "Tq_Ref": motor_nm, "CL_q_1": clutch_pct, "BR_TQ_N": brake, "shift_p": gear,
                "Reduction_ON": self.motor_mode}
