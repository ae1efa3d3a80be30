"""Speed patterns (package data, sources in ``data/SOURCES.md``) and their loading and checks."""
from hdhils.cycles.cycle import Cycle, load_cycle, urban_mode

__all__ = ["Cycle", "load_cycle", "urban_mode"]
