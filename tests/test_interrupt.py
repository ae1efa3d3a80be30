"""Ctrl-C (#29, #31): a command interrupted says so in one line, exit 130, no traceback, nothing
half-written; a procedure on the HILS loop says which finished runs it kept for --resume."""
import os
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

from hdhils.cli import _kept_runs


def _interrupted(args, after_line: str, cwd) -> subprocess.CompletedProcess:
    """``hdhils ARGS`` in a session of its own, Ctrl-C'd as a terminal does (SIGINT to its whole
    process group, the emulator's process among them) once its stderr has said ``after_line``."""
    child = subprocess.Popen([sys.executable, "-m", "hdhils", *map(str, args)], cwd=cwd, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, start_new_session=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    said = ""
    while after_line not in said:
        line = child.stderr.readline()
        assert line, f"ended before {after_line!r}: {said}"
        said += line
    time.sleep(2.0)  # into the run
    os.killpg(child.pid, signal.SIGINT)
    out, err = child.communicate(timeout=60)
    return subprocess.CompletedProcess(args, child.returncode, out, said + err)


def test_an_interrupted_hil_run_says_so_in_one_line_and_leaves_no_log(tmp_path):
    r = _interrupted(["hil", "--cycle", "je05", "--lockstep", "--with-emulator", "-o", "run.mf4", "--json", "h.json"],
                     "lock-step against the reference ECU emulator", tmp_path)
    assert r.returncode == 130, r.stderr
    assert "Traceback" not in r.stderr and r.stderr.rstrip().endswith("hdhils: interrupted: nothing written"), r.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_runs_an_interrupted_procedure_kept_are_named():
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        runs = Path(d) / "runs"
        runs.mkdir()
        (runs / "city-1.mf4").write_bytes(b"")
        (runs / "city-2.mf4").write_bytes(b"")
        assert _kept_runs(SimpleNamespace(report=d, ecu="emulator")).startswith(
            f"2 finished run(s) kept in {runs} (give the same command with --resume")
        assert _kept_runs(SimpleNamespace(report=d, ecu="reference")) == "nothing written"
    assert _kept_runs(SimpleNamespace()) == "nothing written"
