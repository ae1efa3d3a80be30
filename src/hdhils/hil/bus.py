"""The CAN bus of a HILS run (Ch.1 §3-4: the actual ECU connected to the HILS computer): any
python-can interface by configuration, and a loopback bus for the ECU emulator in a process of
its own.

``open_bus("socketcan", "can0")``, ``open_bus("pcan", "PCAN_USBBUS1", 500000)``, ``open_bus("vector",
"0", 500000, {"app_name": "CANalyzer"})``: python-can's interface names and their options, nothing
coded per interface. ``loopback_bus()`` serves python-can's virtual bus to other processes with
python-can-remote on 127.0.0.1 only (an ephemeral port): the HILS side uses the virtual bus in its
own process, the emulator connects as ``--can-interface remote --channel ws://127.0.0.1:PORT/``.
"""
from __future__ import annotations

import threading
from contextlib import contextmanager

from hdhils.errors import HdhilsError

LOOPBACK_HOST = "127.0.0.1"  # never another address: tests and the demo stay on this machine


def open_bus(interface: str, channel: str, bitrate: int | None = None, options: dict | None = None):
    """A python-can bus, or a clear error naming the interface and channel (a missing driver, an
    unknown interface, a channel that does not open)."""
    import can

    config = dict(options or {})
    if bitrate is not None:
        config["bitrate"] = int(bitrate)
    try:
        return can.Bus(interface=interface, channel=channel, **config)
    except (can.CanError, ImportError, OSError, ValueError, TypeError, NotImplementedError) as e:
        known = ", ".join(sorted(can.VALID_INTERFACES))
        hint = "" if interface in can.VALID_INTERFACES else f" (python-can knows: {known})"
        raise HdhilsError(f"--can-interface {interface} --channel {channel}: python-can could not open the bus: "
                          f"{e}{hint}") from None


def send(bus, frames) -> list:
    """Send (frame id, data) frames; returns the python-can messages as sent (for the log)."""
    import can

    sent = []
    for frame_id, data in frames:
        msg = can.Message(arbitration_id=frame_id, data=data, is_extended_id=False)
        bus.send(msg)
        sent.append(msg)
    return sent


@contextmanager
def loopback_bus(channel: str):
    """``(bus, url)``: python-can's virtual bus ``channel`` in this process, served to other
    processes at ``url`` by python-can-remote, listening on 127.0.0.1 only."""
    import can

    try:
        from can_remote.server import RemoteServer
    except ImportError:
        raise HdhilsError("--with-emulator needs python-can-remote (pip install 'hdhils[hil]')") from None
    class Server(RemoteServer):
        def handle_error(self, request, client_address):  # a client gone (the emulator ended): not news
            pass

    server = Server(host=LOOPBACK_HOST, port=0, interface="virtual", channel=channel, receive_own_messages=False)
    thread = threading.Thread(target=server.serve_forever, name="hdhils-loopback-bus", daemon=True)
    thread.start()
    bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    try:
        yield bus, f"ws://{LOOPBACK_HOST}:{server.server_address[1]}/"
    finally:
        bus.shutdown()
        server.shutdown()
        server.server_close()


def need_hil_extra() -> None:
    """The HIL extra's libraries installed, or the command that installs them."""
    from importlib.util import find_spec

    missing = [name for name, module in (("python-can", "can"), ("cantools", "cantools"),
                                         ("python-can-remote", "can_remote")) if find_spec(module) is None]
    if missing:
        raise HdhilsError(f"this command needs {', '.join(missing)}: python -m pip install 'hdhils[hil]'")


def can_options(pairs) -> dict:
    """``--can-option KEY=VALUE`` as python-can keywords (numbers and true/false converted)."""
    out = {}
    for pair in pairs or ():
        key, sep, text = pair.partition("=")
        if not sep or not key:
            raise HdhilsError(f"--can-option: expected KEY=VALUE, found {pair!r}")
        value: object = text
        if text.lower() in ("true", "false"):
            value = text.lower() == "true"
        else:
            for kind in (int, float):
                try:
                    value = kind(text)
                    break
                except ValueError:
                    pass
        out[key] = value
    return out
