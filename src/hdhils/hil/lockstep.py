"""A HILS run in lock-step against the reference ECU emulator in this process, over python-can's
virtual bus (Ch.1 §1, §9): deterministic, no wall clock, no second process — what tests and the
equivalence benchmark run. ``hdhils hil`` runs the emulator as a process of its own
(:mod:`hdhils.hil.loop`)."""
from __future__ import annotations

from hdhils.hil.emulator import EmulatorNode, reference_ecu
from hdhils.hil.interface import Interface, default_interface
from hdhils.hil.loop import HilResult, run_hil


def _bus(channel: str):
    import can

    return can.Bus(interface="virtual", channel=channel, receive_own_messages=False, ignore_config=True)


def run_lockstep(ps, time_s, speed_kmh, *, interface: Interface | None = None, frame_s: float = 0.01,
                 channel: str = "hdhils-lockstep", ecu=None, **options) -> HilResult:
    """The model over the speed trace against ``ecu`` (the reference ECU emulator if None), frame
    by frame over the virtual bus ``channel``, through ``interface`` (the model's default if None);
    ``options`` as for :func:`hdhils.hil.loop.run_hil`."""
    interface = interface or default_interface(ps.model)
    ecu = ecu or reference_ecu(ps, frame_s, options.get("ecu_constants"))
    with _bus(channel) as hils_bus, _bus(channel) as ecu_bus:
        return run_hil(ps, time_s, speed_kmh, bus=hils_bus, interface=interface, frame_s=frame_s, realtime=False,
                       node=EmulatorNode(interface, ecu, ecu_bus), **options)
