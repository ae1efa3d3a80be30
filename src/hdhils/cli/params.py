"""``hdhils params``: parameter sets shown, validated, compared, merged, imported from and exported
to the official MATLAB files (Ch.1 §6, Table 4)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hdhils.cli.common import add_json_option, implausible, json_file, show_json, warn
from hdhils.errors import HdhilsError, ValidationError
from hdhils.fileio import check_outputs, write_files_atomically


def _summary(ps, name: str) -> str:
    value = ps[name]
    if not isinstance(value, np.ndarray):
        return f"{value:g}" if isinstance(value, float) else str(value)
    if value.ndim == 1 and value.size <= 6:
        return "[" + " ".join(f"{v:g}" for v in value) + "]"
    size = f"{value.size} points" if value.ndim == 1 else "x".join(map(str, value.shape))
    return f"{size}, {value.min():g} .. {value.max():g}"


def cmd_params_show(args) -> int:
    from hdhils.params import load

    check_outputs([json_file(args)])
    ps = load(args.set, args.model)
    if show_json(args, {"model": ps.model, "source": ps.source, "sha256": ps.sha256(), "parameters": ps.to_jsonable(),
                        "units": {n: ps.spec(n).unit for n in ps}, "groups": ps.groups()}):
        return 0
    print(f"{ps.model} HEV model parameter set")
    print(f"source: {ps.source}")
    print(f"sha256: {ps.sha256()}")
    width = max(len(n) for n in ps)
    for group, names in ps.groups().items():
        print(f"\n[{group}]")
        for name in names:
            spec = ps.spec(name)
            axes = f" (over {' x '.join(spec.axes)})" if spec.axes else ""
            print(f"  {name:<{width}}  {_summary(ps, name):<28} {spec.unit:<14} {spec.meaning}{axes}")
    return 0


def cmd_params_validate(args) -> int:
    from hdhils.params import load

    ps = load(args.file, args.model)
    print(f"{args.file}: valid {ps.model} parameter set ({len(list(ps))} parameters, sha256 {ps.sha256()[:16]})")
    warn(implausible(ps))
    return 0


def cmd_params_import_m(args) -> int:
    from hdhils.params import dumps_toml, import_m

    check_outputs([args.output])
    ps, notes = import_m(args.file, args.model)
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    write_files_atomically({Path(args.output): dumps_toml(ps)})
    print(f"wrote {args.output} ({ps.model}, {len(list(ps))} parameters)")
    return 0


def cmd_params_export_m(args) -> int:
    from hdhils.params import export_m, load

    check_outputs(folders=[args.output])
    ps = load(args.set, args.model)
    for path in export_m(ps, args.output):
        print(f"wrote {path}")
    return 0


def cmd_params_diff(args) -> int:
    from hdhils.params import load

    a, b = load(args.a, args.model), load(args.b, args.model)
    lines = a.diff(b)
    for line in lines:
        print(line)
    if not lines:
        print("identical")
    return 0 if not lines else 3


def cmd_params_merge(args) -> int:
    from hdhils.params import load
    from hdhils.params.io import dumps_toml, merge, read_toml

    check_outputs([args.output])
    base = load(args.base)
    updates = {}
    for fragment in args.fragments:
        model, _, _, raw, problems = read_toml(fragment)
        if problems:
            raise ValidationError(problems)
        if model != base.model:
            raise HdhilsError(f"{fragment}: a {model} fragment cannot be merged into a {base.model} set")
        updates.update(raw)
    ps, notes = merge(base, updates, f"{base.source} + {', '.join(args.fragments)}")
    for note in notes:
        print(f"note: {note}")
    write_files_atomically({Path(args.output): dumps_toml(ps)})
    print(f"wrote {args.output}")
    return 0


def add_commands(sub) -> None:
    params = sub.add_parser("params", help="parameter sets: show, validate, import and export")
    psub = params.add_subparsers(dest="params_command", required=True)
    model = {"choices": ["parallel", "series"], "help": "model of a .m file (default: detected)"}

    p = psub.add_parser("show", help="show a parameter set (embedded name, .toml or .m)")
    p.add_argument("set", help="'parallel', 'series', or a parameter file")
    add_json_option(p, "every parameter by its Attached-Sheet name (arrays as nested lists), unit and group")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_show)

    p = psub.add_parser("validate", help="check a .toml or .m parameter file")
    p.add_argument("file", help="the parameter file (.toml, or the set file of the official .m pair)")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_validate)

    p = psub.add_parser("import-m", help="read the official MATLAB files (set file + map file)")
    p.add_argument("file", help="the set file, e.g. set_parame_p.m")
    p.add_argument("-o", "--output", required=True, help="TOML file to write")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_import_m)

    p = psub.add_parser("export-m", help="write a set as the official MATLAB files")
    p.add_argument("set", help="'parallel', 'series', or a parameter file")
    p.add_argument("-o", "--output", required=True, help="folder for set_parame_*.m and map_para_*.m")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_export_m)

    p = psub.add_parser("diff", help="list the parameters that differ between two sets (exit 3 if any)")
    p.add_argument("a", help="'parallel', 'series', or a parameter file")
    p.add_argument("b", help="the set to compare with: 'parallel', 'series', or a parameter file")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_diff)

    p = psub.add_parser("merge", help="put fragments (e.g. from 'hdhils components') into a vehicle set")
    p.add_argument("base", help="'parallel', 'series', or a parameter file")
    p.add_argument("fragments", nargs="+", help="TOML fragments; later ones win")
    p.add_argument("-o", "--output", required=True, help="the merged vehicle set to write (.toml)")
    p.set_defaults(func=cmd_params_merge)
