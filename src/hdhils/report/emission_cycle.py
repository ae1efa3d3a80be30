"""Terminal text and HTML report of the exhaust-gas measurement cycle (Ch.4 §8)."""
from __future__ import annotations

import numpy as np

from hdhils.procedures import prerequisites
from hdhils.procedures.emission_cycle import BALANCE_LIMIT, SYSTEM_SHAFT
from hdhils.procedures.fuel_economy import CHANNELS
from hdhils.procedures.measurement_cycle import FLAGS, OTHER_FLAGS, TABLE2_FLAGS
from hdhils.procedures.speed_trace import CUMULATIVE_DEVIATION_MAX_S, ONE_DEVIATION_MAX_S
from hdhils.report.fuel_economy import caveat_lines, constants_table, deviation_lines
from hdhils.report.html import Report

CYCLE_MET = "Ch.4 §8-1-3, §8-1-4"


def _ratio(r) -> str:
    return f"{r.dE_over_W:+.5f}" if np.isfinite(r.dE_over_W) else "no engine work"


def cycle_criteria(r) -> list[tuple[str, str, str, bool]]:
    rows = [(f"prerequisite: {p.name}", p.clause, f"{p.status}: {p.evidence}", p.passed) for p in r.prerequisites]
    return rows + [
        (f"speed trace: one deviation <= {ONE_DEVIATION_MAX_S:g} s", "Ch.4 §8-1-3 Table 1 item 1",
         f"{r.trace.longest_s:.1f} s", r.trace.longest_s <= ONE_DEVIATION_MAX_S + 1e-9),
        (f"speed trace: cumulative deviation <= {CUMULATIVE_DEVIATION_MAX_S:g} s", "Ch.4 §8-1-3 Table 1 item 2",
         f"{r.trace.cumulative_s:.1f} s", r.trace.cumulative_s <= CUMULATIVE_DEVIATION_MAX_S + 1e-9),
        (f"|dE / W_eng_ref| < {BALANCE_LIMIT:g}", "Ch.4 §8-1-4",
         f"{_ratio(r)} at initial SOC {r.initial_soc_pct:.2f} % (dAh {r.delta_ah:+.4f}, V_nominal "
         f"{r.nominal_voltage_v:g} V)", r.balanced)]


def cycle_verdict(r) -> str:
    return prerequisites.verdict(r.valid, r.prerequisites, CYCLE_MET)


def cycle_text(r, output) -> str:
    c = r.cycle
    lines = [f"Exhaust-gas measurement cycle (Ch.4 §8): {r.vehicle}, transmission {r.transmission}",
             f"  JE05 run with the driver model at initial SOC {r.initial_soc_pct:.2f} %: dAh {r.delta_ah:+.4f}, "
             f"dE/W_eng_ref {_ratio(r)} (limit {BALANCE_LIMIT:g}, Ch.4 §8-1-4; not Ch.3's |dE/C| < 0.003)",
             f"  speed trace (Ch.4 §8-1-3): {len(r.trace.deviations)} deviation(s), longest {r.trace.longest_s:.1f} s, "
             f"cumulative {r.trace.cumulative_s:.1f} s",
             f"  W_eng_ref {c.w_eng_ref_kwh:.4f} kWh (positive test engine work, §9-3-2 (2)); W_sys_ref "
             f"{c.w_sys_ref_kwh:.4f} kWh ({SYSTEM_SHAFT[r.model]}, §11)",
             f"  engine full load: {r.max_torque_nm:g} Nm, {r.max_power_kw:.2f} kW (Table 3's maxima)",
             "  rows flagged: " + ", ".join(f"{k} {int(np.sum(c.columns[k] > 0.5))}" for k in FLAGS)
             + (" (gear changes held, §8-1-3)" if r.hold_shifts else "")]
    lines += deviation_lines(r.trace)
    if r.exempt_s > 0.0:
        lines.append(f"  {r.exempt_s:.1f} s below the band with the accelerator fully depressed (not counted, §8-1-3)")
    if not r.balanced:
        lines.append(f"  no initial SOC within the reference ECU's window gives |dE/W_eng_ref| < {BALANCE_LIMIT:g}")
    lines += caveat_lines(r, ": the cycle is not a real vehicle's")
    lines.append(f"wrote {output} ({c.time_s.size} rows at 1 Hz)")
    lines.append(f"overall: {cycle_verdict(r)}")
    return "\n".join(lines) + "\n"


