"""The ``hdhils`` command line: each command is one library call.

User mistakes (bad files, bad options) print ``hdhils: error: ...`` lines and exit 1, with no
traceback and no partial output file; an interrupt (Ctrl-C) exits 130 saying what was kept.

This module only wires the commands: :mod:`hdhils.cli.common` holds the options and checks they
share, :mod:`hdhils.cli.procedure` what the commands that run the models share, and one module per
family of commands its commands and their options (``add_commands``). No module of the package
imports this one, and the families import only those two.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdhils import __version__
from hdhils.cli.common import Parser
from hdhils.errors import HdhilsError, ValidationError
from hdhils.fileio import note_given


def build_parser() -> argparse.ArgumentParser:
    from hdhils.cli import batch, components, emission, fmu, fuel, hil, models, params, verify

    parser = Parser(prog="hdhils", description="Heavy-duty HEV HILS procedure (Kokujikan No. 281, 2007)")
    parser.add_argument("--version", action="version", version=f"hdhils {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for family in (params, components, models, fuel, emission, verify, batch, fmu, hil):  # the order of --help
        family.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from hdhils import _numba_cache

    import shlex

    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    command = _command_parser(parser, args)
    if extra:  # named by the command's own parser, not the top one ("hdhils: unrecognized arguments")
        command.error(_unrecognized(command, extra))
    note_given({(a.option_strings[-1] if a.option_strings else a.dest): getattr(args, a.dest)
                for a in command._actions if a.dest in vars(args) and a.dest != "help"})
    args.command_line = "hdhils " + shlex.join(sys.argv[1:] if argv is None else argv)
    fresh_line = "\r\033[K" if sys.stderr.isatty() else ""  # over a progress line being drawn, not after it
    _numba_cache.announce_compiles(lambda text: print(f"{fresh_line}hdhils: {text}", file=sys.stderr, flush=True))
    try:
        return _finished(_run(args), whole_process=argv is None)
    finally:
        note_given({})


def _command_parser(parser: argparse.ArgumentParser, args) -> argparse.ArgumentParser:
    """The parser of the (sub)command ``args`` were read for."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and getattr(args, action.dest, None) in action.choices:
            return _command_parser(action.choices[getattr(args, action.dest)], args)
    return parser


def _unrecognized(parser: argparse.ArgumentParser, extra: list[str]) -> str:
    """argparse's words for arguments a command does not take, with the option nearest the first."""
    import difflib

    message = f"unrecognized arguments: {' '.join(extra)}"
    options = [o for action in parser._actions for o in action.option_strings if o.startswith("--")]
    first = next((e.split("=")[0] for e in extra if e.startswith("--")), None)
    near = difflib.get_close_matches(first, options, n=1) if first else []
    return message + (f" (did you mean {near[0]}?)" if near else "")


def _run(args) -> int:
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
    except KeyboardInterrupt:  # Ctrl-C: outputs are written whole at the end or not at all
        print(f"hdhils: interrupted: {_kept_runs(args)}", file=sys.stderr)
        return 130


def _kept_runs(args) -> str:
    """What an interrupted command leaves: the finished HIL runs of a procedure (their logs in
    ``--report DIR/runs``, which ``--resume`` goes on from), a batch's finished variants, else
    nothing."""
    if getattr(args, "command", None) == "batch":
        from hdhils.batch.table import records_folder

        folder = records_folder(args.output)
        done = sorted(folder.glob("*.json")) if folder.is_dir() else []
        if done:
            return (f"{len(done)} finished variant(s) kept in {folder} and {args.output} (give the same command with "
                    "--resume to go on from them)")
        return "nothing written"
    report = getattr(args, "report", None)
    runs = sorted((Path(report) / "runs").glob("*.mf4")) if report and getattr(args, "ecu", None) in (
        "emulator", "can") else []
    if not runs:
        return "nothing written"
    return (f"{len(runs)} finished run(s) kept in {Path(report) / 'runs'} (give the same command with --resume to go "
            "on from them); nothing else written")


def _finished(code: int, whole_process: bool) -> int:
    """The exit code; a command run as the process (``hdhils …``, not ``main(argv)`` from Python)
    that loaded an FMU ends here, its outputs written and flushed, without the interpreter's
    teardown (hdhils.fmi.instance.LOADED says why)."""
    fmi = sys.modules.get("hdhils.fmi.instance")
    if whole_process and fmi is not None and fmi.LOADED[0]:
        import os

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
