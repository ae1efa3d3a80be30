"""Terminal table and HTML report of the fuel consumption rate procedure (Ch.3 §3)."""
from __future__ import annotations

import math
import textwrap

import numpy as np

from hdhils.procedures import prerequisites
from hdhils.procedures.fuel import ELECTRICITY_BALANCE_LIMIT
from hdhils.procedures.fuel_economy import CHANNELS
from hdhils.procedures.speed_trace import CUMULATIVE_DEVIATION_MAX_S, ONE_DEVIATION_MAX_S
from hdhils.report.html import Report


def ratio_text(dE_over_C: float) -> str:
    """dE/C as printed; a run that used no fuel has none (C = 0)."""
    return f"{dE_over_C:+.5f}" if math.isfinite(dE_over_C) else "no fuel"


def exemption_text(m) -> str:
    """Ch.3 §3-3's exemption, said with what it costs: the time and the distance not run."""
    reference_km = float(np.trapezoid(m.run.channels["v_ref_kmh"], m.run.time_s) / 3600.0)
    return (f"{m.exempt_s:.1f} s below the band with the accelerator fully depressed (the vehicle cannot go faster: "
            f"not counted, Ch.3 §3-3); it covers {m.distance_km:.3f} km of the mode's {reference_km:.3f} km, and its "
            "km/L are over that distance")


def criteria(result) -> list[tuple[str, str, str, bool]]:
    """(criterion, clause, found, passed): the prerequisites, then every mode's."""
    rows = [(f"prerequisite: {p.name}", p.clause, f"{p.status}: {p.evidence}", p.passed) for p in result.prerequisites]
    for name, m in result.modes.items():
        rows += [(f"{name}: one deviation <= {ONE_DEVIATION_MAX_S:g} s", "Ch.3 §3-3 Table 1 item 1",
                  f"{m.trace.longest_s:.1f} s", m.trace.longest_s <= ONE_DEVIATION_MAX_S + 1e-9),
                 (f"{name}: cumulative deviation <= {CUMULATIVE_DEVIATION_MAX_S:g} s", "Ch.3 §3-3 Table 1 item 2",
                  f"{m.trace.cumulative_s:.1f} s", m.trace.cumulative_s <= CUMULATIVE_DEVIATION_MAX_S + 1e-9),
                 (f"{name}: |dE/C| < {ELECTRICITY_BALANCE_LIMIT:g}", "Ch.3 §3-4",
                  f"{ratio_text(m.dE_over_C)} at initial SOC {m.initial_soc_pct:.2f} %", m.balanced)]
    return rows


def table_text(result) -> str:
    mark = lambda m: " (provisional)" if m.provisional else ""  # noqa: E731
    lines = [f"Fuel consumption rate (Ch.3 §3): {result.vehicle}",
             f"  category {result.category.category} ({result.category.vehicle_type}), test mass "
             f"{result.category.test_mass_kg:g} kg, transmission {result.transmission}, intercity ratio "
             f"{result.category.intercity_ratio_pct:g} %",
             f"{'mode':<11}{'km':>8}{'fuel L':>9}{'km/L':>8}{'SOC0 %':>8}{'dAh':>9}{'dE/C':>10}{'dev':>5}"
             f"{'cum s':>7}  valid"]
    for name, m in result.modes.items():
        lines.append(f"{name:<11}{m.distance_km:8.3f}{m.fuel_l:9.4f}{m.km_per_l:8.3f}{m.initial_soc_pct:8.2f}"
                     f"{m.delta_ah:+9.4f}{ratio_text(m.dE_over_C):>10}{len(m.trace.deviations):5d}"
                     f"{m.trace.cumulative_s:7.1f}"
                     f"  {'yes' if m.valid else 'NO'}{mark(m)}")
    if "intercity" not in result.modes:
        lines.append("intercity mode not run: the category's intercity running ratio is 0 %")
    lines.append(f"combined (city + intercity, a = {result.category.intercity_ratio_pct:g} %): "
                 + combined_text(result))
    for name, m in result.modes.items():
        lines += deviation_lines(m.trace, f"{name} ")
        if m.exempt_s > 0.0:
            lines.append(f"  {name}: {exemption_text(m)}")
        if m.balance_failure:
            lines.append(f"  {name}: {m.balance_failure}")
    lines += caveat_lines(result, ": the km/L are not a real vehicle's")
    lines.append(f"overall: {verdict(result)}")
    return "\n".join(lines) + "\n"


