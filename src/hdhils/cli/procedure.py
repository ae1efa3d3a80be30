"""What the commands that run the models share: the ECU and model their runs are made with (the
reference ECU model, an ECU or model FMU, HIL runs against the emulator or an ECU on a bus), each
checked before the work, and the end of a procedure command (its provenance, JSON and report)."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from hdhils.cli.common import frame_seconds, warn
from hdhils.errors import HdhilsError
from hdhils.fileio import earlier_report, write_files_atomically


@dataclass
class EcuFmu:
    side: object  # hdhils.fmi.ecu.FmuEcu
    ecu: dict  # the provenance's ECU record

    def reasons(self) -> list[str]:
        events = self.side.state.events
        return [f"fail release: {len(events)} event(s) (first: {events[0].port}, {events[0].cause} at "
                f"{events[0].time_s:.2f} s)"] if events else []

    def report(self) -> None:
        for e in self.side.state.events:
            print(f"  {e.time_s:.2f} s  {e.port} ({e.signal}): {e.cause}")
        if self.side.state.events:
            print("run INVALID: the ECU FMU's commands were released (docs/fmi.md)")


def ecu_fmu_side(args, ps) -> EcuFmu | None:
    """``--ecu-fmu`` of a command: the FMU, its binding and the side that steps it, checked before
    the work; None without the option."""
    from hdhils import provenance
    from hdhils.fmi.ecu import FmuEcu, fmu_description, fmu_identity, load_binding

    if args.ecu_fmu is None:
        if args.ecu_binding is not None:
            raise HdhilsError("--ecu-binding: goes with --ecu-fmu")
        if args.frame_ms is not None and getattr(args, "model_fmu", None) is None:
            raise HdhilsError("--frame-ms: goes with --ecu-fmu or --model-fmu")
        return None
    frame_ms = 10.0 if args.frame_ms is None else args.frame_ms
    if getattr(args, "fitted_constants", None):
        raise HdhilsError("--fitted-constants: the reference ECU's constants; --ecu-fmu replaces that ECU")
    frame_s = frame_seconds(frame_ms)
    path = Path(args.ecu_fmu)
    md = fmu_description(path)
    interface = load_binding(Path(args.ecu_binding) if args.ecu_binding else None, ps.model, md, path)
    side = FmuEcu(path, interface, md, frame_s=frame_s)
    binding = provenance.file_sha256(args.ecu_binding) if args.ecu_binding else "default"
    return EcuFmu(side, provenance.ecu("fmu", **fmu_identity(path, md), binding=interface.source,
                                       binding_sha256=binding, frame_ms=frame_ms))


@dataclass
class ModelFmu:
    simulate: object  # hdhils.fmi.plant.PlantFmuSimulate
    model: dict  # the provenance's model record
    ecu: dict  # the provenance's ECU record of its runs without --ecu-fmu: the reference ECU once a frame


def model_fmu_side(args, ps) -> ModelFmu | None:
    """``--model-fmu`` of a command: the plant FMU's ``simulate`` and the provenance's model record,
    the FMU, its binding and its start checked before the work (``args.frame_ms`` set to the FMU's
    step when not given); None without the option."""
    from hdhils import provenance
    from hdhils.fmi.instance import fmu_description, fmu_identity
    from hdhils.fmi.plant import FmuPlant, PlantFmuSimulate, load_plant_binding

    if getattr(args, "model_fmu", None) is None:
        if getattr(args, "model_binding", None) is not None:
            raise HdhilsError("--model-binding: goes with --model-fmu")
        return None
    path = Path(args.model_fmu)
    md = fmu_description(path)
    binding_path = Path(args.model_binding) if args.model_binding else None
    binding = load_plant_binding(binding_path, ps, md, path)
    step = getattr(md.defaultExperiment, "stepSize", None) if md.defaultExperiment is not None else None
    if args.frame_ms is None:
        args.frame_ms = float(step) * 1000.0 if step else 10.0
    elif step and abs(float(step) * 1000.0 - args.frame_ms) > 1e-9:
        raise HdhilsError(f"--frame-ms {args.frame_ms:g}: the model FMU {path.name} steps by {float(step) * 1000:g} ms "
                          "(its DefaultExperiment stepSize)")
    frame_s = frame_seconds(args.frame_ms)
    FmuPlant(path, md, binding, ps, frame_s=frame_s, soc_pct=None).close()  # it starts: before the work
    identity = fmu_identity(path, md)
    record = {"kind": "fmu", "name": identity["modelIdentifier"], **identity, "binding": binding.source,
              "binding_sha256": provenance.file_sha256(binding_path) if binding_path else "default",
              "frame_ms": args.frame_ms}
    return ModelFmu(PlantFmuSimulate(path, binding_path, frame_s), record,
                    provenance.ecu("reference-frame", frame_ms=args.frame_ms))


def procedure_runs(args, ps, stack=None):
    """The runs of a procedure (fuel-economy, emission-cycle): ``(wrap, ecu_record, model_record)``,
    ``wrap(simulate)`` the ``simulate`` its runs use (hdhils's model or ``--model-fmu``'s, with the
    reference ECU or ``--ecu-fmu``'s; HIL runs with ``--ecu emulator|can``,
    :func:`procedure_hil_runs`, whose bus ``stack`` holds), the provenance's ECU and
    model records (None: hdhils's own); every FMU checked and every bus opened now, before the work."""
    if getattr(args, "ecu", None) in ("emulator", "can"):
        return procedure_hil_runs(args, ps, stack)
    if getattr(args, "resume", False):
        raise HdhilsError("--resume: goes with --ecu emulator|can (the procedure's runs on the HILS loop)")
    model = model_fmu_side(args, ps)
    ecu, ecu_record = procedure_ecu(args, ps)
    if model is None:
        return ecu, ecu_record, None
    def wrap(simulate):
        runs = bound_like(model.simulate, simulate)
        return runs if ecu is None else ecu(runs)

    return wrap, ecu_record or model.ecu, model.model


def bound_like(runs, simulate):
    """``runs`` (a ``simulate`` in place of the procedure's) with the options the procedure bound to
    its ``simulate`` (a ``functools.partial``: the reference ECU's constants)."""
    import functools

    return functools.partial(runs, **simulate.keywords) if isinstance(simulate, functools.partial) else runs


def procedure_ecu(args, ps):
    """``--ecu-fmu`` of a procedure (fuel-economy, emission-cycle): ``(ecu, record)``, the function
    that makes the procedure's ``simulate`` run the FMU (a fresh instance per run,
    :class:`hdhils.fmi.ecu.FmuSimulate`) and the provenance's ECU record; the FMU and its binding
    checked now, before the work. ``(None, None)`` without the option."""
    from hdhils.fmi.ecu import FmuSimulate

    checked = ecu_fmu_side(args, ps)
    if checked is None:
        return None, None
    checked.side.close()  # the FMU and its binding load: each run makes its own instance
    path, binding, frame_s = Path(args.ecu_fmu), Path(args.ecu_binding) if args.ecu_binding else None, \
        checked.side.frame_s
    return (lambda simulate: FmuSimulate(simulate, path, binding, ps.model, frame_s)), checked.ecu


def released_warnings(result, runs=None) -> list[str]:
    """The procedure's runs whose ECU's commands were released (an ECU FMU's, or on the HILS loop),
    one line per mode or cycle; ``runs`` the HIL runs' records (:class:`hdhils.hil.runs.HilRuns`):
    the runs named, with their first event."""
    modes = getattr(result, "modes", None) or {"JE05": result}
    lines = [f"{name}: the ECU's commands were released in {sum(i.released > 0 for i in m.iterations)} of "
             f"{len(m.iterations)} run(s) ({m.released} event(s)): not valid (docs/fmi.md, docs/hil.md)"
             for name, m in modes.items() if m.released]
    for r in runs or ():
        if not r["valid"]:
            first = r["events"][0] if r["events"] else None
            lines.append(f"run {r['run']} INVALID: " + "; ".join(r["reasons"])
                         + (f" (first: {first['port']}, {first['cause']} at {first['time_s']:.2f} s)" if first else "")
                         + (f"; its log {r['log']}" if r["log"] else ""))
    return lines


def procedure_hil_runs(args, ps, stack):
    """``--ecu emulator|can`` of a procedure: ``(wrap, ecu_record, None)`` as
    :func:`procedure_runs` gives, every run a HIL run (:class:`HilRuns`): with
    ``--lockstep`` and the emulator, in this process over python-can's virtual bus; else on a bus
    the command holds for the whole procedure (``stack``, an ExitStack): the emulator as a process
    of its own on a loopback bus, or the actual ECU on ``--can-interface`` / ``--channel``. Each
    run's log in ``--report DIR/runs/``; ``wrap.records`` the runs."""
    from hdhils import provenance
    from hdhils.hil.interface import interface_for
    from hdhils.hil.runs import HilRuns

    for option, value in (("--ecu-fmu", args.ecu_fmu), ("--model-fmu", getattr(args, "model_fmu", None))):
        if value is not None:
            raise HdhilsError(f"{option}: --ecu {args.ecu} runs hdhils's model against that ECU (HIL runs)")
    if args.ecu == "can" and (args.can_interface is None or args.channel is None):
        raise HdhilsError("--ecu can: give the ECU's bus, --can-interface NAME --channel CH")
    for option, value in (("--can-interface", args.can_interface), ("--can-config", args.can_config)):
        if args.ecu != "can" and value is not None:
            raise HdhilsError(f"{option}: goes with --ecu can")
    if args.resume and not args.report:
        raise HdhilsError("--resume: give the --report DIR whose runs/ hold the interrupted procedure's runs")
    frame_ms = 10.0 if args.frame_ms is None else args.frame_ms
    frame_s = frame_seconds(frame_ms)
    interface = interface_for(ps.model, args.interface)
    rig, bus = hil_rig(args, ps, interface, frame_ms, stack)
    record = provenance.ecu("can" if args.ecu == "can" else "emulator", bus=bus, interface=interface.source,
                            interface_sha256=interface.sha256(), frame_ms=frame_ms,
                            mode="lock-step" if args.lockstep else "real time")
    runs = HilRuns(frame_s, Path(args.report) / "runs" if args.report else None, args.command_line, record, rig=rig,
                   settle_s=args.ecu_settle_s, resume=args.resume, interface=interface)

    def wrap(simulate):
        return bound_like(runs, simulate)

    wrap.records, wrap.provenance = runs.records, runs.provenance
    return wrap, record, None


def hil_rig(args, ps, interface, frame_ms: float, stack):
    """``(rig, description)``: how each run reaches the ECU (None: the emulator in this process,
    lock-step); a bus is opened now, before the work, and held by ``stack``."""
    from hdhils.hil.bus import can_options, need_hil_extra, open_bus
    from hdhils.hil.emulator_process import WAIT_FOR_ECU_S, WAIT_FOR_EMULATOR_S
    from hdhils.hil.runs import BusRig, EmulatorRig

    need_hil_extra()
    if args.ecu == "emulator" and args.lockstep:
        return None, "python-can virtual bus, in this process (lock-step)"
    settings = dict(realtime=not args.lockstep, overrun_limit=args.overrun_limit,
                    max_jitter_s=args.max_jitter_ms / 1000.0)
    if args.ecu == "emulator":
        wait = WAIT_FOR_EMULATOR_S if args.wait_for_ecu is None else args.wait_for_ecu
        rig = EmulatorRig(args.vehicle, args.interface, frame_ms, getattr(args, "fitted_constants", None), interface,
                          wait_for_ecu_s=wait, **settings)
        return rig, "the reference ECU emulator, a process of its own per run on a loopback bus (127.0.0.1)"
    bus = stack.enter_context(open_bus(args.can_interface, args.channel, args.bitrate, can_options(args.can_option),
                                       args.can_config))
    return BusRig(bus, interface, wait_for_ecu_s=WAIT_FOR_ECU_S if args.wait_for_ecu is None else args.wait_for_ecu,
                  **settings), f"the ECU on {args.can_interface} {args.channel}"


def procedure_provenance(args, artefact: str, result, ps, inputs, criteria_met: bool, ecu_kind: str = "reference",
                         upstream: dict | None = None, ecu_record: dict | None = None,
                         model_record: dict | None = None, hil_runs: list | None = None) -> dict:
    """The provenance of a procedure's result: valid when it passed (``result.passed``: its criteria
    and every prerequisite), the reasons naming what did not hold; the ECU ``ecu_record`` (an ECU
    FMU's) or of ``ecu_kind``; the model ``model_record`` (a model FMU's) or hdhils's own; the HIL
    runs' records (``hil_runs``, :class:`hdhils.hil.runs.HilRuns`) if the runs were made so."""
    from hdhils import provenance
    from hdhils.procedures.prerequisites import not_met_reasons

    reasons = not_met_reasons(criteria_met, result.prerequisites)
    return provenance.record(artefact, command=args.command_line,
                             model=model_record or provenance.model_identity(ps.model),
                             ecu=ecu_record or provenance.ecu(ecu_kind), ps=ps, inputs=inputs, valid=result.passed,
                             reasons=reasons, upstream=upstream, criteria_met=bool(criteria_met),
                             **({"hil_runs": hil_runs} if hil_runs is not None else {}))


def runs_by(args) -> str:
    """What a procedure's runs were made with, in words (its HILS-running prerequisite's evidence)."""
    model = f"the model FMU {Path(args.model_fmu).name}" if args.model_fmu else "hdhils's model"
    if args.ecu in ("emulator", "can"):
        ecu = "the reference ECU emulator" if args.ecu == "emulator" else \
            f"the ECU on {args.can_interface} {args.channel}"
        return f"{model} against {ecu} ({'lock-step' if args.lockstep else 'real-time'} HIL runs)"
    ecu = f"the ECU FMU {Path(args.ecu_fmu).name}" if args.ecu_fmu else "its reference ECU model for SILS"
    return f"{model} with {ecu} (SILS)"


def hil_runs(ecu) -> list | None:
    """The HIL runs' records of a procedure whose runs were HIL runs (``ecu`` from
    :func:`procedure_runs`), else None."""
    return getattr(ecu, "records", None)


def vehicle_inputs(vehicle: str, files) -> list[Path]:
    """A report's inputs: the vehicle's set (the embedded set's TOML, or the file given) and the
    ``files`` given (None: an option not used)."""
    from importlib import resources

    from hdhils.params.io import MODELS

    path = Path(str(resources.files("hdhils.params.data") / f"{vehicle}.toml")) if vehicle in MODELS else Path(vehicle)
    return [path] + [Path(f) for f in files if f]


def vehicle_name(vehicle: str) -> str:
    """The short name a report's title gives a vehicle argument."""
    from hdhils.params.io import MODELS

    return f"the embedded {vehicle} vehicle" if vehicle in MODELS else Path(vehicle).name


def finish_procedure(args, result, text: str, files: dict, report=None, warnings=None, prov=None) -> int:
    """The end of every procedure command: ``files`` (path -> content), the JSON (``--json``, with
    the provenance ``prov``) and the report (``--report``, ``report()`` builds it; ``prov`` in its
    manifest) written together after the work, nothing if one fails; the text printed, the set's
    warnings on stderr; exit 0 on PASS, else 3."""
    from hdhils import provenance
    from hdhils.report.html import render

    said = list(result.warnings if warnings is None else warnings)
    if args.json:
        doc = result.to_json() if prov is None else provenance.with_json(result.to_json(), prov)
        files[Path(args.json)] = json.dumps(doc, indent=1) + "\n"
    if args.report:
        built = report()
        # what stderr warns of, on the page too (each report's own wording where it has one)
        built.notes += [f"WARNING, the figures rest on a physically impossible map: {w}" for w in said
                        if not any(w in note for note in built.notes)]
        if prov is not None:
            built.manifest["provenance"] = prov
        if prov is not None and prov.get("hil_runs"):  # the runs on the HILS loop, each with its log
            built.tables.append(("Runs on the HILS loop (Ch.3 §3-3, Ch.4 §8-1-3, Ch.5 §5-1)",
                                 ["run", "valid", "fail-release events", "frames", "log", "reasons"],
                                 [[r["run"], "yes" if r["valid"] else "INVALID", str(len(r["events"])),
                                   str(r["frames"]), r["log"] or "not kept", "; ".join(r["reasons"])]
                                  for r in prov["hil_runs"]]))
        built.outputs = [str(p) for p in files]
        for name, content in render(built).items():
            files[Path(args.report) / name] = content
    replaced = earlier_report(args.report)
    write_files_atomically(files, [args.report])
    print(text, end="")
    if replaced:
        print(f"note: {replaced}")
    if prov is not None and ((prov.get("model") or {}).get("kind") == "fmu" or
                             (prov.get("ecu") or {}).get("kind") in ("fmu", "reference-frame")):
        print(f"ran: {provenance.describe_model(prov['model'])}; ECU: {prov['ecu']['description']}"
              + (f" ({Path(prov['ecu']['file']).name})" if "file" in prov["ecu"] else ""))
    warn(said)  # the procedure's own, after the work
    return 0 if result.passed else 3
