"""The hardware in the loop (Kokujikan No. 281, Ch.1 §1, §3, §4, §9): the actual ECU on a CAN bus.

In this version: the interface conversion model of §9 (:mod:`hdhils.hil.interface`: DBC signals
bound to the Table 2 / 3 ports, level tuning, fail release) and its defaults for both models
(:mod:`hdhils.hil.defaults`); the parallel model stepped frame by frame against an ECU outside the
compiled loop (``simulate(..., external_ecu=...)``); the reference ECU as such an ECU
(:mod:`hdhils.hil.emulator`); and a lock-step run against it over python-can's virtual bus
(:mod:`hdhils.hil.lockstep`). Not yet: the wall-clock loop, the emulator as a process of its own,
the series model, MDF4 logging in pieces and the ``hdhils hil`` command.
"""
