"""The hardware in the loop (Kokujikan No. 281, Ch.1 §1, §3, §4, §9): the actual ECU on a CAN bus.

:mod:`hdhils.hil.interface`: the interface conversion model of §9 (DBC signals bound to the Table 2 /
3 ports, level tuning, fail release); :mod:`hdhils.hil.defaults`: its defaults for both models;
:mod:`hdhils.hil.bus`: any python-can bus by configuration, and the loopback bus of the emulator;
:mod:`hdhils.hil.loop`: the HILS loop in real time or lock-step, with its timing;
:mod:`hdhils.hil.log`: the MDF4 log written in pieces; :mod:`hdhils.hil.emulator`: the reference
ECU model as an ECU on a bus; :mod:`hdhils.hil.lockstep`: a lock-step run against it in one process.
"""
