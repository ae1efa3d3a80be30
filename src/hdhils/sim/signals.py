"""The interface of the HEV models for approval: Tables 2 and 3 of Kokujikan No. 281, Ch.1 §9.

Every input and output of the parallel (Table 2: 30 inputs, 36 outputs) and series (Table 3:
29 inputs, 33 outputs) models, by the tables' names, with unit and designation. ``key`` is the
name with spaces as underscores, the form used for logged channels.
"""
from __future__ import annotations

import csv
import functools
from dataclasses import asdict, dataclass
from importlib import resources

from hdhils.errors import HdhilsError

MODELS = ("parallel", "series")


@dataclass(frozen=True)
class Signal:
    block: str
    direction: str  # "input" or "output", seen from the model
    number: int
    name: str
    designation: str
    unit: str
    remarks: str

    @property
    def key(self) -> str:
        return self.name.replace(" ", "_")

    def to_dict(self) -> dict:
        return {**asdict(self), "key": self.key}


@functools.lru_cache(maxsize=None)
def signals(model: str) -> tuple[Signal, ...]:
    """The interface table of ``model``, in the table's order."""
    if model not in MODELS:
        raise HdhilsError(f"unknown model {model!r}; expected one of {', '.join(MODELS)}")
    text = (resources.files("hdhils.sim.data") / f"signals_{model}.csv").read_text(encoding="utf-8")
    return tuple(Signal(r["block"], r["direction"], int(r["number"]), r["name"], r["designation"], r["unit"],
                        r["remarks"]) for r in csv.DictReader(text.splitlines()))



def channel_units(model: str) -> dict[str, str]:
    """The unit of every output of ``model``'s table by its logged name (``key``)."""
    return {s.key: s.unit for s in signals(model) if s.direction == "output"}
