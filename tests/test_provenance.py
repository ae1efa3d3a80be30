"""The provenance record (hdhils.provenance, docs/provenance.md): sealed in each format, an edit
after the seal told apart, carried by convert, an unsealed or missing record named."""
import json

import numpy as np
import pytest

from hdhils import provenance
from hdhils.errors import HdhilsError
from hdhils.fileio import write_files_atomically
from hdhils.params import reference
from test_cli import hdhils

T = np.arange(0.0, 5.0, 0.1)
COLUMNS = {"Speed_Out": 3.0 * T, "Ne_rpm_Out": 800.0 + 10.0 * T}


def made(**more):
    return provenance.record("run", command="hdhils simulate parallel --cycle je05 -o run.csv",
                             model=provenance.model_identity("parallel"), ecu=provenance.ecu("reference"),
                             ps=reference("parallel"), **more)


@pytest.mark.parametrize("suffix", [".csv", ".parquet", ".mf4"])
def test_each_format_carries_its_record_sealed_by_its_content(tmp_path, suffix):
    path = tmp_path / f"run{suffix}"
    write_files_atomically(provenance.columns_files(path, T, COLUMNS, made()))
    record, why = provenance.read(path)
    assert why == "" and record["artefact"] == "run" and record["parameters_sha256"] == reference("parallel").sha256()
    assert record["content_sha256"] is not None and record["model"]["code_sha256"]


def test_a_hand_edited_csv_and_json_are_told_apart(tmp_path):
    path = tmp_path / "run.csv"
    write_files_atomically(provenance.columns_files(path, T, COLUMNS, made()))
    path.write_text(path.read_text().replace("0.3,", "0.4,", 1))
    assert provenance.read(path) == (None, f"{path}: its content is not what hdhils wrote (it was changed after its "
                                           "provenance was sealed)")
    doc = tmp_path / "doc.json"
    sealed = provenance.with_json({"pass": False, "items": [1.5, float("nan")]}, made())
    doc.write_text(json.dumps(sealed))
    assert provenance.read(doc)[1] == ""  # NaN survives the round trip of the seal
    doc.write_text(json.dumps({**sealed, "pass": True}))
    assert "not what hdhils wrote" in provenance.read(doc)[1]


def test_no_record_an_unsealed_one_and_no_file(tmp_path):
    plain = tmp_path / "mine.csv"
    plain.write_text("time_s,x\n0,1\n1,2\n")
    assert "carries no provenance (no mine.csv.provenance.json beside it)" in provenance.read(plain)[1]
    assert "carries no hdhils provenance" in provenance.read(_json(tmp_path / "a.json", {"pass": True}))[1]
    piece = tmp_path / "piece.mf4"  # a HIL log saved while its run went on: its header's record is not sealed
    write_files_atomically(provenance.columns_files(piece, T, COLUMNS, made()))
    from hdhils.csvio import columns_mdf

    piece.write_bytes(columns_mdf(T, COLUMNS, {}, provenance.compact(made(valid=False))))
    assert "not sealed (a log piece of a run that had not ended)" in provenance.read(piece)[1]
    with pytest.raises(HdhilsError, match="none.json: cannot read"):
        provenance.read(tmp_path / "none.json")


def test_convert_carries_an_intact_record_and_drops_a_broken_one(tmp_path):
    source = tmp_path / "run.mf4"
    write_files_atomically(provenance.columns_files(source, T, COLUMNS, made()))
    out = tmp_path / "run.csv"
    r = hdhils("convert", source, "-o", out)
    assert r.returncode == 0 and "carries no provenance" not in r.stderr
    record, why = provenance.read(out)
    assert why == "" and record["command"].startswith("hdhils simulate") and record["converted_by"].startswith(
        "hdhils convert") and record["converted_from"]["sha256"] == provenance.file_sha256(source)
    out.write_text(out.read_text().replace("0.3,", "0.4,", 1))
    again = tmp_path / "again.parquet"
    r = hdhils("convert", out, "-o", again)
    assert r.returncode == 0 and "note: the output carries no provenance" in r.stderr
    assert "carries no hdhils provenance" in provenance.read(again)[1]


def _json(path, doc):
    path.write_text(json.dumps(doc))
    return path
