"""The FMU commands: ``hdhils export-fmu`` (hdhils's reference ECU or plant as an FMU) and ``hdhils
fmu-info`` (an FMU's variables, a binding to fill in). The options ``--ecu-fmu`` and ``--model-fmu``
of the commands that run the models: :mod:`hdhils.cli.common`, :mod:`hdhils.cli.procedure`."""
from __future__ import annotations

import sys
from pathlib import Path

from hdhils.cli.common import POSITIVE, frame_seconds
from hdhils.errors import HdhilsError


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
                  f'variable = "{variable}"' if variable else 'variable = "UNBOUND"  # no FMU input of this name', ""]
    for b in default.from_ecu:
        variable = b.port if b.port in outputs else None
        default_value = f'"{b.default}"' if isinstance(b.default, str) else f"{b.default:g}"
        lines += ["[[from_ecu]]", f'port = "{b.port}"',
                  f'variable = "{variable}"' if variable else 'variable = "UNBOUND"  # no FMU output of this name',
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
