"""The real-time HILS loop's timing against the reference ECU emulator in a second process (the HIL
issue's figures): frame-start jitter, the work per frame, overruns; and where the work goes.

    python benchmarks/hil_timing.py [--duration 60] [--frame-ms 10] [--interface default|default-j1939]

Runs ``hdhils hil parallel --cycle je05 --duration D --with-emulator`` (real time, the emulator a
process of its own on the loopback bus, the log in 30 s pieces by the writer process) and prints
its summary's timing as JSON (the ECU's latency, each answer's arrival after its frame's send,
among it), with the machine's load average; ``--interface default-j1939`` the same messages on
J1939's 29-bit identifiers. Then profiles the HILS side of 2000
lock-step frames in this process, the emulator in a thread (cProfile: its figures are inflated by
the profiler, their shares less so), and prints the microseconds per frame of each part of the
work: the interface's encode, the bus, the decode and fail release, the log, the compiled model's
frame.

Target (the issue), on an idle two-core machine: 0 overruns, jitter p99 <= 1 ms at 10 ms frames.
Measured here (2 cores, shared, 2026-12-16), 60 s: see docs/hil.md.
"""
import argparse
import cProfile
import json
import os
import pstats
import subprocess
import sys
import tempfile
from pathlib import Path

from cold_start import python_additions_ms  # this folder's: the machine's speed of the moment

PARTS = {  # the HILS side's work: functions (file name ending, function name) cProfile reports
    "interface encode (cantools)": [("interface.py", "encode")],
    "bus send (python-can)": [("bus.py", "send")],
    "decode and fail release": [("interface.py", "receive"), ("interface.py", "commands")],
    "log buffers": [("log.py", "add"), ("log.py", "add_frames"), ("log.py", "tick"), ("loop.py", "_log")],
    "the model's frame (compiled loop, 20 steps of 0.5 ms)": [("parallel_sils.py", "run_closed_loop")],
    "the model's state by port": [("parallel_sils.py", "frame_values")],
    "the log row's signals": [("loop.py", "add")],
    "waiting for the lock-step answer (none in real time)": [("loop.py", "_await_answer")],
}


def machine_baseline(seconds: float, frame_ms: float) -> dict:
    """What the machine gives any loop: the frame-start jitter of the same sleep-and-spin with no
    work (``hdhils.hil.loop._sleep_until``), and the time of a fixed piece of Python (a million
    additions), to read the HILS figures against (this machine's speed varies by ~40 %)."""
    import time

    import numpy as np

    from hdhils.hil.loop import _sleep_until

    python_ms = python_additions_ms()
    frame_s, late = frame_ms / 1000.0, []
    t0 = time.perf_counter() + frame_s
    for k in range(int(seconds / frame_s)):
        target = t0 + k * frame_s
        _sleep_until(target)
        late.append((time.perf_counter() - target) * 1e6)
    late = np.asarray(late)
    return {"python_1m_additions_ms": python_ms, "idle_loop_frames": late.size,
            "idle_loop_jitter_p99_us": round(float(np.percentile(late, 99)), 1),
            "idle_loop_jitter_max_us": round(float(late.max()), 1),
            "idle_loop_frames_late_over_1ms": int((late > 1000).sum())}


def real_time_run(duration_s: float, frame_ms: float, interface: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        summary = Path(tmp) / "s.json"
        r = subprocess.run([sys.executable, "-m", "hdhils", "hil", "parallel", "--cycle", "je05", "--duration",
                            f"{duration_s:g}", "--frame-ms", f"{frame_ms:g}", "--with-emulator", "-o",
                            str(Path(tmp) / "run.mf4"), "--json", str(summary), "--interface", interface],
                           capture_output=True, text=True)
        if r.returncode not in (0, 3):
            sys.exit(r.stderr)
        doc = json.loads(summary.read_text())
    keys = ("frames", "overruns", "jitter_p50_us", "jitter_p99_us", "jitter_max_us", "compute_p50_us",
            "compute_p99_us", "compute_max_us", "io_p99_us", "model_p99_us", "latency_p50_us", "latency_p99_us",
            "latency_max_us", "answers_behind_max", "valid")
    return {k: doc[k] for k in keys} | {"events": len(doc["events"]), "load_average": os.getloadavg()}


def profile(frames: int, frame_ms: float, interface_name: str) -> dict:
    """The HILS side's work per frame in lock-step against the emulator in a thread of this process
    (cProfile sees the main thread only: the emulator's work is not counted)."""
    import threading

    import can

    from hdhils.cycles import load_cycle
    from hdhils.hil.emulator import EmulatorNode, reference_ecu
    from hdhils.hil.interface import interface_for
    from hdhils.hil.log import PieceLog
    from hdhils.hil.loop import run_hil
    from hdhils.params import load
    from hdhils.sim.signals import channel_units

    ps, je05, interface = load("parallel"), load_cycle("je05"), interface_for("parallel", interface_name)
    keep = (je05.time_s >= 100.0) & (je05.time_s <= 100.0 + frames * frame_ms / 1000.0)  # a stretch with driving
    t, v = je05.time_s[keep], je05.speed_kmh[keep]
    frame_s = frame_ms / 1000.0
    with can.Bus(interface="virtual", channel="profile") as hils_bus, \
            can.Bus(interface="virtual", channel="profile") as ecu_bus, tempfile.TemporaryDirectory() as tmp:
        reference_ecu(ps, frame_s).step({b.port: 0.0 for b in interface.to_ecu})  # loads its compiled functions
        node = EmulatorNode(interface, reference_ecu(ps, frame_s), ecu_bus)
        ecu = threading.Thread(target=node.serve, args=(2.0,), daemon=True)
        ecu.start()
        log = PieceLog(Path(tmp) / "p.mf4", channel_units("parallel"), "profile")
        run_hil(ps, t[:3], v[:3], bus=hils_bus, interface=interface, frame_s=frame_s, realtime=False)  # warm
        profiler = cProfile.Profile()
        profiler.enable()
        result = run_hil(ps, t, v, bus=hils_bus, interface=interface, frame_s=frame_s, realtime=False, log=log)
        profiler.disable()
        log.close()
    stats = pstats.Stats(profiler).stats
    out = {}
    for part, functions in PARTS.items():
        total = sum(cumulative for (file, _, name), (_, _, _, cumulative, _) in stats.items()
                    if any(file.endswith(f) and name == fn for f, fn in functions))
        out[part] = round(total / result.frames * 1e6, 1)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--frame-ms", type=float, default=10.0)
    parser.add_argument("--interface", default="default", help="default, default-j1939 or an interface TOML")
    args = parser.parse_args()
    print(json.dumps({"interface": args.interface, "machine": machine_baseline(10.0, args.frame_ms),
                      "real_time": real_time_run(args.duration, args.frame_ms, args.interface),
                      "work_per_frame_us_profiled": profile(2000, args.frame_ms, args.interface)}, indent=1))


if __name__ == "__main__":
    main()
