"""Component test processing (Kokujikan No. 281, Chapter 2): engine, electric motor (and
generator) and battery measurements into the maps of the HEV models' parameter sets."""
from hdhils.components.battery import process_battery
from hdhils.components.common import Check, ComponentResult, RuleFailure
from hdhils.components.engine import process_engine
from hdhils.components.motor import process_motor

__all__ = ["Check", "ComponentResult", "RuleFailure", "process_battery", "process_engine", "process_motor"]
