"""The reference ECU emulator as a process of its own on a loopback bus (python-can-remote on
127.0.0.1): the ECU of ``hdhils hil --with-emulator`` and of a procedure's HIL runs
(:class:`hdhils.hil.runs.EmulatorRig`), each started as ``hdhils ecu-emulator``."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from contextlib import contextmanager

from hdhils.errors import HdhilsError

WAIT_FOR_EMULATOR_S = 120.0  # a first run's emulator loads (or compiles) the reference ECU's functions
WAIT_FOR_ECU_S = 10.0  # an ECU on a bus answers its first frame at once, or is not there


def emulator_ended(error: HdhilsError, child, errors) -> None:
    """A run's error when the emulator's process has ended: raised again with its exit code and the
    last line it said (else nothing: the error stands as it is)."""
    if child.poll() is None:
        return
    errors.seek(0)
    said = errors.read().strip().splitlines()
    raise HdhilsError(f"{error}; the emulator ended (exit {child.returncode})" + (f": {said[-1]}" if said else "")) \
        from None


@contextmanager
def emulator_process(vehicle: str, interface_file: str | None, frame_ms: float, constants: str | None):
    """The reference ECU emulator as a process of its own on a loopback bus (python-can-remote on
    127.0.0.1): ``(bus, description)`` of the HILS's side."""
    from hdhils.hil.bus import loopback_bus

    with loopback_bus(f"hdhils-hil-{os.getpid()}") as (bus, url), tempfile.TemporaryFile("w+") as errors:
        cmd = [sys.executable, "-m", "hdhils", "ecu-emulator", vehicle, "--can-interface", "remote", "--channel", url,
               "--frame-ms", f"{frame_ms:g}"]
        if interface_file:
            cmd += ["--interface", interface_file]
        if constants:
            cmd += ["--fitted-constants", constants]
        child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=errors)
        try:
            yield bus, f"the reference ECU emulator (process {child.pid}) over {url}", child, errors
        finally:
            if child.poll() is None:
                child.terminate()
                try:
                    child.wait(5)
                except subprocess.TimeoutExpired:
                    child.kill()
