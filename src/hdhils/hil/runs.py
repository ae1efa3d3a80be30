"""A procedure's runs on the HILS loop (Ch.3 §3-3, Ch.4 §8-1-3): every run the procedure needs (each
mode, every SOC-search iteration, the emission cycle) a HIL run through the frame loop, fail
release and MDF4 log of ``hdhils hil`` (:mod:`hdhils.hil.loop`), one after another as on a rig.

The ECU: the reference ECU emulator in this process over python-can's virtual bus, in lock-step
(:func:`hdhils.hil.lockstep.run_lockstep`), or a process of its own on a loopback bus
(:class:`EmulatorRig`), each a new one for every run; or the actual ECU on a bus the procedure holds
(:class:`BusRig`), given ``settle_s`` to restart between runs. The model starts every run from the
procedure's initial state (the SOC searched, at rest); a run with gear positions (an MT's or AT's,
Ch.1 §11 (1); a record's) has them imposed on the model and sent to the ECU as the shift pattern
(:func:`hdhils.sim.parallel_sils.pattern_ports`). Each run's log is ``runs_dir/NAME.mf4`` (NAME
the mode and the run's number, ``city-1``), its record (:attr:`HilRuns.records`) names the log,
whether the run was valid and its fail-release events; a run with any event makes its mode or cycle
not valid (``Run.ecu_events``). docs/hil.md.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

from hdhils.errors import HdhilsError


class BusRig:
    """The ECU on a bus the procedure holds (an actual ECU, which restarts on its own in the settle
    time between runs): each run a :func:`hdhils.hil.loop.run_hil` on it."""

    def __init__(self, bus, interface, *, realtime: bool, wait_for_ecu_s: float, overrun_limit: int = 0,
                 max_jitter_s: float = 0.001, answer_timeout_s: float = 1.0):
        self.bus, self.interface, self.realtime = bus, interface, realtime
        self.settings = dict(wait_for_ecu_s=wait_for_ecu_s, overrun_limit=overrun_limit, max_jitter_s=max_jitter_s,
                             answer_timeout_s=answer_timeout_s)

    def run(self, ps, time_s, speed_kmh, *, frame_s: float, log, **options):
        from hdhils.hil.loop import run_hil

        return run_hil(ps, time_s, speed_kmh, bus=self.bus, interface=self.interface, frame_s=frame_s,
                       realtime=self.realtime, log=log, **self.settings, **options)


class EmulatorRig(BusRig):
    """The reference ECU emulator as a process of its own on a loopback bus, a new process for each
    run: the ECU starts anew with the model, as a rig's ECU restarts (one process for the whole
    procedure would carry its state from one run into the next)."""

    def __init__(self, vehicle: str, interface_file, frame_ms: float, constants, interface, **settings):
        super().__init__(None, interface, **settings)
        self.child_args = (vehicle, interface_file, frame_ms, constants)

    def run(self, ps, time_s, speed_kmh, *, frame_s: float, log, **options):
        from hdhils.hil.emulator_process import emulator_ended, emulator_process

        with emulator_process(*self.child_args) as (bus, _, child, errors):
            self.bus = bus
            try:
                return super().run(ps, time_s, speed_kmh, frame_s=frame_s, log=log, **options)
            except HdhilsError as e:
                emulator_ended(e, child, errors)
                raise
            finally:
                self.bus = None


def run_key(ps, time_s, speed_kmh, frame_s: float, ecu_record, options) -> str:
    """What makes a run the same run (its inputs): the parameter set, the trace, the frame, the ECU
    and the run's options (the initial SOC, the gradient, the reference ECU's constants), hashed."""
    import hashlib
    import json

    import numpy as np

    h = hashlib.sha256()
    h.update(ps.sha256().encode())
    for values in (time_s, speed_kmh, options.get("grade_pct")):
        h.update(np.ascontiguousarray(values if values is not None else [], dtype=float).tobytes())
    def plain(v):  # arrays as their numbers, a dataclass (the one heap's commands) by its fields: whole
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return np.asarray(v).tolist() if hasattr(v, "__len__") and not isinstance(v, str) else v

    rest = {k: plain(v) for k, v in sorted(options.items()) if k not in ("grade_pct", "progress")}
    h.update(json.dumps({"frame_s": frame_s, "ecu": ecu_record, "options": rest}, sort_keys=True, default=str).encode())
    return h.hexdigest()


def finished_run(path: Path, key: str):
    """``(run, record, provenance)`` of the finished run of inputs ``key`` logged in ``path``, or
    None (no log, a run that did not end, another run's log, a log changed since)."""
    from hdhils import provenance
    from hdhils.records import read_record
    from hdhils.sim.trace import Run

    if not path.is_file():
        return None
    made, _ = provenance.read(path)
    if made is None or made.get("run_key") != key or "figures" not in made:
        return None
    logged, figures = read_record(path), made["figures"]
    return Run(logged.time_s, dict(logged.columns), float(figures["fuel_l"]), float(figures["delta_ah"]),
               float(figures["storage_limited_s"]), tuple(made["record"]["events"])), made["record"], made


class HilRuns:
    """The ``simulate`` of a procedure whose runs are HIL runs (see the module): called as a model's
    ``simulate`` with ``run_name`` (the procedure names each run); ``records`` the runs made."""

    names_runs = True  # the procedures give each run its name (hdhils.procedures.fuel_economy.run_mode)

    def __init__(self, frame_s: float = 0.01, runs_dir: Path | None = None, command: str = "", ecu_record=None,
                 make_ecu=None, rig=None, settle_s: float = 0.0, resume: bool = False, interface=None):
        """``rig`` (:class:`BusRig`): the ECU on a bus; None: the reference ECU emulator in this
        process, lock-step, ``make_ecu(ps, frame_s, ecu_constants)`` giving its ECU (a
        :class:`hdhils.hil.emulator.FaultyEcu` to commission the fail release). ``settle_s``: the
        time the ECU is given between runs to restart. ``resume``: a run whose log in ``runs_dir``
        is a finished run of the same inputs is taken from its log, not made again (the procedure
        then goes as it went, to the first unfinished run). ``interface``: the lock-step runs' (the
        model's default if None; a rig has its own)."""
        self.frame_s, self.runs_dir, self.command = frame_s, None if runs_dir is None else Path(runs_dir), command
        self.ecu_record, self.make_ecu, self.rig, self.settle_s = ecu_record, make_ecu, rig, settle_s
        self.resume, self.interface = resume, interface
        self.records: list[dict] = []
        self.provenance: list[dict] = []  # each run's, its log's path under "log" when kept
        self.mode = "lock-step" if rig is None or not rig.realtime else "real time"

    def __call__(self, ps, time_s, speed_kmh, *, run_name: str | None = None, progress=None, **options):
        from hdhils import provenance
        from hdhils.hil.log import PieceLog
        from hdhils.sim.signals import channel_units

        name = run_name or f"run-{len(self.records) + 1}"
        key = run_key(ps, time_s, speed_kmh, self.frame_s, self.ecu_record, options)
        log, path = None, None
        prov = provenance.record("hil-run", command=self.command, model=provenance.model_identity(ps.model),
                                 ecu=self.ecu_record or provenance.ecu("emulator", bus="python-can virtual, in this "
                                                                                       "process"),
                                 ps=ps, valid=False, reasons=["the run had not ended when this log was saved"],
                                 mode=self.mode, frame_ms=self.frame_s * 1000.0, run=name, run_key=key)
        if self.runs_dir is not None:
            self.runs_dir.mkdir(parents=True, exist_ok=True)
            path = self.runs_dir / f"{name}.mf4"
            if self.resume and (kept := finished_run(path, key)) is not None:
                run, record, made = kept
                self.records.append({**record, "resumed": True})
                self.provenance.append({**made, "log": str(path)})
                return run
            interface = self.rig.interface if self.rig is not None else self.interface
            log = PieceLog(path, channel_units(ps.model), provenance.compact(prov),
                           data_bytes=8 if interface is None else interface.data_bytes)
        try:
            result = self._run_with_retry(name, ps, time_s, speed_kmh, log, dict(options, progress=progress))
        except BaseException:  # an interrupted run leaves no log: --resume makes it again
            if log is not None:
                log.abandon()
            raise
        run = dataclasses.replace(result.run, ecu_events=tuple(e.to_json() for e in result.state.events))
        record = {"run": name, "log": None if path is None else str(path), "valid": result.valid,
                  "reasons": result.reasons, "events": list(run.ecu_events), "frames": result.frames}
        prov.update(valid=result.valid, reasons=result.reasons, criteria=result.criteria,
                    figures={"fuel_l": run.fuel_l, "delta_ah": run.delta_ah,
                             "storage_limited_s": run.storage_limited_s},
                    record=record)
        if log is not None:
            log.close(run.time_s, run.channels, prov)
        self.records.append(record)
        self.provenance.append({**prov, "log": record["log"]})
        return run

    def _run_with_retry(self, name: str, ps, time_s, speed_kmh, log, options):
        """The run, after ``settle_s`` for the ECU to restart (but before the first); a run whose ECU
        did not answer from its start is made once more, then fails naming the run."""
        import time

        from hdhils.hil.lockstep import run_lockstep
        from hdhils.hil.loop import NO_ANSWER

        for attempt in (1, 2):
            if self.records or attempt == 2:
                time.sleep(self.settle_s)
            try:
                if self.rig is not None:
                    return self.rig.run(ps, time_s, speed_kmh, frame_s=self.frame_s, log=log, **options)
                ecu = None if self.make_ecu is None else self.make_ecu(ps, self.frame_s, options.get("ecu_constants"))
                return run_lockstep(ps, time_s, speed_kmh, frame_s=self.frame_s, log=log, ecu=ecu,
                                    interface=self.interface, channel=f"hdhils-runs-{id(self)}", **options)
            except HdhilsError as e:
                if not str(e).startswith(NO_ANSWER) or attempt == 2:
                    raise HdhilsError(f"run {name}: {e}" + (" (after one repeat)" if attempt == 2 else "")) from None
