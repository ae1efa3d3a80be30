from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures"
MATLAB_FIXTURES = FIXTURES / "matlab"
SEED = ROOT.parent / "shared" / "seed" / "000_dcdc7c6af7d263db.txt"
REFERENCE_DIR = ROOT / "src" / "hdhils" / "params" / "data"


@pytest.fixture
def reference_toml_text():
    """The embedded TOML of a model, as text, for tests that corrupt it."""
    return lambda model: (REFERENCE_DIR / f"{model}.toml").read_text(encoding="utf-8")


_EXIT = {"status": 0}


def pytest_sessionfinish(session, exitstatus):
    _EXIT["status"] = int(exitstatus)


def pytest_unconfigure(config):
    """A test session that loaded a pythonfmu FMU into this interpreter ends as hdhils's commands
    do (hdhils.fmi.instance.LOADED): its library aborted the interpreter's teardown in about 2 of
    10 runs ("corrupted double-linked list", exit 134 after every test had passed)."""
    import os
    import sys

    fmi = sys.modules.get("hdhils.fmi.instance")
    if fmi is not None and fmi.LOADED[0]:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT["status"])