def constants_table(result) -> tuple[str, list[str], list[list[str]]]:
    """The reference ECU's constants a run used, each with where it came from."""
    return ("The reference ECU's constants not from the vehicle's set (docs/reference_ecu.md; --fitted-constants "
            "FILE to give others)", ["constant", "value", "source"],
            [[k, str(v), "given (--fitted-constants)" if k in result.fitted_given else "default: fitted to Attached "
              "Sheet 3 or 4 or chosen for long cycles, the same for every vehicle"] for k, v in result.fitted.items()])


def deviation_lines(trace, prefix: str = "") -> list[str]:
    """One line per speed deviation of a :class:`hdhils.procedures.speed_trace.TraceCheck`."""
    return [f"  {prefix}speed deviation at {d.start_s:.1f} s for {d.duration_s:.1f} s, {d.side} the band by "
            f"{d.worst_kmh:.2f} km/h{' (start or gear change: not in the total)' if d.excluded else ''}"
            for d in trace.deviations]


def caveat_lines(result, warning_consequence: str = "") -> list[str]:
    """What a result's figures rest on: its stand-ins, the set's impossible maps, the prerequisites."""
    lines = [f"provisional: {line}" for line in result.stand_ins]
    if result.warnings:
        lines.append(f"warning: the set has {len(result.warnings)} map(s) converting more power than they take "
                     f"(details on stderr, in the JSON and the report){warning_consequence}")
    for p in result.prerequisites:
        lines.append(f"prerequisite, {p.name} ({p.clause}): {p.status}")
        lines.extend(textwrap.wrap(p.evidence, 100, initial_indent="  ", subsequent_indent="  "))
    return lines


def verdict(result) -> str:
    """PASS only with every criterion and prerequisite; else what holds and what does not."""
    return prerequisites.verdict(result.criteria_met, result.prerequisites, "Ch.3 §3-3 to §3-5")


def build_report(result, vehicle_ps, inputs, vehicle_name: str) -> Report:
    """``vehicle_name``: the short name the title gives (the embedded set's, or the file's); the set's
    full source stands in the notes."""
    report = Report(f"Fuel consumption rate (Kokujikan No. 281, Ch.3 §3): {vehicle_name}",
                    rows=criteria(result), inputs=list(inputs), verdict=verdict(result))
    report.notes += [f"vehicle: {result.vehicle}",
                     f"category {result.category.category}: {result.category.vehicle_type}, "
                     f"{result.category.gross_vehicle_weight}; parameters set from it: " + "; ".join(result.notes),
                     f"V_nominal {result.nominal_voltage_v:g} V, rho {result.density_kg_l:g} kg/L, "
                     f"Hu {result.lower_heating_value_j_kg:g} J/kg (Ch.3 §3-4)",
                     "fuel: the fuel efficiency calculation-assisting program (Ch.1 §2) over the engine operating "
                     "points logged every 0.1 s (Ch.3 §3-3: 0.2 s or less)"]
    report.notes += [f"WARNING, the km/L rest on a physically impossible map: {w}" for w in result.warnings]
    report.notes += [f"PROVISIONAL, the combined figure rests on a stand-in: {line}" for line in result.stand_ins]
    report.notes += [f"{name} mode: {exemption_text(m)}" for name, m in result.modes.items() if m.exempt_s > 0.0]
    report.manifest.update(provisional=result.provisional, stand_ins=result.stand_ins, warnings=result.warnings,
                           criteria_met=result.criteria_met)
    report.tables.append(("Results per running mode (Ch.3 §3-5)",
                          ["mode", "distance km", "fuel L", "km/L", "initial SOC %", "dAh", "dE/C", "valid"],
                          [[n, f"{m.distance_km:.3f}", f"{m.fuel_l:.4f}", f"{m.km_per_l:.3f}",
                            f"{m.initial_soc_pct:.3f}", f"{m.delta_ah:+.4f}", ratio_text(m.dE_over_C),
                            ("yes" if m.valid else "NO") + (" (provisional)" if m.provisional else "")]
                           for n, m in result.modes.items()]
                          + [["combined", "", "", combined_text(result, unit=""), "", "", "", ""]]))
    report.tables.append(("Initial SOC search (Ch.3 §3-4)", ["mode", "run", "initial SOC %", "dAh", "dE/C"],
                          [[n, str(k + 1), f"{i.initial_soc_pct:.4f}", f"{i.delta_ah:+.4f}", ratio_text(i.dE_over_C)]
                           for n, m in result.modes.items() for k, i in enumerate(m.iterations)]))
    report.tables.append(constants_table(result))
    deviations = [[n, f"{d.start_s:.1f}", f"{d.duration_s:.1f}", d.side, f"{d.worst_kmh:.2f}",
                   "yes" if d.excluded else "no"] for n, m in result.modes.items() for d in m.trace.deviations]
    report.tables.append(("Speed deviations (Ch.3 §3-3)", ["mode", "start s", "duration s", "side", "worst km/h",
                                                           "start/gear change"], deviations or [["none"] + [""] * 5]))
    for name, m in result.modes.items():
        report.figures.append((f"the {name} mode's simulated speed (thick, light) over the reference (thin, dark) "
                               "in the tolerance band, deviations shaded red; below, the storage's SOC (Ch.3 §3-3, "
                               "§3-4)", lambda fig, name=name, m=m: _speed_and_soc(fig, name, m,
                                                                                   CHANNELS[result.model])))
    report.figures.append(("every mode's engine operating points (logged every 0.1 s) over the fuel map and the "
                           "full-load curve: where the km/L are read (Ch.3 §3-5)",
                           lambda fig: _operating_points(fig, result.modes, vehicle_ps, CHANNELS[result.model])))
    return report


