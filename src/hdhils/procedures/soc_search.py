"""The search for the initial SOC that balances a run's electricity (Ch.3 §3-4: |dE/C| < 0.003;
Ch.4 §8-1-4: |dE/W_eng_ref| < 0.03).

Both ratios rise with the initial SOC (a fuller battery is used more and charged less), so the
search steps from the set's initial SOC towards the side the ratio points to, halfway to the
window's edge, brackets the root and closes in with Brent's method; it stops at the first run
whose ratio is inside the limit. The window is the reference ECU's SOC window (20-90 %): outside
it the ECU neither assists nor regenerates, so a balance found there would say nothing.
"""
from __future__ import annotations

from scipy.optimize import brentq

from hdhils.control.ecu_parallel import SOC_WINDOW_PCT


class _Balanced(Exception):
    def __init__(self, soc: float):
        super().__init__(soc)
        self.soc = soc


def search_initial_soc(ratio, start_pct: float, limit: float) -> float | None:
    """The first initial SOC [%] tried whose ``ratio(soc)`` is inside +-``limit``, or None if no
    SOC within the window gives one (the caller then takes the best run it has). ``ratio`` is
    called once for each SOC tried."""
    tried: dict[float, float] = {}

    def balance(soc: float) -> float:
        if soc in tried:  # Brent's method starts by evaluating the bracket's ends again
            return tried[soc]
        tried[soc] = r = ratio(soc)
        if abs(r) < limit:
            raise _Balanced(soc)
        return r

    lo, hi = SOC_WINDOW_PCT
    try:
        f_start = balance(start_pct)
        edge = lo if f_start > 0 else hi
        middle = start_pct + (edge - start_pct) * 0.5
        f_middle = balance(middle)
        a, b = (start_pct, middle) if f_start * f_middle < 0 else (middle, edge)
        if f_start * f_middle < 0 or f_middle * balance(edge) <= 0:
            brentq(balance, min(a, b), max(a, b), xtol=1e-4, maxiter=40)
    except _Balanced as found:
        return found.soc
    return None
