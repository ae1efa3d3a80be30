"""Generated documentation stays in step with the schema and the source document."""
import importlib.util

import pytest

from conftest import ROOT, SEED


def _generator():
    spec = importlib.util.spec_from_file_location("gen_parameters_doc", ROOT / "tools" / "gen_parameters_doc.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.skipif(not SEED.exists(), reason="the source document (shared/seed) is not beside the repository")
def test_parameters_doc_is_current():
    expected = _generator().render(SEED)
    assert (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8") == expected, \
        "run: python tools/gen_parameters_doc.py > docs/parameters.md"


@pytest.mark.skipif(not SEED.exists(), reason="the source document (shared/seed) is not beside the repository")
def test_every_parameter_is_found_in_its_attached_sheet():
    gen = _generator()
    text = SEED.read_text(encoding="utf-8").splitlines()
    for model in ("parallel", "series"):
        for name, line in gen.sheet_lines(SEED, model).items():
            assert "=" in text[line - 1] or "(" in text[line - 1], (model, name, line)
