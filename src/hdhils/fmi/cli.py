"""The FMU options and commands of the ``hdhils`` command line: ``--ecu-fmu`` (an ECU FMU in place of
the reference ECU model), ``--model-fmu`` (a plant FMU in place of hdhils's HEV model) and
``hdhils export-fmu`` (hdhils's reference ECU or plant as an FMU)."""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from hdhils.errors import HdhilsError


def add_ecu_fmu_options(p) -> None:
    from hdhils.cli import POSITIVE

    p.add_argument("--ecu-fmu", metavar="ECU.fmu", help="an ECU as an FMU (FMI 2.0 co-simulation) in place of the "
                                                        "reference ECU model, stepped once per --frame-ms "
                                                        "(docs/fmi.md; needs pip install 'hdhils[fmi]')")
    p.add_argument("--ecu-binding", metavar="BIND.toml", help="the FMU's variable for each port, with scale, offset, "
                                                              "limits and safe defaults (default: each port the "
                                                              "variable of its name, the default interface's limits)")
    p.add_argument("--frame-ms", type=POSITIVE, help="with --ecu-fmu or --model-fmu: the communication step [ms], a "
                                                     "whole number of 0.5 ms steps (default: the model FMU's step, "
                                                     "else 10)")
    p.add_argument("--model-fmu", metavar="PLANT.fmu", help="the HEV model for approval as an FMU (FMI 2.0 "
                                                             "co-simulation) in place of hdhils's own, driven by the "
                                                             "driver model and the ECU once per frame (docs/fmi.md)")
    p.add_argument("--model-binding", metavar="BIND.toml", help="the plant FMU's variable for each port, its initial-"
                                                                "SOC parameter and parameters set from the vehicle's "
                                                                "(default: each port the variable of its name)")


