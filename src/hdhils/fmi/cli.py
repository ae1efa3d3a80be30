"""The FMU options and commands of the ``hdhils`` command line: ``--ecu-fmu`` (an ECU FMU in place of
the reference ECU model) and ``hdhils export-fmu`` (hdhils's reference ECU as an FMU)."""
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
    p.add_argument("--frame-ms", type=POSITIVE, help="with --ecu-fmu: the communication step [ms], a whole number "
                                                     "of 0.5 ms steps (default 10)")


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
        for option, value in (("--ecu-binding", args.ecu_binding), ("--frame-ms", args.frame_ms)):
            if value is not None:
                raise HdhilsError(f"{option}: goes with --ecu-fmu")
        return None
    frame_ms = 10.0 if args.frame_ms is None else args.frame_ms
    if getattr(args, "fitted_constants", None):
        raise HdhilsError("--fitted-constants: the reference ECU's constants; --ecu-fmu replaces that ECU")
    frame_s = frame_ms / 1000.0
    if abs(frame_s / 0.0005 - round(frame_s / 0.0005)) > 1e-6:
        raise HdhilsError(f"--frame-ms: expected a whole number of 0.5 ms steps, found {frame_ms:g}")
    path = Path(args.ecu_fmu)
    md = fmu_description(path)
    interface = load_binding(Path(args.ecu_binding) if args.ecu_binding else None, ps.model, md, path)
    side = FmuEcu(path, interface, md, frame_s=frame_s)
    binding = provenance.file_sha256(args.ecu_binding) if args.ecu_binding else "default"
    return EcuFmu(side, provenance.ecu("fmu", **fmu_identity(path, md), binding=interface.source,
                                       binding_sha256=binding, frame_ms=frame_ms))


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


def released_warnings(result) -> list[str]:
    """The procedure's runs whose ECU FMU commands were released, one line per mode or cycle."""
    modes = getattr(result, "modes", None) or {"JE05": result}
    return [f"{name}: the ECU FMU's commands were released in {sum(i.released > 0 for i in m.iterations)} of "
            f"{len(m.iterations)} run(s) ({m.released} event(s)): not valid (docs/fmi.md)"
            for name, m in modes.items() if m.released]


def cmd_export_fmu(args) -> int:
    from hdhils.fileio import check_outputs, write_files_atomically
    from hdhils.fmi.export import export_ecu_fmu
    from hdhils.params import load

    out = Path(args.output)
    if out.suffix.lower() != ".fmu":
        raise HdhilsError(f"{out}: expected an .fmu output file")
    check_outputs([out])
    ps = load(args.vehicle)
    frame_s = args.frame_ms / 1000.0
    write_files_atomically({out: export_ecu_fmu(ps, out, frame_s)})
    print(f"wrote {out}: the {ps.model} reference ECU model of {ps.source} as an FMI 2.0 co-simulation FMU, stepping "
          f"every {args.frame_ms:g} ms (run it with: hdhils simulate {ps.model} --cycle je05 --ecu-fmu {out} "
          "-o run.csv)")
    print("note: the FMU runs hdhils's code: the Python that runs it needs hdhils installed", file=sys.stderr)
    return 0


def cmd_fmu_info(args) -> int:
    """An FMU's variables, or a binding file for it that lists every port of the model."""
    from hdhils.fmi.ecu import fmu_description

    path = Path(args.fmu)
    md = fmu_description(path)
    if args.binding_template:
        print(binding_template(args.binding_template, md, path.name), end="")
        return 0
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


def add_commands(sub) -> None:
    from hdhils.cli import POSITIVE

    p = sub.add_parser("fmu-info", help="an FMU's variables, or a binding file to fill in for it")
    p.add_argument("fmu", help="the FMU (.fmu)")
    p.add_argument("--binding-template", choices=["parallel", "series"], metavar="MODEL",
                   help="print a binding of the FMU to MODEL's ports (parallel or series), unbound ones marked")
    p.set_defaults(func=cmd_fmu_info)

    p = sub.add_parser("export-fmu", help="hdhils's reference ECU model as an FMU (FMI 2.0 co-simulation)")
    p.add_argument("vehicle", help="'parallel', 'series' (embedded) or a parameter file")
    p.add_argument("--part", choices=["ecu"], default="ecu", help="what to export: the reference ECU model (ecu)")
    p.add_argument("--frame-ms", type=POSITIVE, default=10.0, help="its communication step [ms] (default 10)")
    p.add_argument("-o", "--output", required=True, help="the FMU to write (.fmu)")
    p.set_defaults(func=cmd_export_fmu)
