"""What every FMU hdhils runs needs, loaded with FMPy: the model description checked (a
co-simulation FMU of FMI 2.0 or 3.0), its identity for the provenance, and an instance started and
freed, its log messages kept (an FMU's own reason for a failing call), whose calls are the same for
both versions (:class:`Instance`: an FMI 3.0 FMU's ``Float64`` is FMI 2.0's ``Real``)."""
from __future__ import annotations

import hashlib
from pathlib import Path

from hdhils.errors import HdhilsError
from hdhils.fmi import need_fmi_extra

# FMUs this process has loaded (their number): a command that loaded one ends without the
# interpreter's teardown (hdhils.cli.main): a pythonfmu FMU's library, loaded into this
# interpreter, aborted the process at its exit in about 2 of 10 runs ("corrupted double-linked
# list"), whether or not it had been unloaded
LOADED = [0]
# Ctrl-C while an FMU instance is open: a pythonfmu FMU's Python runs inside this interpreter, and
# Python's own handler raised KeyboardInterrupt inside the FMU's doStep, which the FMU turned into a
# failing step ("Fatal py exception"): an ECU FMU's commands released and the run going on, a plant
# FMU's run ended as failed. Noted here instead and raised after the FMU's call (Instance.do_step).
_INTERRUPT = {"open": 0, "pending": False, "previous": None}


def _note_interrupt(signum, frame) -> None:
    _INTERRUPT["pending"] = True


def _hold_interrupts(open_: bool) -> None:
    """Count an instance opened (or closed); the first installs the noting handler, the last puts
    the previous one back (only the main thread can)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return
    if open_:
        _INTERRUPT["open"] += 1
        if _INTERRUPT["open"] == 1:
            _INTERRUPT["previous"] = signal.signal(signal.SIGINT, _note_interrupt)
    elif _INTERRUPT["open"] > 0:
        _INTERRUPT["open"] -= 1
        if _INTERRUPT["open"] == 0:
            signal.signal(signal.SIGINT, _INTERRUPT["previous"])
            if _INTERRUPT["pending"]:
                _INTERRUPT["pending"] = False
                raise KeyboardInterrupt


def _raise_if_interrupted() -> None:
    if _INTERRUPT["pending"]:
        _INTERRUPT["pending"] = False
        raise KeyboardInterrupt


def fmu_description(path: Path):
    """FMPy's model description of a co-simulation FMU, or a one-line error naming the file."""
    need_fmi_extra("fmpy")
    from fmpy import read_model_description

    path = Path(path)
    if not path.is_file():
        raise HdhilsError(f"{path}: cannot read (No such file or directory)")
    try:
        md = read_model_description(str(path))
    except Exception as e:  # FMPy's own errors for a file that is not an FMU
        raise HdhilsError(f"{path}: expected an FMU (FMI 2.0 or 3.0 co-simulation), {first_line(e)}") from None
    if md.coSimulation is None:
        raise HdhilsError(f"{path}: an FMU without co-simulation (FMI {md.fmiVersion} model exchange only); "
                          "expected co-simulation")
    if md.fmiVersion not in ("2.0", "3.0"):
        raise HdhilsError(f"{path}: an FMI {md.fmiVersion} FMU; this version runs FMI 2.0 and 3.0 co-simulation")
    return md


def is_real(v) -> bool:
    """A variable of a real number (FMI 2.0 ``Real``, FMI 3.0 ``Float64``)."""
    return v.type in ("Real", "Float64")


def fmu_identity(path: Path, md) -> dict:
    """What names an FMU in a run's provenance: its file's hash, modelIdentifier, GUID, FMI version."""
    return {"file": str(path), "sha256": hashlib.sha256(Path(path).read_bytes()).hexdigest(),
            "modelIdentifier": md.coSimulation.modelIdentifier, "guid": md.guid, "fmiVersion": md.fmiVersion}


def first_line(e: Exception) -> str:
    return str(e).splitlines()[0] if str(e) else type(e).__name__


class Instance:
    """A started co-simulation instance of the FMU at ``path`` (``fmu``: FMPy's ``FMU2Slave`` or
    ``FMU3Slave``), its ``parameters`` (value reference -> value) and ``strings`` (String
    parameters) set before initialization; ``messages`` the FMU's log. ``set_real``, ``get_real``
    and ``do_step`` call either version; ``close()`` frees it and its unzipped files."""

    def __init__(self, path: Path, md, name: str, start_s: float = 0.0, parameters: dict | None = None,
                 strings: dict | None = None):
        from fmpy import extract

        self.path, self.messages, self.fmu = Path(path), [], None
        self.unzipped = extract(str(self.path))
        LOADED[0] += 1
        _hold_interrupts(True)
        try:
            initialize = (self._instantiate3 if md.fmiVersion == "3.0" else self._instantiate2)(md, name, start_s)
            if parameters:
                self.set_real(list(parameters), list(parameters.values()))
            if strings:
                self.fmu.setString(list(strings), list(strings.values()))
            initialize()
            self.fmu.exitInitializationMode()
        except Exception as e:  # a missing platform binary, an FMU that will not instantiate
            reason = self.reason(e)
            self.close()
            raise HdhilsError(f"{self.path}: the FMU does not start: {reason}") from None

    def _instantiate2(self, md, name: str, start_s: float):
        """An FMI 2.0 instance, its messages kept (FMPy's default logger prints them on stdout);
        returns the call that enters its initialization."""
        from ctypes import byref

        from fmpy import calloc, free
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda component, instance, status, category, message: self.messages.append(
                message.decode("utf-8", "replace")))
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self._callbacks))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipped,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=start_s)
        self.set_real, self.get_real = self.fmu.setReal, self.fmu.getReal
        return self.fmu.enterInitializationMode

    def _instantiate3(self, md, name: str, start_s: float):
        """An FMI 3.0 instance, its messages kept; returns the call that enters its initialization."""
        from fmpy.fmi3 import FMU3Slave

        def keep(environment, status, category, message):
            self.messages.append(message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message))

        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=self.unzipped,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(loggingOn=True, logMessage=keep)
        self.set_real, self.get_real = self.fmu.setFloat64, self.fmu.getFloat64
        return lambda: self.fmu.enterInitializationMode(startTime=start_s)

    def do_step(self, t: float, step_s: float) -> None:
        """One step; a Ctrl-C during it (noted, see :data:`_INTERRUPT`) raised after it, whether the
        FMU's call failed for it or not."""
        try:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step_s)
        finally:
            _raise_if_interrupted()

    def reason(self, e: Exception) -> str:
        """A failed call's reason: FMPy's, and the FMU's last message if it logged one."""
        return first_line(e) + (f" ({self.messages[-1]})" if self.messages else "")

    def close(self) -> None:
        import shutil

        if self.fmu is not None:
            try:
                self.fmu.terminate()
                # the instance freed, its shared library left loaded (FMPy's freeInstance also unloads
                # it): a pythonfmu FMU's library runs inside this interpreter, and unloading it
                # aborted the process at its exit in 2 of 10 runs ("corrupted double-linked list")
                free = getattr(self.fmu, "fmi2FreeInstance", None) or self.fmu.fmi3FreeInstance
                free(self.fmu.component)
            except Exception:  # an FMU that failed may refuse to terminate: its instance goes with the process
                pass
            self.fmu = None
        if self.unzipped is not None:
            shutil.rmtree(self.unzipped, ignore_errors=True)
            self.unzipped = None
            _hold_interrupts(False)