def frame_seconds(frame_ms: float, log_rate_hz: float = 10.0) -> float:
    """``--frame-ms`` in seconds: a whole number of the models' 0.5 ms steps, and of frames in a
    log interval (a run with an ECU outside the model logs every frame, keeping every n-th)."""
    from hdhils.sim.trace import external_log_every

    frame_s = frame_ms / 1000.0
    if abs(frame_s / 0.0005 - round(frame_s / 0.0005)) > 1e-6:
        raise HdhilsError(f"--frame-ms: expected a whole number of 0.5 ms steps, found {frame_ms:g}")
    try:
        external_log_every(frame_s, log_rate_hz)
    except HdhilsError:
        raise HdhilsError(f"--frame-ms: expected a frame that divides the log's {1000.0 / log_rate_hz:g} ms "
                          f"({log_rate_hz:g} Hz), found {frame_ms:g}") from None
    return frame_s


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
    :func:`hdhils.hil.runs.procedure_hil_runs`, whose bus ``stack`` holds), the provenance's ECU and
    model records (None: hdhils's own); every FMU checked and every bus opened now, before the work."""
    if getattr(args, "ecu", None) in ("emulator", "can"):
        from hdhils.hil.runs import procedure_hil_runs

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


def cmd_export_fmu(args) -> int:
    from hdhils.fileio import check_outputs, write_files_atomically
    from hdhils.fmi.export import export_ecu_fmu, export_plant_fmu
    from hdhils.params import load

    out = Path(args.output)
    if out.suffix.lower() != ".fmu":
        raise HdhilsError(f"{out}: expected an .fmu output file")
    check_outputs([out])
    ps = load(args.vehicle)
    frame_s = frame_seconds(args.frame_ms)
    if args.part == "plant":
        write_files_atomically({out: export_plant_fmu(ps, out, frame_s, args.fmi)})
        print(f"wrote {out}: the {ps.model} HEV model for approval of {ps.source} as an FMI {args.fmi}.0 "
              "co-simulation FMU, "
              f"stepping every {args.frame_ms:g} ms (run it with: hdhils simulate {ps.model} --cycle je05 --model-fmu "
              f"{out} -o run.csv)")
    else:
        write_files_atomically({out: export_ecu_fmu(ps, out, frame_s, args.fmi)})
        print(f"wrote {out}: the {ps.model} reference ECU model of {ps.source} as an FMI {args.fmi}.0 "
              "co-simulation FMU, "
              f"stepping every {args.frame_ms:g} ms (run it with: hdhils simulate {ps.model} --cycle je05 --ecu-fmu "
              f"{out} -o run.csv)")
    print("note: the FMU runs hdhils's code: the Python that runs it needs hdhils installed", file=sys.stderr)
    return 0


def cmd_fmu_info(args) -> int:
    """An FMU's variables, or a binding file for it that lists every port of the model."""
    from hdhils.fmi.ecu import fmu_description

    path = Path(args.fmu)
    md = fmu_description(path)
    if args.binding_template:
        template = plant_binding_template if args.part == "plant" else binding_template
        print(template(args.binding_template, md, path.name), end="")
        return 0
    if args.part is not None:
        raise HdhilsError("--part: goes with --binding-template")
    print(f"{path}: FMI {md.fmiVersion} co-simulation, modelIdentifier {md.coSimulation.modelIdentifier}, "
          f"GUID {md.guid}")
    for v in md.modelVariables:
        unit = getattr(v, "unit", None) or (v.declaredType.unit if getattr(v, "declaredType", None) else "")
        print(f"  {v.name:<28} {v.causality:<12} {v.type:<8} {unit or '-'}")
    return 0


def binding_template(model: str, md, fmu_name: str) -> str:
    """A binding TOML (docs/fmi.md) for an ECU FMU: every port the model sends an ECU (to_ecu) and
    every frame command it takes (from_ecu), each bound to the FMU variable of its name where there
    is one of the right direction, else marked UNBOUND (to fill in: an unbound command is refused)."""
    from hdhils.fmi.export import INPUT_SUFFIX
    from hdhils.hil.interface import default_interface

    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    default = default_interface(model)
    lines = [f"# the binding of {fmu_name} to the {model} model's ports (hdhils fmu-info --binding-template "
             f"{model}; docs/fmi.md): name the FMU variable of each UNBOUND entry, or delete a to_ecu entry the "
             "ECU does not read (every from_ecu command must be bound)", f'model = "{model}"', ""]
    for b in default.to_ecu:
        variable = next((n for n in (b.port, b.port + INPUT_SUFFIX) if n in inputs), None)
        lines += ["[[to_ecu]]", f'port = "{b.port}"',
                  f'variable = "{variable}"' if variable else f'variable = "UNBOUND"  # no FMU input of this name', ""]
    for b in default.from_ecu:
        variable = b.port if b.port in outputs else None
        default_value = f'"{b.default}"' if isinstance(b.default, str) else f"{b.default:g}"
        lines += ["[[from_ecu]]", f'port = "{b.port}"',
                  f'variable = "{variable}"' if variable else f'variable = "UNBOUND"  # no FMU output of this name',
                  f"min = {b.minimum:g}", f"max = {b.maximum:g}", f"default = {default_value}", ""]
    return "\n".join(lines)


def plant_binding_template(model: str, md, fmu_name: str) -> str:
    """A binding TOML (docs/fmi.md) for a plant FMU: every input and output port of hdhils's plant
    for ``model``, each bound to the FMU variable of its name where there is one of the right
    causality, else marked UNBOUND (a required one must be filled in; an optional output deleted)."""
    from hdhils.fmi.export import input_variable
    from hdhils.fmi.plant import INITIAL_SOC, PARAMETER_SET, required_outputs
    from hdhils.sim.frame_plant import GRADIENT, plant_ports

    by_causality = {c: {v.name for v in md.modelVariables if v.causality == c} for c in ("input", "output",
                                                                                           "parameter")}
    in_ports, out_ports = plant_ports(model)
    required = set(required_outputs(model)) | set(in_ports) - {GRADIENT}
    lines = [f"# the binding of {fmu_name} as the {model} HEV model (hdhils fmu-info --binding-template {model} --part "
             "plant; docs/fmi.md): name the FMU variable of each UNBOUND entry (REQUIRED ones must be bound; "
             "delete an optional one the FMU does not give)", f'model = "{model}"']
    for key in (INITIAL_SOC, PARAMETER_SET):
        if key in by_causality["parameter"]:
            lines.append(f'{key} = "{key}"')
    if INITIAL_SOC not in by_causality["parameter"]:
        lines.append(f'# {INITIAL_SOC} = "..."  # the FMU parameter that sets the initial SOC [%] (the SOC search '
                     'needs it)')
    lines += ["", '# [parameters]  # FMU parameters set from the vehicle\'s parameter file: VARIABLE = "parameter"',
              ""]
    for kind, ports, causality in (("input", in_ports, "input"), ("output", out_ports, "output")):
        for port in ports:
            name = input_variable(port, out_ports) if kind == "input" else port
            found = name if name in by_causality[causality] else None
            mark = "" if found else "  # " + ("REQUIRED" if port in required else "optional") + \
                f": no FMU {causality} of this name"
            lines += [f"[[{kind}]]", f'port = "{port}"', f'variable = "{found or "UNBOUND"}"{mark}', ""]
    return "\n".join(lines)


def add_commands(sub) -> None:
    from hdhils.cli import POSITIVE

    p = sub.add_parser("fmu-info", help="an FMU's variables, or a binding file to fill in for it")
    p.add_argument("fmu", help="the FMU (.fmu)")
    p.add_argument("--binding-template", choices=["parallel", "series"], metavar="MODEL",
                   help="print a binding of the FMU to MODEL's ports (parallel or series), unbound ones marked")
    p.add_argument("--part", choices=["ecu", "plant"], help="with --binding-template: the FMU is an ECU (the "
                                                            "default) or the HEV model for approval (plant)")
    p.set_defaults(func=cmd_fmu_info)

    p = sub.add_parser("export-fmu", help="hdhils's reference ECU model or plant as an FMU (FMI 2.0 co-simulation)")
    p.add_argument("vehicle", help="'parallel', 'series' (embedded) or a parameter file")
    p.add_argument("--part", choices=["ecu", "plant"], default="ecu",
                   help="what to export: the reference ECU model (ecu, the default) or the HEV model for approval "
                        "(plant)")
    p.add_argument("--frame-ms", type=POSITIVE, default=10.0, help="its communication step [ms] (default 10)")
    p.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="the FMI version: 2 (2.0, pythonfmu; the "
                                                                      "default) or 3 (3.0, pythonfmu3)")
    p.add_argument("-o", "--output", required=True, help="the FMU to write (.fmu)")
    p.set_defaults(func=cmd_export_fmu)
