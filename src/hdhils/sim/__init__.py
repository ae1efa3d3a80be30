"""Simulation: the signal interface of the HEV models (Ch.1 §9) and, later, the kernel."""
