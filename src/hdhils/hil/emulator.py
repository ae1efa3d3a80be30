"""The reference ECU model for SILS (Ch.1 §7) as an ECU outside the model: it reads the model's
state by port name, as an actual ECU reads it from the bus, and gives its commands by port name,
once per frame (its timers advance by the frame, not by the model's 0.5 ms step). The "actual ECU"
for demos, tests and a lab's commissioning (``hdhils ecu-emulator``), for both models
(:func:`reference_ecu`).

:class:`EmulatorNode` puts it on a bus: it answers every complete set of the HILS's frames with its
commands. :class:`FaultyEcu` makes it misbehave from a given time on, to commission a rig's fail
release: it stops, sends a command beyond its limits, sends a frame that cannot be decoded, or
answers late.
"""
from __future__ import annotations

import time

import numpy as np

from hdhils.control.ecu_constants import applied
from hdhils.control.ecu_parallel import (choose_gear, ecu_params, ecu_state, ecu_step, motor_torque_command_nm,
                                        rolling_start, scheduled_gear)
from hdhils.control.ecu_series import series_ecu_params, series_ecu_state, series_ecu_step
from hdhils.control.pedals import pedal_force_n
from hdhils.errors import HdhilsError
from hdhils.plant import parallel as P
from hdhils.plant.engine import compile_engine, speed_interval
from hdhils.maps import CLAMP, bracket
from hdhils.plant.motor import compile_motor_levels, compile_motor_limits, levels_at
from hdhils.plant.motor_control import motor_control
from hdhils.sim.parallel_sils import _pedal_scales_n


def reference_ecu(ps, frame_s: float = 0.01, ecu_constants: dict | None = None):
    """The reference ECU of ``ps``'s model as an ECU outside the model."""
    return (ParallelEcu if ps.model == "parallel" else SeriesEcu)(ps, frame_s, ecu_constants)


