"""The ``hdhils`` command line: each command is one library call.

User mistakes (bad files, bad options) print ``hdhils: error: ...`` lines and exit 1, with no
traceback and no partial output file.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from hdhils import __version__
from hdhils.errors import HdhilsError, ValidationError
from hdhils.fileio import write_files_atomically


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

    ps = load(args.set, args.model)
    if args.json:
        doc = {"model": ps.model, "source": ps.source, "sha256": ps.sha256(),
               "parameters": ps.to_jsonable(),
               "units": {n: ps.spec(n).unit for n in ps},
               "groups": ps.groups()}
        print(json.dumps(doc, indent=1))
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
    return 0


def cmd_params_import_m(args) -> int:
    from hdhils.params import dumps_toml, import_m

    ps, notes = import_m(args.file, args.model)
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    write_files_atomically({Path(args.output): dumps_toml(ps)})
    print(f"wrote {args.output} ({ps.model}, {len(list(ps))} parameters)")
    return 0


def cmd_params_export_m(args) -> int:
    from hdhils.params import export_m, load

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


def cmd_hermite(args) -> int:
    from hdhils.hermite import RECOMMENDED_GRID, hermite_table, parse_grid, read_points, table_csv

    x, y, z, rows = read_points(args.points, args.x, args.y, args.z)
    x_grid, y_grid = parse_grid(args.x_grid, "--x-grid"), parse_grid(args.y_grid, "--y-grid")
    table = hermite_table(x, y, z, x_grid, y_grid, extrapolate=args.extrapolate,
                          labels=(args.x, args.y), rows=rows)
    write_files_atomically({Path(args.output): table_csv(table, args.x, args.y)})
    print(f"wrote {args.output}: {args.z} on {x_grid.size} {args.x} x {y_grid.size} {args.y} "
          f"from {x.size} points on {np.unique(y).size} lines")
    if x_grid.size < RECOMMENDED_GRID[0] or y_grid.size < RECOMMENDED_GRID[1]:
        print("note: Ch.2 §3-5-2 (4) asks for engine torque tables of 10 or more speeds and 10 or more "
              "command values", file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hdhils", description="Heavy-duty HEV HILS procedure "
                                     "(Kokujikan No. 281, 2007)")
    parser.add_argument("--version", action="version", version=f"hdhils {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    params = sub.add_parser("params", help="parameter sets: show, validate, import and export")
    psub = params.add_subparsers(dest="params_command", required=True)
    model = {"choices": ["parallel", "series"], "help": "model of a .m file (default: detected)"}

    p = psub.add_parser("show", help="show a parameter set (embedded name, .toml or .m)")
    p.add_argument("set", help="'parallel', 'series', or a parameter file")
    p.add_argument("--json", action="store_true", help="full machine-readable dump")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_show)

    p = psub.add_parser("validate", help="check a .toml or .m parameter file")
    p.add_argument("file")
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
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_diff)

    p = sub.add_parser("hermite", help="the Hermite interpolation program (Ch.1 §2, Ch.2 §3-5-2 (4))")
    p.add_argument("points", help="CSV file with a header row")
    p.add_argument("--x", required=True, help="column of the first axis (e.g. speed)")
    p.add_argument("--y", required=True, help="column that is constant along each measured line "
                                              "(e.g. command value)")
    p.add_argument("--z", required=True, help="column of the measured value (e.g. torque)")
    p.add_argument("--x-grid", required=True, help="comma-separated x values of the table")
    p.add_argument("--y-grid", required=True, help="comma-separated y values of the table")
    p.add_argument("-o", "--output", required=True, help="CSV table to write")
    p.add_argument("--extrapolate", action="store_true", help="allow grid values outside the data")
    p.set_defaults(func=cmd_hermite)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValidationError as e:
        for problem in e.problems:
            print(f"hdhils: error: {problem}", file=sys.stderr)
        return 1
    except HdhilsError as e:
        for line in str(e).splitlines():
            print(f"hdhils: error: {line}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # output piped into a reader that stopped early (| head)
        sys.stderr.close()
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
