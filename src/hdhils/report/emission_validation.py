"""Terminal text and HTML report of the engine-bench validation (Ch.4 §9-3, §11). Imports
nothing of the simulation: a validation is a few seconds' work on two files."""
from __future__ import annotations

import numpy as np

from hdhils.procedures.emission_validation import ENGINE_STOPPED, ITEMS, UNCOVERED, WORK_DIFFERENCE_RANGE_PCT
from hdhils.procedures.stats import r2_text
from hdhils.report.html import Report

UNITS = {"speed": "r/min", "torque": "Nm", "power": "kW"}
VALID_ONLY_WITH_CYCLE = ("the verdict holds the cycle's: the g/kWh are valid for approval only on a cycle whose "
                         "'hdhils emission-cycle' verdict was PASS, as its provenance shows (Ch.4 §8)")
MET = "Ch.4 §9-3-2-2, §9-3-4"


def validation_criteria(v) -> list[tuple[str, str, str, bool]]:
    lo, hi = WORK_DIFFERENCE_RANGE_PCT
    rows = [(f"W_eng_act against W_eng_ref: {lo:g} % to +{hi:g} %", "Ch.4 §9-3-2-2",
             f"{v.work_difference_pct:+.2f} % ({v.w_eng_act_kwh:.4f} / {v.w_eng_ref_kwh:.4f} kWh)", v.work_ok)]
    for item in ITEMS:
        f, lim, ok = v.fits[item], v.limits[item], v.verdicts[item]
        unit = UNITS[item]
        rows += [(f"{item}: SE <= {lim.se_max:.4g} {unit}", "Ch.4 §9-3-4 Table 3", f"{f.see:.4g}", ok["se"]),
                 (f"{item}: slope a {lim.slope[0]:g} - {lim.slope[1]:g}", "Ch.4 §9-3-4 Table 3", f"{f.slope:.4f}",
                  ok["slope"]),
                 (f"{item}: r² >= {lim.r2_min:.4f}", "Ch.4 §9-3-4 Table 3", r2_text(f.r2), ok["r2"]),
                 (f"{item}: |b| <= {lim.intercept_max:.4g} {unit}", "Ch.4 §9-3-4 Table 3", f"{f.intercept:+.4g}",
                  ok["intercept"])]
    return rows


def validation_verdict(v) -> str:
    from hdhils.procedures import prerequisites

    return prerequisites.verdict(v.criteria_met, v.prerequisites, MET)


def shift_notes(v) -> list[str]:
    """What the time shift and the seconds left out mean for the figures."""
    counts = v.exclusion_counts()
    notes = []
    if v.shift_at_edge:
        notes.append(f"the time shift found, {v.time_shift_s:+g} s, is at the edge of the search window (+-"
                     f"{v.max_shift_s:g} s; §9-3-1 sets none): the record's lag may be larger; give --time-shift S")
    if counts[UNCOVERED]:
        notes.append(f"{counts[UNCOVERED]} s of the cycle are not covered by the record at that shift: left out of the "
                     "regressions and of both works")
    if v.work_difference_pct < 0.0:
        notes.append("W_eng_act is short of W_eng_ref partly by the document's formulas: W_ref sums the 1 Hz "
                     "cycle's positive values, W_act integrates the record, and a bench that follows the cycle "
                     "exactly does less positive work where the power changes sign between two seconds (-4.6 % on "
                     "the embedded parallel vehicle's cycle, +4.8 % on every g/kWh through §11; "
                     "docs/emission_cycle.md)")
    stopped = int(np.sum(v.excluded[ENGINE_STOPPED]))
    if stopped:
        how = "left out (--engine-stopped exclude)" if v.engine_stopped == "exclude" else \
            "counted, as §9-3-3 (1) regresses every second (--engine-stopped exclude leaves them out)"
        notes.append(f"{stopped} of {v.cycle_time_s.size} s have the engine stopped on both sides (speeds below 50 "
                     f"r/min): {how}")
    return notes


