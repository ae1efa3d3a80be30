"""The hardware in the loop (Kokujikan No. 281, Ch.1 §1, §3, §4, §9): the actual ECU on a CAN bus.

This version has the interface conversion model of §9 (:mod:`hdhils.hil.interface`: DBC signals
bound to the Table 2 / 3 ports, level tuning, fail release) and its defaults for both models
(:mod:`hdhils.hil.defaults`); the real-time loop that steps the model against the bus is not in
it yet.
"""
