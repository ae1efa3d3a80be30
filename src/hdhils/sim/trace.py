"""What the closed-loop runs of both models share: the checked speed trace, the log and the
chunked advance (the kernel runs ``chunk_s`` at a time so that a progress display and, later, a
real-time loop can run between chunks)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdhils.errors import HdhilsError


@dataclass(frozen=True)
class Run:
    """Logged channels at ``time_s``; ``fuel_l`` and ``delta_ah`` over the run, and the time the
    storage device spent at a limit (its largest power, the capacitor's charging voltage)."""

    time_s: np.ndarray
    channels: dict[str, np.ndarray]
    fuel_l: float
    delta_ah: float
    storage_limited_s: float = 0.0
    ecu_events: tuple = ()  # an ECU outside the model: its commands' fail-release events (hdhils.fmi.ecu)


@dataclass(frozen=True)
class Trace:
    """A reference speed (and gradient) on an equal time step, and the run's step counts."""

    time_s: np.ndarray
    speed_kmh: np.ndarray
    grade_pct: np.ndarray
    step_s: float
    steps_per_log: int
    n_steps: int

    def new_log(self, n_channels: int) -> np.ndarray:
        return np.zeros((self.n_steps // self.steps_per_log + 1, n_channels))


def checked_trace(dt: float, ref_time_s, ref_speed_kmh, grade_pct, log_rate_hz: float) -> Trace:
    steps_per_log = int(round(1.0 / (log_rate_hz * dt)))
    if steps_per_log < 1 or abs(steps_per_log * dt * log_rate_hz - 1.0) > 1e-9:
        raise HdhilsError(f"log rate {log_rate_hz:g} Hz is not a whole number of {dt:g} s steps")
    ref_t, ref_v, step_s, grade = reference_trace(ref_time_s, ref_speed_kmh, grade_pct)
    n_total = int(round((ref_t[-1] - ref_t[0]) / dt))
    n_total -= n_total % steps_per_log
    return Trace(ref_t, ref_v, grade, step_s, steps_per_log, n_total)


def reference_trace(ref_time_s, ref_speed_kmh, grade_pct):
    """(time, speed, step, gradient) of a reference speed trace, checked: equal time steps, a finite
    gradient on the same time base (zero if None)."""
    ref_t = np.ascontiguousarray(ref_time_s, dtype=float)
    ref_v = np.ascontiguousarray(ref_speed_kmh, dtype=float)
    steps = np.diff(ref_t)
    if ref_t.size < 2 or np.any(np.abs(steps - steps[0]) > 1e-9 * max(1.0, steps[0])) or steps[0] <= 0:
        raise HdhilsError("the reference speed must be sampled at equal time steps (load it with hdhils.cycles)")
    grade = np.zeros(ref_t.size) if grade_pct is None else np.ascontiguousarray(grade_pct, dtype=float)
    if grade.shape != ref_t.shape or not np.all(np.isfinite(grade)):
        raise HdhilsError("the gradient must be finite and sampled with the reference speed")
    return ref_t, ref_v, float(steps[0]), grade


# the closed loops' chunk: each call into a compiled loop unpacks its records (~70 us for the parallel
# model's), 2 % of JE05's run time in 10 s chunks; a progress display needs no finer steps
CHUNK_S = 60.0


def run_chunks(trace: Trace, dt: float, chunk_s: float, advance, check_status, progress=None) -> int:
    """Call ``advance(t0, n_steps, log_pos) -> (log_pos, status, steps_done)`` chunk by chunk over
    the trace; ``check_status(status, time_s)`` raises on a failed step. Returns the log rows."""
    pos, done = 1, 0
    spl = trace.steps_per_log
    chunk = max(spl, int(round(chunk_s / dt)) // spl * spl)
    while done < trace.n_steps:
        n = min(chunk, trace.n_steps - done)
        pos, status, did = advance(trace.time_s[0] + done * dt, n, pos)
        check_status(status, trace.time_s[0] + (done + did) * dt)
        done += n
        if progress is not None:
            progress(done / trace.n_steps)
    return pos


def log_time_s(trace: Trace, dt: float, rows: int) -> np.ndarray:
    return trace.time_s[0] + np.arange(rows) * trace.steps_per_log * dt


def external_log_every(frame_s: float, log_rate_hz: float) -> int:
    """A run with an ECU outside the compiled loop logs every frame (its state goes to the ECU from
    the log's row) and keeps every ``n``-th row: the frames in a log interval, a whole number."""
    from hdhils.errors import HdhilsError

    every = int(round(1.0 / (frame_s * log_rate_hz)))
    if every < 1 or abs(every * frame_s * log_rate_hz - 1.0) > 1e-9:
        raise HdhilsError(f"log rate {log_rate_hz:g} Hz is not a whole number of {frame_s * 1000:g} ms frames")
    return every


def external_commands(external_ecu, frame_row, t0: float, row, values: dict, ports, io) -> None:
    """One frame of an external ECU: ``frame_row(t0, row)`` if given, then its commands for the
    frame into ``io`` by ``ports``."""
    if frame_row is not None:
        frame_row(t0, row)
    commands = external_ecu(t0, values)
    io[:] = [float(commands[port]) for port in ports]


def external_state(channels, row, twist_rate_rad_s: float, full_drive_n: float, full_brake_n: float) -> dict:
    """What an ECU outside the compiled loop reads, by port: the logged ``row`` by ``channels``, the
    driver model's demand (``driver_force_N``) as pedal positions (:mod:`hdhils.control.pedals`), and
    the drive shaft's twist rate (rad/s) that the reference ECUs' active damping reads."""
    values = dict(zip(channels, row.tolist()))
    values.update(pedal_positions(values["driver_force_N"], full_drive_n, full_brake_n))
    values["twist_rate_rad_s"] = float(twist_rate_rad_s)
    return values


def pedal_positions(force_n: float, full_drive_n: float, full_brake_n: float) -> dict:
    """The driver model's demand at the tyres as the accelerator's and the brake's positions [%]
    (:mod:`hdhils.control.pedals`: 100 % is the full scale's force)."""
    return {"accelerator_pct": min(max(force_n / full_drive_n * 100.0, 0.0), 100.0),
            "brake_pct": min(max(-force_n / full_brake_n * 100.0, 0.0), 100.0)}


def kept_log(trace: Trace, dt: float, log, rows: int, every: int, channels) -> tuple[np.ndarray, dict]:
    """The run's time and channels from the first ``rows`` of ``log``, every ``every``-th kept (an
    external ECU's run is logged every frame and kept at the rate asked for, :func:`external_log_every`)."""
    keep = slice(0, rows, every)
    return log_time_s(trace, dt, rows)[keep], {name: log[keep, j] for j, name in enumerate(channels)}