def validation_text(v, cycle_path, bench_path) -> str:
    lines = [f"Engine-bench validation (Ch.4 §9-3): {bench_path} against {cycle_path}",
             f"  f {v.f_hz:g} Hz, time shift {v.time_shift_s:+g} s (positive: the record lags the cycle, §9-3-1)",
             f"  Table 3 maxima: {v.max_torque_nm:g} Nm, {v.max_power_kw:.2f} kW; Table 2 exclusions "
             f"{'on' if v.table2 else 'off'}"]
    lines += [f"  {'pass' if ok else 'FAIL'}  {crit:<44} {found}  ({clause})"
              for crit, clause, found, ok in validation_criteria(v)]
    lines.append("  excluded points: " + ", ".join(f"{k} {n}" for k, n in v.exclusion_counts().items()))
    lines.append(f"  W_sys_ref {v.w_sys_ref_kwh:.4f} kWh -> W_sys {v.w_sys_kwh:.4f} kWh (§11)")
    for k, g in (v.emissions_g_per_kwh or {}).items():
        lines.append(f"  {k:<5} {v.emissions_g[k]:10.4g} g  {g:10.4g} g/kWh")
    lines += [f"note: {n}" for n in shift_notes(v)]
    lines.append(f"note: {VALID_ONLY_WITH_CYCLE}")
    for p in v.prerequisites:
        lines.append(f"prerequisite, {p.name} ({p.clause}): {p.status}")
        lines.append(f"  {p.evidence}")
    lines.append(f"overall: {validation_verdict(v)}")
    return "\n".join(lines) + "\n"


def validation_report(v, inputs) -> Report:
    report = Report("Engine-bench validation of the exhaust-gas measurement cycle (Kokujikan No. 281, Ch.4 §9-3)",
                    rows=[(f"prerequisite: {p.name}", p.clause, f"{p.status}: {p.evidence}", p.passed)
                          for p in v.prerequisites] + validation_criteria(v),
                    inputs=list(inputs), verdict=validation_verdict(v))
    report.notes += [f"sampling rate {v.f_hz:g} Hz; time shift {v.time_shift_s:+g} s (positive: the measured record "
                     "lags the cycle; one shift for speed and torque, §9-3-1)",
                     f"W_eng_act {v.w_eng_act_kwh:.4f} kWh (negative measured torque as zero, §9-3-2-1), W_eng_ref "
                     f"{v.w_eng_ref_kwh:.4f} kWh, W_sys_ref {v.w_sys_ref_kwh:.4f} kWh, W_sys {v.w_sys_kwh:.4f} kWh "
                     "(§11)", *shift_notes(v), VALID_ONLY_WITH_CYCLE]
    report.manifest.update(time_shift_s=v.time_shift_s, w_sys_kwh=v.w_sys_kwh,
                           emissions_g_per_kwh=v.emissions_g_per_kwh)
    report.tables.append(("Points excluded from the regressions (§9-3-3 (3), Table 2)", ["condition", "points"],
                          [[k, str(n)] for k, n in v.exclusion_counts().items()]))
    if v.emissions_g:
        report.tables.append(("Emissions per unit work (§10, §11)", ["component", "g", "g/kWh"],
                              [[k, f"{v.emissions_g[k]:.4g}", f"{g:.4g}"] for k, g in v.emissions_g_per_kwh.items()]))
    report.figures.append(("measured against the cycle, item by item, the points used and those excluded, with "
                           "the regression of Ch.4 §9-3-3", lambda fig: _scatter(fig, v)))
    report.figures.append(("the cycle (thin, dark) and the measured record shifted in time (thick, light) over "
                           "time, the excluded points marked x", lambda fig: _traces(fig, v)))
    return report


def _scatter(fig, v):
    for ax, item in zip(fig.subplots(1, 3), ITEMS):
        x, y, out = v.reference[item], v.measured[item], v.excluded[item]
        f = v.fits[item]
        ax.plot(x[~out], y[~out], ".", ms=2, color="#246", label="used")
        ax.plot(x[out], y[out], "x", ms=3, color="#c40", label="excluded")
        line = np.array([x.min(), x.max()])
        ax.plot(line, f.slope * line + f.intercept, color="black", lw=1,
                label=f"y = {f.slope:.4f} x {f.intercept:+.3g}, r² {r2_text(f.r2)}")
        ax.set_xlabel(f"test {item} [{UNITS[item]}]")
        ax.set_ylabel(f"measured {item} [{UNITS[item]}]")
        ax.legend(loc="upper left", fontsize=7, markerscale=3)
    fig.suptitle("Measured against test values, 1 s (§9-3-3)")


def _traces(fig, v):
    axes = fig.subplots(3, 1, sharex=True)
    for ax, item in zip(axes, ITEMS):
        # the measured record wide and pale underneath, the cycle thin on top: both stay visible where they agree
        ax.plot(v.cycle_time_s, v.measured[item], color="#f0a070", lw=1.6, label="measured (shifted)", zorder=1)
        ax.plot(v.cycle_time_s, v.reference[item], color="#246", lw=0.6, label="cycle", zorder=2)
        out = v.excluded[item]
        ax.plot(v.cycle_time_s[out], v.measured[item][out], "x", ms=2, color="#c40")
        ax.set_ylabel(f"{item} [{UNITS[item]}]")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title("Cycle and measured record over time (excluded points marked x)")
    axes[-1].set_xlabel("time [s]")
