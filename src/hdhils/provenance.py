"""What made an artefact, from which inputs, and whether it is valid: the record every artefact a
later command may take as proof carries (docs/provenance.md).

A run (``simulate``, ``hil``), an operation check, an emission cycle, a verification and each
procedure's JSON carry one ``provenance`` record:

* ``artefact`` (:data:`ARTEFACTS`), ``command`` (the command line), ``tool`` and ``version``;
* ``model``: whose HEV model for approval ran (``{"kind": "hdhils", "name": "parallel",
  "code_sha256": …}``: hdhils's own, identified by the hash of its sources);
* ``ecu``: who commanded it (``kind`` one of :data:`ECU_KINDS`: hdhils's reference ECU model for
  SILS inside the simulation, the plant replayed on recorded torques, the reference ECU emulator on
  a bus, or an actual ECU over CAN with its interface's hash);
* ``parameters_sha256`` and ``parameters_source`` of the set (:meth:`ParameterSet.sha256`, the
  one hash of a set used everywhere), ``inputs`` (file -> sha256);
* ``valid`` and ``reasons`` (why not, one line each); ``upstream``: the provenance of the
  artefacts it took as proof (a verification's HILS runs);
* ``content_sha256``: the hash of the artefact's own data, so that data changed after hdhils wrote
  it is told from data hdhils wrote. It guards against mistakes and after-the-fact edits, not
  against a forger who rewrites the record too: that is the lab's archive's task.

Where it travels: a JSON document's ``provenance`` key; a CSV's sidecar ``FILE.provenance.json``;
a Parquet file's schema metadata (``hdhils_provenance``); an MDF4 file's header comment (the
record as JSON).
"""
from __future__ import annotations

import datetime
import hashlib
import json
from pathlib import Path

import numpy as np

from hdhils import __version__
from hdhils.errors import HdhilsError

SCHEMA = "hdhils-provenance/1"
ARTEFACTS = ("run", "hil-run", "operation-check", "emission-cycle", "emission-validation", "verification",
             "fuel-economy", "batch")
ECU_KINDS = {"reference": "hdhils's reference ECU model for SILS, inside the simulation",
             "replay": "no ECU: the plant driven by recorded torques (and gears)",
             "driver-file": "no ECU: the plant driven by a driver file's commands",
             "emulator": "hdhils's reference ECU model as an ECU on a bus (the emulator)",
             "reference-frame": "hdhils's reference ECU model for SILS, stepped once a frame beside a model FMU",
             "can": "an actual ECU over CAN",
             "fmu": "an ECU as an FMU (FMI co-simulation)"}
SIDECAR = ".provenance.json"
PARQUET_KEY = "hdhils_provenance"


def model_identity(model: str) -> dict:
    """hdhils's own HEV model for approval, ``model`` "parallel" or "series": its sources' hash
    names the code that ran (any change to the package is another model)."""
    from hdhils._numba_cache import source_hash

    return {"kind": "hdhils", "name": model, "code_sha256": source_hash()}


def same_model(a: dict, b: dict) -> bool:
    return all(a.get(k) == b.get(k) for k in ("kind", "name", "code_sha256", "sha256"))


def describe_model(m: dict) -> str:
    if m.get("kind") == "hdhils":
        return f"hdhils's own {m.get('name')} model (code {str(m.get('code_sha256'))[:12]})"
    if m.get("kind") == "fmu":
        return f"the model FMU {Path(str(m.get('file'))).name} ({m.get('modelIdentifier')}, sha256 " \
               f"{str(m.get('sha256'))[:12]})"
    return f"a {m.get('kind')} model {m.get('name', '')}".rstrip()


def ecu(kind: str, **details) -> dict:
    """The ECU record: ``kind`` of :data:`ECU_KINDS` and what identifies it (an interface's hash)."""
    if kind not in ECU_KINDS:
        raise ValueError(f"unknown ECU kind {kind!r}")
    return {"kind": kind, "description": ECU_KINDS[kind], **details}


def file_sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def record(artefact: str, *, command: str, model: dict | None, ecu: dict | None, ps=None, inputs=(),
           valid: bool = True, reasons=(), upstream: dict | None = None, **more) -> dict:
    """A provenance record (its ``content_sha256`` is set where the artefact is written).
    ``inputs``: files read (None entries skipped)."""
    if artefact not in ARTEFACTS:
        raise ValueError(f"unknown artefact {artefact!r}")
    return {"schema": SCHEMA, "artefact": artefact, "tool": "hdhils", "version": __version__, "command": command,
            "made_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "model": model, "ecu": ecu,
            "parameters_sha256": None if ps is None else ps.sha256(),
            "parameters_source": None if ps is None else ps.source,
            "inputs": {_input_name(p): file_sha256(p) for p in inputs if p is not None},
            "valid": bool(valid), "reasons": list(reasons), "upstream": upstream or {}, **more,
            "content_sha256": None}


def _input_name(path) -> str:
    """A file's name in ``inputs``: as given, or the package's own data as ``hdhils/…``."""
    from hdhils._numba_cache import PACKAGE_ROOT

    resolved = Path(path).resolve()
    if resolved.is_relative_to(PACKAGE_ROOT):
        return "hdhils/" + resolved.relative_to(PACKAGE_ROOT).as_posix()
    return str(path)


# --- the content hash -------------------------------------------------------------------------

