"""Terminal text and HTML report of the HILS verification against the actual vehicle (Ch.5)."""
from __future__ import annotations

import numpy as np

from hdhils.procedures import prerequisites
from hdhils.procedures.stats import r2_text
from hdhils.report.fuel_economy import caveat_lines
from hdhils.report.html import Report, status_word

MET = "Ch.5 §6-1, §6-2"
LABELS = {"vehicle_speed": "vehicle speed", "engine_speed": "engine speed", "motor_torque": "motor torque",
          "motor_output": "motor output", "engine_torque": "engine torque", "engine_output": "engine output",
          "storage_output": "storage-device output"}
UNITS = {"vehicle_speed": "km/h", "engine_speed": "r/min", "motor_torque": "Nm", "motor_output": "kW",
         "engine_torque": "Nm", "engine_output": "kW", "storage_output": "kW"}


def criteria(r) -> list[tuple[str, str, str, bool]]:
    rows = [(f"prerequisite: {p.name}", p.clause, f"{p.status}: {p.evidence}", p.passed) for p in r.prerequisites]
    for comparison, clause in ((r.one_heap, "Ch.5 §6-1 Table 1"), (r.full, "Ch.5 §6-2-1 Table 2")):
        name = "one heap" if comparison is r.one_heap else "entire JE05"
        speed = [comparison.items[k] for k in ("vehicle_speed", "engine_speed")]
        rows.append((f"{name}: vehicle speed or engine speed r² >= {speed[0].limit:g}", clause,
                     f"vehicle speed {_r2(comparison, 'vehicle_speed')}, engine speed "
                     f"{_r2(comparison, 'engine_speed')}", any(i.passed for i in speed)))
        for key, item in comparison.items.items():
            if key in ("vehicle_speed", "engine_speed"):
                continue
            judged = "" if item.judged else " (reported, not judged: fuel economy test, §6-2-4)"
            rows.append((f"{name}: {LABELS[key]} r² >= {item.limit:g}{judged}", clause, _r2(comparison, key),
                         item.passed if item.judged else None))
        for key, (value, _, ok, text) in comparison.ratios.items():
            rows.append((f"{name}: {text}", "Ch.5 §6-2-3" if key == "balance" else clause, f"{value:.4f}", ok))
        if comparison.gear_mismatches is not None:
            rows.append((f"{name}: the vehicle test's gear positions, outside 1 s around its gear changes",
                         "Ch.5 §5-1", f"{comparison.gear_mismatches} of {comparison.time_s.size} points differ",
                         comparison.gear_mismatches == 0))
    return rows


def _r2(c, key: str) -> str:
    """An item's r², and beside it the r² at lag 0 when a lag was found (``--max-lag-s``)."""
    text = r2_text(c.items[key].r2)
    if c.items_at_zero_lag is not None:
        text += f" (at lag 0: {r2_text(c.items_at_zero_lag[key].r2)})"
    return text


def verdict(r) -> str:
    return prerequisites.verdict(r.criteria_met, r.prerequisites, MET)


def table_text(r) -> str:
    lines = [f"HILS verification against the actual vehicle (Ch.5): {r.vehicle}, purpose: {r.purpose} test"]
    for comparison in (r.one_heap, r.full):
        lag = (f"lag {comparison.lag_s:+g} s found (--max-lag-s; positive: the record lags the HILS)"
               if comparison.items_at_zero_lag is not None else "no lag searched (--max-lag-s S to search one)")
        lines.append(f"{comparison.condition}: {lag}, "
                     f"{comparison.time_s.size} points" + (f", {int(comparison.omitted.sum())} omitted around gear "
                                                           "changes" if comparison.omitted.any() else ""))
    lines.append(f"  FE: HILS {r.fe_hils_km_per_l:.4f} km/L, vehicle {r.fe_vehicle_km_per_l:.4f} km/L (the fuel "
                 "efficiency calculation-assisting program on each side, §6-2-2 (2))")
    lines += [f"  {status_word(ok):<8}  {crit:<62} {found}  ({clause})"
              for crit, clause, found, ok in criteria(r) if not crit.startswith("prerequisite")]
    lines += [f"note: {n}" for n in r.notes]
    lines += caveat_lines(r)
    lines.append(f"overall: {verdict(r)}")
    return "\n".join(lines) + "\n"


def build_report(r, inputs, vehicle_name: str) -> Report:
    report = Report(f"HILS verification against the actual vehicle (Kokujikan No. 281, Ch.5): {vehicle_name}",
                    rows=criteria(r), inputs=list(inputs), verdict=verdict(r))
    report.notes += [f"vehicle: {r.vehicle}; purpose: the {r.purpose} test (§6-2-4)",
                     *(f"{c.condition}: lag {c.lag_s:+g} s, {int(c.omitted.sum())} of {c.time_s.size} points omitted "
                       "around gear changes (§6-1, §6-2-1)" for c in (r.one_heap, r.full)), *r.notes]
    report.manifest.update(criteria_met=r.criteria_met, one_heap_pass=r.one_heap.passed, full_pass=r.full.passed)
    for comparison in (r.one_heap, r.full):
        report.figures.append((f"{comparison.condition}: each item over time, the HILS (thick, light) under the "
                               "vehicle test (thin, dark); grey: the points left out around gear changes",
                               lambda fig, c=comparison: _overlay(fig, c)))
        report.figures.append((f"{comparison.condition}: each item, HILS against vehicle test, with its regression "
                               "and r²", lambda fig, c=comparison: _scatter(fig, c)))
    return report


def _overlay(fig, c):
    keys = list(c.items)
    axes = fig.subplots(len(keys), 1, sharex=True)
    for ax, key in zip(axes, keys):
        ax.plot(c.time_s, c.hils[key], color="#f0a070", lw=1.6, label="HILS", zorder=1)  # under: both show
        ax.plot(c.time_s, c.vehicle[key], color="#246", lw=0.6, label="vehicle test", zorder=2)
        if c.omitted.any():
            ax.fill_between(c.time_s, 0, 1, where=c.omitted, transform=ax.get_xaxis_transform(), color="#ddd")
        ax.set_ylabel(UNITS[key], fontsize=7)
        ax.set_title(LABELS[key], fontsize=8, loc="left")
    axes[0].legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{c.condition}: the two sides (omitted periods shaded)")


def _scatter(fig, c):
    keys = list(c.items)
    axes = fig.subplots(2, (len(keys) + 1) // 2).ravel()
    keep = ~c.omitted
    for ax, key in zip(axes, keys):
        x, y = c.vehicle[key][keep], c.hils[key][keep]
        ax.plot(x, y, ".", ms=1.5, color="#246")
        line = np.array([min(x.min(), y.min()), max(x.max(), y.max())])
        ax.plot(line, line, color="black", lw=0.6)
        item = c.items[key]
        ax.set_title(f"{LABELS[key]}: r² {r2_text(item.r2)}", fontsize=8)
        ax.set_xlabel(f"vehicle [{UNITS[key]}]", fontsize=7)
        ax.set_ylabel(f"HILS [{UNITS[key]}]", fontsize=7)
    for ax in axes[len(keys):]:
        ax.axis("off")
    fig.suptitle(f"{c.condition}: HILS against the vehicle test")