def cycle_report(r, inputs, vehicle_name: str) -> Report:
    report = Report(f"Exhaust-gas measurement cycle (Kokujikan No. 281, Ch.4 §8): {vehicle_name}",
                    rows=cycle_criteria(r), inputs=list(inputs), verdict=cycle_verdict(r))
    c = r.cycle
    report.notes += [f"vehicle: {r.vehicle}; transmission {r.transmission}",
                     f"W_eng_ref {c.w_eng_ref_kwh:.4f} kWh: the positive test engine work of the 1 Hz cycle (§9-3-2 "
                     f"(2)); W_sys_ref {c.w_sys_ref_kwh:.4f} kWh: the positive work at the {SYSTEM_SHAFT[r.model]} "
                     "over the run's 10 Hz log (§11; column system_work_kwh, cumulative)",
                     "negative test torque replaced by the engine friction torque curve eg_loss at that speed (§8-2)"
                     + ("; gear-change periods hold the row before them (§8-1-3)" if r.hold_shifts else "")]
    report.notes += [f"WARNING, the cycle rests on a physically impossible map: {w}" for w in r.warnings]
    report.notes += [f"PROVISIONAL: {s}" for s in r.stand_ins]
    report.manifest.update(provisional=bool(r.stand_ins), stand_ins=r.stand_ins, warnings=r.warnings,
                           criteria_met=r.valid, w_eng_ref_kwh=c.w_eng_ref_kwh, w_sys_ref_kwh=c.w_sys_ref_kwh)
    report.tables.append(("Initial SOC search (Ch.4 §8-1-4)", ["run", "initial SOC %", "dAh", "dE/W_eng_ref"],
                          [[str(k + 1), f"{i.initial_soc_pct:.4f}", f"{i.delta_ah:+.4f}",
                            f"{i.dE_over_W:+.5f}" if np.isfinite(i.dE_over_W) else "no engine work"]
                           for k, i in enumerate(r.iterations)]))
    report.tables.append(("Rows flagged for Table 2 (§9-3-3)", ["flag", "rows"],
                          [[k, str(int(np.sum(c.columns[k] > 0.5)))] for k in TABLE2_FLAGS]))
    report.tables.append(("Other rows flagged: gear changes (§8-1-3), motoring replaced by the friction curve (§8-2)",
                          ["flag", "rows"], [[k, str(int(np.sum(c.columns[k] > 0.5)))] for k in OTHER_FLAGS]))
    report.tables.append(constants_table(r))
    report.figures.append(("the JE05 run's speed (simulated thick, light; JE05 thin, dark) and the measurement "
                           "cycle's engine speed and torque at 1 Hz, the friction curve where motored (Ch.4 §8)",
                           lambda fig: _cycle_traces(fig, r)))
    return report


def _cycle_traces(fig, r):
    c, run = r.cycle, r.run
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True, height_ratios=[1, 1, 1])
    # the simulated speed wide and pale underneath, JE05 thin on top: both stay visible where they agree
    ax1.plot(run.time_s, run.channels[CHANNELS[r.model].speed], color="#f0a070", lw=1.6, label="simulated", zorder=1)
    ax1.plot(run.time_s, run.channels["v_ref_kmh"], color="#246", lw=0.6, label="JE05", zorder=2)
    ax1.set_ylabel("speed [km/h]")
    ax1.legend(loc="upper right", fontsize=8)
    ax1.set_title("JE05 run (Ch.4 §8-1-3) and the measurement cycle at 1 Hz")
    ax2.plot(c.time_s, c.columns["engine_speed_rpm"], color="#333", lw=0.6)
    ax2.set_ylabel("engine [r/min]")
    ax3.plot(c.time_s, c.columns["engine_torque_nm"], color="#333", lw=0.6)
    motoring = c.columns["motoring"] > 0.5
    ax3.plot(c.time_s[motoring], c.columns["engine_torque_nm"][motoring], ".", ms=2, color="#06a",
             label="friction torque (§8-2)")
    ax3.set_ylabel("engine [Nm]")
    ax3.set_xlabel("time [s]")
    ax3.legend(loc="upper right", fontsize=8)
