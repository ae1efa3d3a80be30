"""From a component result to files: a vehicle set (``--merge``) or a fragment, and a report.

Nothing is written unless every rule passed and the produced maps validate against the model's
schema; all files of one run are written together.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hdhils.components.common import ComponentResult
from hdhils.fileio import earlier_report, write_files_atomically
from hdhils.params import load, reference
from hdhils.params.io import dumps_toml, dumps_toml_values, merge
from hdhils.params.paramset import RawValue
from hdhils.report.html import Report, render

CLAUSES = {"engine": "Ch.2 §3", "motor": "Ch.2 §4", "generator": "Ch.2 §4", "battery": "Ch.2 §5"}


def finish(result: ComponentResult, output: Path | str, merge_into: str | None = None,
           report_dir: Path | str | None = None) -> tuple[list[Path], list[str]]:
    """Check, merge or validate, and write; returns the files written and notes for the user."""
    result.require()
    output = Path(output)
    where = f"hdhils components {result.component} ({', '.join(str(p) for p in result.inputs)})"
    updates = {name: RawValue(value, where) for name, value in result.parameters.items()}
    notes = list(result.notes)
    if merge_into is not None:
        base = load(merge_into)
        ps, merge_notes = merge(base, updates, f"{base.source}; {result.component} maps from {where}")
        notes += merge_notes
        text = dumps_toml(ps)
    else:
        merge(reference(result.model), updates, where)  # validates the produced maps; result discarded
        text = dumps_toml_values(result.model, where, result.parameters, fragment=True)
    files = {output: text}
    if report_dir is not None:
        report_dir = Path(report_dir)
        report = Report(f"Component test processing: {result.component} ({CLAUSES[result.component]})",
                        rows=[(c.rule, c.clause, c.found, c.passed) for c in result.checks], notes=notes,
                        figures=result.plots, inputs=result.inputs, outputs=[str(output)])
        report.tables.append(("Parameters produced", ["parameter", "shape", "min", "max"],
                              [[name, "x".join(map(str, np.shape(v))) or "scalar", f"{np.min(v):g}",
                                f"{np.max(v):g}"] for name, v in result.parameters.items()]))
        for name, text_ in render(report).items():
            files[report_dir / name] = text_
    replaced = earlier_report(report_dir)
    write_files_atomically(files, [report_dir])
    return list(files), notes + ([replaced] if replaced else [])

