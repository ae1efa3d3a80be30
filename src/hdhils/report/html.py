"""Self-contained HTML reports: a criteria table with clause references, notes, figures
(PNG embedded), and a manifest of input hashes and the tool version beside it."""
from __future__ import annotations

import base64
import hashlib
import html
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

from hdhils import __version__


@dataclass
class Report:
    title: str
    # criterion, clause, found, passed (None: reported, not judged)
    rows: list[tuple[str, str, str, bool | None]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    tables: list[tuple[str, list[str], list[list[str]]]] = field(default_factory=list)
    figures: list = field(default_factory=list)  # (caption, a callable drawing on a matplotlib Figure)
    inputs: list[Path] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
    verdict: str = ""  # the overall line, if more than PASS / FAIL (e.g. criteria met, a prerequisite not)
    manifest: dict = field(default_factory=dict)  # more of the procedure's own in manifest.json


def status_word(ok: bool | None) -> str:
    """A criterion's result: pass, FAIL, or reported (shown, not part of the verdict)."""
    return "reported" if ok is None else ("pass" if ok else "FAIL")


def sha256_of(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _figure_png(draw) -> str:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 5.6), layout="constrained")  # 1100 x 616 px: a laptop screen's width
    draw(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return base64.b64encode(buf.getvalue()).decode()


def render(report: Report) -> dict[str, str]:
    """File name -> text: ``index.html`` and ``manifest.json``."""
    e = html.escape
    passed = all(r[3] for r in report.rows if r[3] is not None)
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{e(report.title)}</title>",
             "<style>body{font-family:sans-serif;max-width:1120px;margin:2em auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #bbb;padding:3px 8px;font-size:90%}.pass{color:#060}.fail{color:#b00;"
             "font-weight:bold}</style></head><body>",
             f"<h1>{e(report.title)}</h1>",
             f"<p>hdhils {e(__version__)} &mdash; overall: <span class='{'pass' if passed else 'fail'}'>"
             f"{e(report.verdict or ('PASS' if passed else 'FAIL'))}</span></p>",
             "<h2>Criteria</h2><table><tr><th>criterion</th><th>clause</th><th>found</th><th>result</th></tr>"]
    for criterion, clause, found, ok in report.rows:
        parts.append(f"<tr><td>{e(criterion)}</td><td>{e(clause)}</td><td>{e(found)}</td>"
                     f"<td class='{'fail' if ok is False else 'pass'}'>{status_word(ok)}</td></tr>")
    parts.append("</table>")
    if report.notes:
        parts.append("<h2>Notes</h2><ul>" + "".join(f"<li>{e(n)}</li>" for n in report.notes) + "</ul>")
    for caption, header, body in report.tables:
        parts.append(f"<h2>{e(caption)}</h2><table><tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr>")
        parts.extend("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in body)
        parts.append("</table>")
    if report.figures:
        parts.append("<h2>Figures</h2>")
        parts.extend(f"<figure style='margin:1em 0'><img style='max-width:100%' alt='figure {k + 1}: {e(caption)}' "
                     f"src='data:image/png;base64,{_figure_png(draw)}'><figcaption>Figure {k + 1}: {e(caption)}"
                     "</figcaption></figure>" for k, (caption, draw) in enumerate(report.figures))
    content = (report.manifest.get("provenance") or {}).get("parameters_sha256")
    named = [f"<li>the parameter set's content <code>sha256 {e(content)}</code>: the hash hdhils params show and "
             "every provenance record name it by (a file's own hash, beside it, changes with its comments and "
             "layout)</li>"] if content else []
    parts.append("<h2>Inputs</h2><ul>" + "".join(named) + "".join(
        f"<li>{e(str(p))} <code>sha256 {sha256_of(p)}</code></li>" for p in report.inputs) + "</ul></body></html>\n")
    manifest = {"tool": "hdhils", "version": __version__, "title": report.title, "pass": passed,
                "verdict": report.verdict or ("PASS" if passed else "FAIL"),
                "inputs": {str(p): sha256_of(p) for p in report.inputs}, "outputs": report.outputs, **report.manifest}
    return {"index.html": "".join(parts), "manifest.json": json.dumps(manifest, indent=1) + "\n"}
