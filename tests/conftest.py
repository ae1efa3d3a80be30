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
