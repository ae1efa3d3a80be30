"""A HILS run in lock-step over a CAN bus (Ch.1 §1, §9): every frame the model's state goes to the
ECU as the interface's frames, the model waits for the ECU's answer, and the ECU's commands, after
the interface's fail release, drive the model over the next frame. Deterministic: the wall clock
plays no part (``--lockstep``; real time is measured by benchmarks, not tests).

In this version the ECU is the reference ECU emulator (:class:`hdhils.hil.emulator.ReferenceEcu`)
on a second python-can bus object of the same channel in this process (the virtual interface
in-process); parallel model only.
"""
from __future__ import annotations

from dataclasses import dataclass

from hdhils.hil.interface import CommandState, Interface, default_interface


@dataclass
class LockstepResult:
    run: object
    state: CommandState  # the fail release: events, valid
    frames: int


def _bus(channel: str):
    import can

    return can.Bus(interface="virtual", channel=channel, receive_own_messages=False)


def _send(bus, frames) -> None:
    import can

    for frame_id, data in frames:
        bus.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))


class EmulatorNode:
    """The ECU's side of the bus: decodes the HILS frames to port values (the interface's to_ecu
    bindings, scale and offset undone), steps the emulator, sends its commands (from_ecu). An ECU
    whose ``step`` gives None sends nothing that frame, one that gives a list sends those raw
    (frame id, data) frames: how the tests make an ECU stop or send garbage."""

    def __init__(self, interface: Interface, ecu, bus):
        self.interface, self.ecu, self.bus = interface, ecu, bus
        self.values: dict = {}

    def service(self) -> None:
        expected = set(self.interface.messages("to_ecu"))
        seen = set()
        db = self.interface.database
        while seen != expected:
            msg = self.bus.recv(timeout=1.0)
            if msg is None:
                raise TimeoutError("the HILS frames did not arrive")
            message = db.get_message_by_frame_id(msg.arbitration_id)
            decoded = message.decode(msg.data)
            for b in self.interface.to_ecu:
                if b.message == message.name:
                    self.values[b.port] = b.model_value(decoded[b.signal])
            seen.add(message.name)
        commands = self.ecu.step(self.values)
        if commands is None:  # a silent ECU (fault injection: it stopped)
            return
        if isinstance(commands, list):  # raw frames (fault injection: garbage)
            _send(self.bus, commands)
            return
        _send(self.bus, self.interface.encode(commands, "from_ecu"))


def run_lockstep(ps, time_s, speed_kmh, *, interface: Interface | None = None, frame_s: float = 0.01,
                 log_rate_hz: float = 10.0, soc_pct: float | None = None, ecu_constants: dict | None = None,
                 channel: str = "hdhils-lockstep", ecu=None) -> LockstepResult:
    """The model over the speed trace against ``ecu`` (the reference ECU emulator if None), frame
    by frame over the virtual bus ``channel``, through ``interface`` (the model's default if None)."""
    from hdhils.hil.emulator import ReferenceEcu
    from hdhils.sim.parallel_sils import simulate

    interface = interface or default_interface(ps.model)
    ecu = ecu or ReferenceEcu(ps, frame_s, ecu_constants, float(speed_kmh[0]))
    state = CommandState(interface, started_s=float(time_s[0]))
    frames = [0]
    with _bus(channel) as hils_bus, _bus(channel) as ecu_bus:
        node = EmulatorNode(interface, ecu, ecu_bus)

        def external_ecu(t, values):
            _send(hils_bus, interface.encode(values))
            node.service()
            while (msg := hils_bus.recv(timeout=0.0)) is not None:
                state.receive(msg.arbitration_id, msg.data, t)
            commands = state.commands(t)
            commands["firing"] = float(commands.get("IG_In", 1.0) > 0.5 and commands.get("Fuel_cut", 0.0) < 0.5)
            frames[0] += 1
            return commands

        run = simulate(ps, time_s, speed_kmh, soc_pct=soc_pct, ecu_constants=ecu_constants, log_rate_hz=log_rate_hz,
                       external_ecu=external_ecu, frame_s=frame_s)
    return LockstepResult(run, state, frames[0])