def json_digest(doc: dict) -> str:
    """The hash of a JSON document without its ``provenance`` key, as its canonical text."""
    body = {k: v for k, v in doc.items() if k != "provenance"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def data_digest(time_s, columns: dict) -> str:
    """The hash of a record's numbers (float64) by channel name: what a Parquet or MDF4 file holds,
    whatever the file's own layout."""
    h = hashlib.sha256(np.ascontiguousarray(time_s, dtype=float).tobytes())
    for name in sorted(columns):
        h.update(name.encode() + b"\0")
        h.update(np.ascontiguousarray(columns[name], dtype=float).tobytes())
    return h.hexdigest()


def sealed(prov: dict, digest: str) -> dict:
    return {**prov, "content_sha256": digest}


def with_json(doc: dict, prov: dict) -> dict:
    """``doc`` with its ``provenance`` (sealed by the document's content)."""
    return {**doc, "provenance": sealed(prov, json_digest(doc))}


def columns_files(path, time_s, columns: dict, prov: dict, units: dict | None = None) -> dict:
    """The files of a table of channels with its provenance: path -> content (CSV and its sidecar;
    Parquet with the record in its metadata; MDF4 with it in the header)."""
    from hdhils.csvio import columns_file

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        content = columns_file(path, time_s, columns)
        return {path: content, sidecar(path): dumps(sealed(prov, hashlib.sha256(content.encode()).hexdigest()))}
    digest = data_digest(time_s, columns)
    if suffix == ".parquet":
        return {path: columns_file(path, time_s, columns, {PARQUET_KEY: compact(sealed(prov, digest))})}
    return {path: columns_file(path, time_s, columns, units=units, comment=compact(sealed(prov, digest)))}


def sidecar(path) -> Path:
    path = Path(path)
    return path.with_name(path.name + SIDECAR)


def dumps(prov: dict) -> str:
    return json.dumps(prov, indent=1) + "\n"


def compact(prov: dict) -> str:
    """The record on one line (an MDF4 header comment, whose XML keeps no indentation)."""
    return json.dumps(prov, separators=(",", ":"))


# --- reading and judging ----------------------------------------------------------------------

def read(path) -> tuple[dict | None, str]:
    """The provenance of the artefact in ``path`` and whether its content is as hdhils wrote it:
    ``(record, "")``; ``(None, reason)`` when it has none or its content was changed since."""
    path = Path(path)
    suffix = path.suffix.lower()
    if not path.is_file():
        raise HdhilsError(f"{path}: cannot read (No such file or directory)")
    try:
        if suffix == ".json":
            doc = json.loads(path.read_text(encoding="utf-8"))
            prov = doc.get("provenance") if isinstance(doc, dict) else None
            digest = lambda: json_digest(doc)  # noqa: E731
        elif suffix == ".csv":
            side = sidecar(path)
            if not side.exists():
                return None, f"{path} carries no provenance (no {side.name} beside it): what made it cannot be told"
            prov = json.loads(side.read_text(encoding="utf-8"))
            digest = lambda: file_sha256(path)  # noqa: E731
        else:
            prov = _embedded(path, suffix)
            digest = lambda: record_digest(path)  # noqa: E731
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise HdhilsError(f"{path}: cannot read its provenance ({e})") from None
    if not isinstance(prov, dict) or prov.get("schema") != SCHEMA:
        return None, f"{path} carries no hdhils provenance record: what made it cannot be told"
    if prov.get("content_sha256") is None:
        return None, f"{path}: its provenance is not sealed (a log piece of a run that had not ended)"
    if digest() != prov["content_sha256"]:
        return None, f"{path}: its content is not what hdhils wrote (it was changed after its provenance was sealed)"
    return prov, ""


def _embedded(path: Path, suffix: str):
    if suffix in (".parquet", ".pq"):
        try:
            import pyarrow.parquet as pq
        except ImportError:
            raise HdhilsError(f"{path}: reading .parquet needs pyarrow: python -m pip install "
                              "'hdhils[parquet]'") from None
        meta = pq.read_schema(path).metadata or {}
        text = meta.get(PARQUET_KEY.encode())
        return json.loads(text) if text else None
    if suffix in (".mf4", ".mdf"):
        from hdhils.records import open_mdf

        mdf = open_mdf(path)
        try:
            text = mdf.header.comment
        finally:
            mdf.close()
        return _json_or_none(_mdf_comment_text(text))
    return None


def _mdf_comment_text(comment: str) -> str:
    """An MDF4 header comment's text: asammdf gives it as the ``<HDcomment><TX>`` XML it stores."""
    import xml.etree.ElementTree as ET

    if not comment.lstrip().startswith("<"):
        return comment
    try:
        tx = ET.fromstring(comment).find("TX")
    except ET.ParseError:
        return comment
    return "" if tx is None or tx.text is None else tx.text


def _json_or_none(text: str):
    try:
        return json.loads(text)
    except ValueError:
        return None


def record_digest(path: Path) -> str:
    """The :func:`data_digest` of a Parquet or MDF4 file's record, as
    :func:`hdhils.records.read_record` reads it."""
    from hdhils.records import read_record

    r = read_record(path)
    return data_digest(r.time_s, r.columns)


def describe(prov: dict) -> str:
    """One line: what made the artefact."""
    e = prov.get("ecu") or {}
    return (f"made by '{prov.get('command')}' (hdhils {prov.get('version')}), "
            f"{describe_model(prov.get('model') or {})}, ECU: {e.get('description', e.get('kind'))}")