class ParallelEcu:
    """``step(values) -> commands`` every ``frame_s`` (the reference ECU leaves the exhaust brake
    off and the motor in Table 4's mode, the settings it is made for); ``values`` by the ports of
    :func:`hdhils.sim.parallel_sils.frame_values`, commands by its ``COMMAND_PORTS`` and Table 2's
    names (``IG_In``, ``Fuel_cut`` besides ``firing``)."""

    # the model's ports it reads (besides the driver's; the twist rate for its active damping)
    READS = ("Speed_Out", "Ne_out", "Ni_rpm", "Eng_Tq", "MotorDriveTqMax", "MotorRegenTqMax", "RESS_SOC", "Motor_Rev",
             "RESS_Voltage")

    def __init__(self, ps, frame_s: float = 0.01, ecu_constants: dict | None = None, matched_shifts: bool = True):
        self.p = P.compile_parallel(ps).drive
        self.e = compile_engine(ps)
        self.q = applied(ecu_params(ps, engine=self.e, matched_shifts=matched_shifts), ecu_constants)
        self.limits = compile_motor_limits(ps)  # the ECU knows the motor's maps, for its levels
        self.levels = compile_motor_levels(ps, self.limits, self.q.assist_pct, self.q.regen_pct)
        self.c = ecu_state(2.0)
        self.started = False
        self.frame_s = float(frame_s)
        self.full_drive_n, self.full_brake_n = _pedal_scales_n(ps, self.p, self.q)
        self.motor_mode = float(motor_control(ps).mode)  # Table 4's sample, which the reference ECU is made for

    def _start(self, speed_kmh: float) -> None:
        """A run that starts rolling: gear and engine as the SILS run's, from the first frame's
        vehicle speed (as an ECU on a bus learns it)."""
        if speed_kmh > 0.0:
            rolling_start(self.q, self.c, speed_kmh)
        self.started = True

    def step(self, values: dict) -> dict:
        """The commands for ``values``. A run with a gear pattern (``shift_pattern`` 1, Ch.1 §11 (1)
        or a record's; :func:`hdhils.sim.parallel_sils.pattern_ports`) has the gear ``shift_p_in`` in
        place of the ECU's own choice, shifted as the closed loop shifts to a schedule."""
        p, q = self.p, self.q
        gear = values["shift_p_in"] if values.get("shift_pattern", 0.0) > 0.5 else None
        if not self.started:
            self._start(values["Speed_Out"])
        force = pedal_force_n(values["accelerator_pct"], values["brake_pct"], self.full_drive_n, self.full_brake_n)
        v_kmh = values["Speed_Out"]
        gear = float(choose_gear(q, self.c, v_kmh, self.frame_s) if gear is None else scheduled_gear(q, self.c, gear))
        k = int(np.flatnonzero(p.shift_axis == gear)[0])
        ne = values["Ne_out"]
        m = self.limits
        assist_nm, regen_nm, least_nm = levels_at(self.levels, bracket(m.speed_axis, values["Motor_Rev"], CLAMP),
                                                  bracket(m.voltage_axis, values["RESS_Voltage"], CLAMP))
        throttle, firing, starter, rev_control, rev_ref, motor_nm, clutch_pct, brake, level = ecu_step(
            q, self.e, self.c, force, v_kmh, values["v_ref_kmh"], ne, speed_interval(self.e, ne), values["Ni_rpm"],
            values["twist_rate_rad_s"], values["Eng_Tq"], values["MotorDriveTqMax"], values["MotorRegenTqMax"],
            assist_nm, regen_nm, p.rd, p.ratio[k], p.tm_eff[k] * p.diff_eff, p.motor_ratio, p.reduce_eff,
            values["RESS_SOC"], self.frame_s)
        # on the bus in Nm (Table 4's MotorTqRef_Nm), as the reference ECU inside the loop sends it
        motor_nm = motor_torque_command_nm(motor_nm, level, assist_nm, regen_nm, least_nm)
        return {"ACCkaido": throttle, "firing": float(firing), "IG_In": 1.0, "Fuel_cut": 0.0 if firing else 1.0,
                "ST_In": float(starter), "Rev_control_demand": float(rev_control), "Rev_demand": rev_ref,
                "Tq_Ref": motor_nm, "CL_q_1": clutch_pct, "BR_TQ_N": brake, "shift_p": gear,
                "Reduction_ON": self.motor_mode, "EXHB_In": 0.0}


class SeriesEcu:
    """The series reference ECU (:mod:`hdhils.control.ecu_series`) likewise: ``values`` by the ports
    of :func:`hdhils.sim.series_sils.frame_values`, commands by Table 3's names."""

    READS = ("Vehicle_Speed", "Eng_Ne", "Gen_speed", "MotorDriveTqMax", "MotorRegenTqMax", "RESS_SOC")

    def __init__(self, ps, frame_s: float = 0.01, ecu_constants: dict | None = None):
        from hdhils.plant.series import compile_series
        from hdhils.sim.series_sils import _pedal_scales_n as series_scales

        sp = compile_series(ps)
        p = sp.drive
        self.rd, self.ratio, self.eff, self.motor_num = p.rd, p.ratio[0], p.tm_eff[0] * p.diff_eff, sp.motor_num
        self.q = applied(series_ecu_params(ps), ecu_constants)
        self.c = series_ecu_state()
        self.frame_s = float(frame_s)
        self.full_drive_n, self.full_brake_n = series_scales(ps, sp)
        self.motor_mode = float(motor_control(ps).mode)

    def step(self, values: dict) -> dict:
        force = pedal_force_n(values["accelerator_pct"], values["brake_pct"], self.full_drive_n, self.full_brake_n)
        motor_nm, brake, firing, rev_control, rev_ref, speed_mode, gen_ref, power_kw, _ = series_ecu_step(
            self.q, self.c, force, values["Vehicle_Speed"], values["v_ref_kmh"], values["Eng_Ne"], values["Gen_speed"],
            values["twist_rate_rad_s"], values["MotorDriveTqMax"], values["MotorRegenTqMax"], self.rd, self.ratio,
            self.eff, self.motor_num, values["RESS_SOC"], self.frame_s)
        return {"ECU_Tq_ref_In": motor_nm, "BR_TQ_In": brake, "firing": float(firing), "Keyon_In": 1.0,
                "Fuel_cut": 0.0 if firing else 1.0, "Rev_control_demand": float(rev_control),
                "Rev_demand": rev_ref, "Engine_Start_active": float(speed_mode), "Gen_ref_rev": gen_ref,
                "ECU_ref_Power": power_kw, "Reduction_ON": self.motor_mode, "EXHB_In": 0.0}


