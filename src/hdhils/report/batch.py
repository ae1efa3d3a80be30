"""The report of a batch (``hdhils batch --report DIR``): every variant's verdict and headline
figures in one table, and each headline figure against each swept parameter (a setting that
takes more than one value in the family; the category among them)."""
from __future__ import annotations

from pathlib import Path

from hdhils.report.html import Report

# the figures a reader of each procedure's batch looks for first (the rows' names, hdhils.batch.table)
HEADLINE = {"fuel-economy": ("combined_km_per_l", "modes_city_km_per_l", "modes_intercity_km_per_l",
                             "modes_urban_km_per_l"),
            "emission-cycle": ("w_eng_ref_kwh", "w_sys_ref_kwh", "dE_over_W"),
            "simulate": ("fuel_l", "delta_ah", "distance_km")}
CLAUSE = {"fuel-economy": "Ch.3 §3", "emission-cycle": "Ch.4 §8", "simulate": "Ch.1 §5-§7 (a run, no verdict)"}


def batch_report(rows: list[dict], procedure: str, family: Path, base: str) -> Report:
    headline = [k for k in HEADLINE[procedure] if any(r.get(k) is not None for r in rows)]
    passed = sum(r["pass"] is True for r in rows)
    erred = [r for r in rows if r["error"]]
    report = Report(f"Batch: {len(rows)} variants of {procedure} over {base} ({family.name})", inputs=[family])
    report.verdict = (f"{len(rows) - len(erred)} of {len(rows)} variants ran" if procedure == "simulate" else
                      f"{passed} of {len(rows)} variants PASS") + (f"; {len(erred)} erred" if erred else "")
    for r in rows:
        found = r["error"] and f"error: {r['error']}" or ", ".join(
            f"{k} {_text(r.get(k))}" for k in headline) + (f"; not met: {r['prerequisites_not_met']}"
                                                           if r.get("prerequisites_not_met") else "")
        report.rows.append((f"variant {r['variant']}", CLAUSE[procedure], found,
                            False if r["error"] else r["pass"]))
    swept = swept_settings(rows)
    settings = [k for k in dict.fromkeys(k for r in rows for k in r) if k.startswith("set_")] + ["category"]
    report.tables.append(("Variants (their settings, headline figures and verdict)",
                          ["variant", *[s.removeprefix("set_") for s in settings], *headline, "pass", "error"],
                          [[r["variant"], *[_text(r.get(s)) for s in settings], *[_text(r.get(k)) for k in headline],
                            _text(r["pass"]), r["error"] or ""] for r in rows]))
    for setting in swept:
        report.figures.append((f"{', '.join(headline)} against {setting.removeprefix('set_')}: a point per variant "
                               "with figures (one that erred has none), a line per value of the other settings swept",
                               lambda fig, s=setting: _against(fig, rows, s, headline, [o for o in swept if o != s])))
    if not swept:
        report.notes.append("no setting takes more than one value in the family: nothing to plot against")
    return report


def swept_settings(rows: list[dict]) -> list[str]:
    """The settings (``set_*``, and the category) that take more than one value in the family."""
    names = [k for k in dict.fromkeys(k for r in rows for k in r) if k.startswith("set_")] + ["category"]
    return [k for k in names if len({str(r.get(k)) for r in rows}) > 1]


def _against(fig, rows: list[dict], setting: str, headline: list[str], others: list[str]) -> None:
    """Each headline figure against ``setting``: a line per combination of the ``others`` swept."""
    values = [r.get(setting) for r in rows]
    numbers = all(_number(v) is not None for v in values if v not in (None, ""))
    labels = sorted({str(v) for v in values}, key=lambda v: (_number(v) is None, _number(v) or 0.0, v))
    x = [_number(v) if numbers else labels.index(str(v)) for v in values]
    groups = {}
    for k, r in enumerate(rows):
        groups.setdefault(", ".join(f"{o.removeprefix('set_')} {_text(r.get(o))}" for o in others), []).append(k)
    axes = fig.subplots(1, len(headline), squeeze=False)[0]
    for ax, key in zip(axes, headline):
        for group, members in groups.items():
            points = sorted((x[k], rows[k].get(key)) for k in members if x[k] is not None and rows[k].get(key) is not None)
            ax.plot([p[0] for p in points], [p[1] for p in points], "o-", label=group or None)
        ax.set_title(key, fontsize=9)
        ax.set_xlabel(setting.removeprefix("set_"))
        if not numbers:
            ax.set_xticks(range(len(labels)), labels, rotation=45)
        ax.grid(True, alpha=0.4)
    if others:
        axes[-1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))


def _number(value) -> float | None:
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def _text(value) -> str:
    if value is None or value == "":
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)
