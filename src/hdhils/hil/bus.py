"""The CAN bus of a HILS run (Ch.1 §3-4: the actual ECU connected to the HILS computer): any
python-can interface by configuration, and a loopback bus for the ECU emulator in a process of
its own.

``open_bus("socketcan", "can0")``, ``open_bus("pcan", "PCAN_USBBUS1", 500000)``, ``open_bus("vector",
"0", 500000, {"app_name": "CANalyzer"})``: python-can's interface names and their options, nothing
coded per interface. The bus is configured by what the command line says and nothing else:
python-can's own search (``CAN_CONFIG`` and the other ``CAN_*`` variables, ``~/.canrc``,
``can.ini``) is taken only when asked (``config="env"``), and a file of python-can's format only
when named (``config=FILE``, its ``[default]`` section under the command line's options): a
``receive_own_messages`` found in a ``~/.canrc`` made the HILS's frames come back to it. ``loopback_bus()`` serves python-can's virtual bus to other processes with
python-can-remote on 127.0.0.1 only (an ephemeral port): the HILS side uses the virtual bus in its
own process, the emulator connects as ``--can-interface remote --channel ws://127.0.0.1:PORT/``.
"""
from __future__ import annotations

import threading
from contextlib import contextmanager

from hdhils.errors import HdhilsError

LOOPBACK_HOST = "127.0.0.1"  # never another address: tests and the demo stay on this machine


def open_bus(interface: str, channel: str, bitrate: int | None = None, options: dict | None = None,
             config: str | None = None):
    """A python-can bus, or a clear error naming the interface and channel (a missing driver, an
    unknown interface, a channel that does not open); ``config`` None, "env" or a file (see the
    module)."""
    import can

    settings = {} if config in (None, "env") else bus_config_file(config)
    settings.update(options or {})
    if bitrate is not None:
        settings["bitrate"] = int(bitrate)
    try:
        return can.Bus(interface=interface, channel=channel, ignore_config=config != "env", **settings)
    except (can.CanError, ImportError, OSError, ValueError, TypeError, NotImplementedError) as e:
        known = ", ".join(sorted(can.VALID_INTERFACES))
        hint = "" if interface in can.VALID_INTERFACES else f" (python-can knows: {known})"
        raise HdhilsError(f"--can-interface {interface} --channel {channel}: python-can could not open the bus: "
                          f"{e}{hint}") from None


def send(bus, frames) -> list:
    """Send frames (:class:`hdhils.hil.interface.Frame`, or (frame id, data) for an 11-bit one),
    29-bit and CAN FD (with bit-rate switch) as each says; returns the python-can messages sent."""
    import can

    sent = []
    for frame in frames:
        frame_id, data, extended, fd = (*frame, False, False)[:4]
        msg = can.Message(arbitration_id=frame_id, data=data, is_extended_id=extended, is_fd=fd, bitrate_switch=fd)
        bus.send(msg)
        sent.append(msg)
    return sent


def bus_config_file(path: str) -> dict:
    """The ``[default]`` section of a python-can configuration file (``--can-config FILE``), its
    values as python-can reads them (numbers, true/false)."""
    import configparser

    import can.util

    parser = configparser.ConfigParser()
    try:
        if not parser.read(path):
            raise HdhilsError(f"--can-config {path}: no such file (or give 'env' for python-can's own search)")
    except configparser.Error as e:
        raise HdhilsError(f"--can-config {path}: expected a python-can configuration file, "
                          f"{str(e).splitlines()[0]}") from None
    if not parser.has_section("default"):
        raise HdhilsError(f"--can-config {path}: expected a [default] section (python-can's format), found "
                          f"{', '.join(parser.sections()) or 'none'}")
    return {key: can.util.cast_from_string(value) for key, value in parser["default"].items()}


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
    bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False, ignore_config=True)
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