FAULTS = ("stop", "range", "garbage", "late")


class FaultyEcu:
    """``ecu`` with a fault from ``after_s`` (counted in its frames) on: "stop" (silent), "range"
    (the interface's first command half its range beyond its maximum: a throttle of 150 % with the
    default parallel interface), "garbage" (a one-byte frame of the first ECU message), "late" (each answer
    ``late_s`` of wall time late)."""

    def __init__(self, ecu, fault: str, after_s: float, interface, late_s: float = 0.03):
        if fault not in FAULTS:
            raise HdhilsError(f"--fault: expected one of {', '.join(FAULTS)}, found {fault!r}")
        self.ecu, self.fault, self.after_s, self.late_s = ecu, fault, after_s, late_s
        self.frame_s, self.t = ecu.frame_s, 0.0
        self.garbage_id = interface.database.get_message_by_name(interface.messages("from_ecu")[0]).frame_id
        first = interface.from_ecu[0]
        self.range_port, self.range_value = first.port, first.maximum + 0.5 * (first.maximum - first.minimum)

    def step(self, values):
        now, self.t = self.t, self.t + self.frame_s
        commands = self.ecu.step(values)
        if now < self.after_s - 1e-9:
            return commands
        if self.fault == "stop":
            return None
        if self.fault == "range":  # the first command beyond its limits
            return {**commands, self.range_port: self.range_value}
        if self.fault == "late":
            time.sleep(self.late_s)
            return commands
        return [(self.garbage_id, b"\x01")]


class EmulatorNode:
    """The ECU's side of the bus: decodes the HILS frames to port values (the interface's to_ecu
    bindings, scale and offset undone), steps the ECU once a frame's set is complete and sends its
    commands (from_ecu). An ECU whose ``step`` gives None sends nothing that frame, one that gives a
    list sends those raw (frame id, data) frames."""

    def __init__(self, interface, ecu, bus):
        self.interface, self.ecu, self.bus = interface, ecu, bus
        self.values: dict = {}
        self.expected = set(interface.messages("to_ecu"))
        self.seen: set = set()
        self.steps = 0

    def take(self, msg) -> bool:
        """One frame from the bus; True when the set is complete and the ECU has answered."""
        from hdhils.hil.bus import send

        name = self.interface.message_name(msg.arbitration_id, msg.is_extended_id)
        known = self.interface.decode_plan.get(name)
        if known is None:  # not one of the model's messages
            return False
        decode, bound = known
        try:
            decoded = decode(bytes(msg.data))
        except Exception:  # cantools' decode errors: a frame it cannot read waits for the next one
            return False
        for port, signal, scale, offset in bound:
            self.values[port] = scale * float(decoded[signal]) + offset
        self.seen.add(name)
        if self.seen != self.expected:
            return False
        self.seen = set()
        self.steps += 1
        commands = self.ecu.step(self.values)
        if isinstance(commands, list):  # raw frames
            send(self.bus, commands)
        elif commands is not None:
            send(self.bus, self.interface.encode(commands, "from_ecu"))
        return True

    def service(self, timeout_s: float = 1.0) -> None:
        """Lock-step in one process: the frames of one set, then the answer."""
        while True:
            msg = self.bus.recv(timeout=timeout_s)
            if msg is None:
                raise TimeoutError("the HILS frames did not arrive")
            if self.take(msg):
                return

    def serve(self, idle_s: float) -> None:
        """As a process on the bus: answer every set until no frame has come for ``idle_s``."""
        while (msg := self.bus.recv(timeout=idle_s)) is not None:
            self.take(msg)
