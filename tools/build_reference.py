"""Regenerate the embedded reference sets from the reconstructed Attached Sheets.

    python tools/build_reference.py

reads tests/fixtures/matlab/set_parame_{p,s}.m (Attached Sheets 1-2, errata corrected as listed in
src/hdhils/params/data/ERRATA.md) and writes src/hdhils/params/data/{parallel,series}.toml.
The test suite checks that importing the fixtures gives exactly the embedded sets.
"""
from pathlib import Path

from hdhils.params.io import REFERENCE_SOURCES, import_m, save_toml
from hdhils.params.paramset import ParameterSet

ROOT = Path(__file__).resolve().parents[1]

for model, stem in (("parallel", "set_parame_p"), ("series", "set_parame_s")):
    ps, _ = import_m(ROOT / "tests" / "fixtures" / "matlab" / f"{stem}.m", model)
    ps = ParameterSet(model, dict(ps.items()), REFERENCE_SOURCES[model])
    out = ROOT / "src" / "hdhils" / "params" / "data" / f"{model}.toml"
    save_toml(ps, out)
    print(f"wrote {out.relative_to(ROOT)} ({len(list(ps))} parameters, sha256 {ps.sha256()[:12]})")