SOC_AXIS_MIN_SPAN_PCT = 2.0  # a nearly flat SOC is drawn flat, not as noise magnified to the axis


def _speed_and_soc(fig, name, m, names):
    t, ch = m.run.time_s, m.run.channels
    ax1, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    ax1.fill_between(t, m.trace.lower_kmh, m.trace.upper_kmh, color="#cde", label="tolerance band (±2 km/h, ±1 s)")
    ax1.plot(t, ch[names.speed], color="#f0a070", lw=1.6, label="simulated", zorder=1)  # under: the reference shows
    ax1.plot(t, ch["v_ref_kmh"], color="#246", lw=0.6, label="reference", zorder=2)
    for d in m.trace.deviations:
        ax1.axvspan(d.start_s, d.start_s + d.duration_s, color="red", alpha=0.3)
    ax1.set_ylabel("speed [km/h]")
    ax1.set_title(f"{name} mode: speed trace (Ch.3 §3-3, Fig. 1)")
    fig.legend(*ax1.get_legend_handles_labels(), loc="outside lower center", ncol=3)  # off the trace
    soc = ch["RESS_SOC"]
    ax2.plot(t, soc, color="#070", lw=0.8)
    middle, half = (soc.max() + soc.min()) / 2.0, max(soc.max() - soc.min(), SOC_AXIS_MIN_SPAN_PCT) / 2.0 * 1.1
    ax2.set_ylim(middle - half, middle + half)
    ax2.set_ylabel("SOC [%]")
    ax2.set_xlabel("time [s]")


MODE_COLOURS = {"city": "#c40", "intercity": "#06a", "urban": "#292"}


def _operating_points(fig, modes, ps, names):
    ax = fig.subplots()
    n, tq = np.asarray(ps["eg_fuel_rev"]), np.asarray(ps["eg_fuel_tq"])
    grid = ax.contourf(n, tq, np.asarray(ps["fuel_consumption"]).T, levels=12, cmap="Greys", alpha=0.6)
    fig.colorbar(grid, ax=ax, label="fuel [L/h]")
    ax.plot(ps["eg_rev"], ps["eg_max_trq"], color="black", lw=1, label="maximum torque")
    def spread(item):  # the operating points' number of distinct 10 r/min x 5 Nm cells
        ch = item[1].run.channels
        return len(set(zip(np.round(ch[names.engine_speed] / 10.0), np.round(ch[names.engine_torque] / 5.0))))

    for item in sorted(modes.items(), key=spread, reverse=True):  # the most spread first: none hides another
        name, ch = item[0], item[1].run.channels
        ax.plot(ch[names.engine_speed], ch[names.engine_torque], ".", ms=1.5 if spread(item) > 100 else 6.0,
                color=MODE_COLOURS.get(name, "#555"), label=f"operating points, {name} mode")  # a steady mode: big
    ax.set_xlabel("engine speed [r/min]")
    ax.set_ylabel("engine torque [Nm]")
    ax.set_title("Engine operating points over the fuel map (Ch.3 §3-5)")
    for handle in ax.legend(loc="lower right", fontsize=8).legend_handles:
        handle.set_markersize(6.0)


def combined_text(result, unit: str = " km/L") -> str:
    """The combined figure, or why there is none (a mode it needs not valid)."""
    if not math.isfinite(result.combined_km_per_l):
        invalid = [n for n, m in result.modes.items() if not m.valid]
        return f"none: the {' and '.join(invalid)} mode{'s' if len(invalid) > 1 else ''} not valid"
    return f"{result.combined_km_per_l:.3f}{unit}{' (provisional)' if result.provisional else ''}"
