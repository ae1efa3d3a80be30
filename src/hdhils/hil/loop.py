"""The HILS loop (Ch.1 §1, §3-4, §9): the driver model and the HEV model for approval against an ECU
on a CAN bus, frame by frame, through the interface conversion model.

Every frame (10 ms by default) the model's state at the frame's start goes to the ECU as the
interface's frames; the newest commands from the ECU, after fail release, drive the model over the
frame, which steps at its 0.5 ms inside one call into the compiled loop.

* **Real time** (``realtime=True``): frame k starts at the wall clock's ``t0 + k x frame``. At its
  start the state of that instant is sent (computed during the frame before, released on time),
  and the commands received until then are applied: an ECU's answer to a frame acts from the next
  frame on, as on a rig whose ECU answers within the frame. Per frame the start's lateness
  (jitter), the work (the bus and interface, ``frame_io_us``; the model's frame,
  ``frame_model_us``) and overruns (the work ending after the next frame's start) are measured;
  more overruns than the limit make the run invalid. Between frames the loop sleeps, waking
  0.3 ms early and spinning to the start (the sleep of a shared machine overshoots by ~0.15 ms).
  A received frame is logged, and its commands aged (their timeouts), from its arrival: the bus's
  timestamp on the run's clock (python-can's are seconds since the epoch; an interface whose clock
  is another, by more than a second, is taken at the frame's start instead), so that the log shows
  the ECU's latency frame by frame.
  The ECU's answers are counted against the frames sent: the answer to frame j is the j-th complete
  set of the ECU's messages after the run's start (an ECU that answers every frame, as the
  emulator does), its latency the wall time from frame j's send to the set's arrival (the bus's
  timestamp of its last frame). An ECU
  behind by more frames than ``max_latency_s`` allows (one frame by default: every answer in
  before the next frame's start) is released like a missing one (a "late answer" event) until
  it catches up.
* **Lock-step** (``realtime=False``): no wall clock; after sending, the loop waits for the ECU's
  answer (every ECU message, up to ``answer_timeout_s`` of wall time) and applies it over the same
  frame. Deterministic with an ECU in this process (``node``: its ``service()`` answers at once);
  with an ECU elsewhere, as fast as it answers. An ECU that missed an answer is not waited for again
  until it answers (its messages' timeouts, on the model's clock, do the fail release).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from hdhils.errors import HdhilsError
from hdhils.hil.bus import send
from hdhils.hil.interface import LATE, CommandState, Frame, Interface

SPIN_S = 0.0003  # wake this early and spin to the frame's start
NO_ANSWER = "no answer from the ECU"  # the start of the error for an ECU silent from the run's start


@dataclass
class Timing:
    """Per frame: the start's lateness, the work on the bus and interface, the model's frame; the
    frames whose work ended after the next one's start."""
    realtime: bool
    max_jitter_us: float = 1000.0
    jitter_us: list = field(default_factory=list)
    io_us: list = field(default_factory=list)
    model_us: list = field(default_factory=list)
    latency_us: list = field(default_factory=list)  # per answer set: its frame's send to its arrival
    overruns: int = 0
    late_starts: int = 0  # frames whose start was later than max_jitter_us
    behind_max: int = 0  # the most frames the ECU's answers lagged at a frame's start

    def summary(self, overrun_limit: int) -> dict:
        compute = np.add(self.io_us[:len(self.model_us)], self.model_us)
        pct = (lambda v, q: round(float(np.percentile(v, q)), 1) if len(v) else None)  # noqa: E731
        out = {"frames": len(self.io_us), "overruns": self.overruns, "overrun_limit": overrun_limit,
               "jitter_p50_us": None, "jitter_p99_us": None, "jitter_max_us": None,
               "compute_p50_us": pct(compute, 50), "compute_p99_us": pct(compute, 99),
               "compute_max_us": round(float(compute.max()), 1) if compute.size else None,
               "io_p99_us": pct(self.io_us, 99), "model_p99_us": pct(self.model_us, 99),
               "max_jitter_us": self.max_jitter_us if self.realtime else None,
               "late_starts": self.late_starts if self.realtime else None,
               "latency_p50_us": pct(self.latency_us, 50), "latency_p99_us": pct(self.latency_us, 99),
               "latency_max_us": round(float(max(self.latency_us)), 1) if self.latency_us else None,
               "answers_behind_max": self.behind_max if self.realtime else None}
        if self.realtime and self.jitter_us:
            j = np.asarray(self.jitter_us)
            out.update(jitter_p50_us=pct(j, 50), jitter_p99_us=pct(j, 99), jitter_max_us=round(float(j.max()), 1))
        return out


class HilsSide:
    """The HILS's side of the bus, called by the model at every frame's start
    (``simulate(..., external_ecu=side)``) with the time and the state by port; gives the commands."""

    def __init__(self, interface: Interface, bus, state: CommandState, *, frame_s: float, realtime: bool,
                 node=None, log=None, log_every: int = 10, answer_timeout_s: float = 1.0,
                 wait_for_ecu_s: float | None = None, max_jitter_s: float = 0.001, max_latency_s: float | None = None):
        self.interface, self.bus, self.state, self.node, self.log = interface, bus, state, node, log
        self.frame_s, self.realtime, self.log_every = frame_s, realtime, log_every
        self.answer_timeout_s, self.wait_for_ecu_s = answer_timeout_s, wait_for_ecu_s
        self.timing = Timing(realtime, max_jitter_s * 1e6)
        # answers may lag the frames by this many frames beyond the one in which they act
        self.allowed_behind = max(0, round((frame_s if max_latency_s is None else max_latency_s) / frame_s) - 1)
        self.sent_wall: list[float] = []  # per frame: its send (perf_counter)
        self.answered, self.answer_seen = 0, set()
        self.frames = 0
        self.expected = set(interface.messages("from_ecu"))
        self.answering = True
        self.logged_events = 0
        self.wall0 = self.start = self.returned = 0.0
        self.epoch_minus_perf = time.time() - time.perf_counter()  # the bus's timestamps onto perf_counter
        self.target = 0.0  # when (perf_counter) the frame being served is due, in real time

    def __call__(self, t: float, values: dict) -> dict:
        entered = time.perf_counter()
        k = self.frames
        if k == 0:
            if self.wait_for_ecu_s is not None:
                self._wait_for_ecu(t, values)
            self._drain(t)  # answers to the wait's frames are not the run's
            self.answered, self.answer_seen = 0, set()
            self.wall0 = time.perf_counter()
        else:
            self._previous_frame(t, entered)
        if self.log is not None:
            self.log.tick(t)  # in the frame's slack, before its start
        if self.realtime:
            target = self.target = self.wall0 + k * self.frame_s
            _sleep_until(target)
            self.start = time.perf_counter()
            jitter_us = max(0.0, self.start - target) * 1e6
            self.timing.jitter_us.append(jitter_us)
            self.timing.late_starts += jitter_us > self.timing.max_jitter_us
        else:
            self.start = entered
        frames = self.interface.encode(values)
        send(self.bus, frames)
        self.sent_wall.append(time.perf_counter())
        if self.log is not None:
            self.log.add_frames(t, 1, frames)
        if self.node is not None:
            self.node.service()
        elif not self.realtime:
            self._await_answer(t)
        self._drain(t)
        if self.realtime:  # the earlier frames' answers not in by this frame's start
            behind = len(self.sent_wall) - 1 - self.answered
            self.timing.behind_max = max(self.timing.behind_max, behind)
            self.state.fault = LATE if behind > self.allowed_behind else None
        commands = self.state.commands(t)
        if self.log is not None:
            self._log(t, commands)
        with_firing(commands)
        self.frames += 1
        self.returned = time.perf_counter()
        self.timing.io_us.append((self.returned - self.start) * 1e6)
        return commands

    def _previous_frame(self, t: float, entered: float) -> None:
        """The timing of the frame before, complete at this one's start."""
        timing = self.timing
        timing.model_us.append((entered - self.returned) * 1e6)
        overrun = self.realtime and entered > self.wall0 + self.frames * self.frame_s
        timing.overruns += overrun
        if self.log is not None:
            record = {"frame_io_us": timing.io_us[-1], "frame_model_us": timing.model_us[-1]}
            if self.realtime:
                record.update(frame_jitter_us=timing.jitter_us[-1], frame_overrun=float(overrun))
            self.log.add("timing", t - self.frame_s, record)

    def arrived_wall(self, msg) -> float:
        """When (perf_counter) a received frame arrived: its bus timestamp (see the module), or now."""
        now = time.perf_counter()
        stamped = msg.timestamp - self.epoch_minus_perf if msg.timestamp else now
        return stamped if abs(stamped - now) < 1.0 else now

    def arrival(self, msg, t: float) -> float:
        """A received frame's time on the run's clock: in real time its arrival's offset from the
        time the current frame (at ``t``) was due, in lock-step ``t``."""
        return t + self.arrived_wall(msg) - self.target if self.realtime else t

    def _receive(self, msg, t: float) -> str | None:
        arrived = self.arrival(msg, t)
        self.state.receive(msg.arbitration_id, msg.data, arrived, msg.is_extended_id)
        if self.log is not None:
            self.log.add_frames(arrived, 0, [Frame(msg.arbitration_id, bytes(msg.data), msg.is_extended_id,
                                                   msg.is_fd)])
        name = self.interface.message_name(msg.arbitration_id, msg.is_extended_id)
        if name in self.expected:
            self._count_answer(name, self.arrived_wall(msg))
            return name
        return None

    def _count_answer(self, name: str, arrived: float) -> None:
        """A complete set of the ECU's messages (its last arriving at ``arrived``, perf_counter)
        answers the oldest frame not yet answered."""
        self.answer_seen.add(name)
        if self.answer_seen != self.expected:
            return
        self.answer_seen = set()
        if self.answered < len(self.sent_wall):  # more sets than frames: an ECU sending on its own
            self.timing.latency_us.append((arrived - self.sent_wall[self.answered]) * 1e6)
            self.answered += 1

    def _drain(self, t: float) -> None:
        while (msg := self.bus.recv(timeout=0.0)) is not None:
            self._receive(msg, t)

    def _await_answer(self, t: float) -> None:
        """Lock-step with an ECU elsewhere: every ECU message once, or the wall timeout."""
        seen, deadline = set(), time.perf_counter() + (self.answer_timeout_s if self.answering else 0.0)
        while seen != self.expected:
            msg = self.bus.recv(timeout=max(0.0, deadline - time.perf_counter()))
            if msg is None:
                self.answering = False
                return
            if (name := self._receive(msg, t)) is not None:
                seen.add(name)
        self.answering = True

    def _wait_for_ecu(self, t: float, values: dict) -> None:
        """Before the first frame: the initial state every frame until every ECU message has come."""
        seen, deadline = set(), time.perf_counter() + self.wait_for_ecu_s
        while seen != self.expected:
            if time.perf_counter() > deadline:
                missing = ", ".join(sorted(self.expected - seen))
                raise HdhilsError(f"{NO_ANSWER} within {self.wait_for_ecu_s:g} s (--wait-for-ecu): "
                                  f"its messages {missing} did not come on {self.bus.channel_info}")
            send(self.bus, self.interface.encode(values))
            until = time.perf_counter() + self.frame_s
            while (msg := self.bus.recv(timeout=max(0.0, until - time.perf_counter()))) is not None:
                if (name := self.interface.message_name(msg.arbitration_id, msg.is_extended_id)) in self.expected:
                    seen.add(name)
                    self.state.receive(msg.arbitration_id, msg.data, t, msg.is_extended_id)

    def _log(self, t: float, commands: dict) -> None:
        self.logged_events = log_commands(self.log, self.state, self.interface, t, commands, self.logged_events,
                                          self.frames % self.log_every == 0)


def log_commands(log, state: CommandState, interface: Interface, t: float, commands: dict, logged_events: int,
                 write: bool) -> int:
    """The fail-release events since ``logged_events`` to the log, and (``write``) the commands as
    received (``rx_``, model values) and as applied (``applied_``); returns the events logged."""
    for e in state.events[logged_events:]:
        log.add_event(e.time_s, f"{e.port} ({e.signal}): {e.cause}")
    if write:
        rx = {}
        for b in interface.from_ecu:
            got = state.received.get(b.message)
            rx[f"rx_{b.port}"] = b.model_value(got[1][b.signal]) if got is not None else float("nan")
        ages = {f"age_ms_{m}": (t - state.received[m][0]) * 1000.0 if m in state.received else float("nan")
                for m in interface.messages("from_ecu")}  # each message's newest frame, as the commands use it
        log.add("commands", t, {**rx, **ages, **{f"applied_{port}": v for port, v in commands.items()}})
    return len(state.events)


class InProcessSide:
    """An ECU in this process with its own fail release (``ecu(t, values) -> commands`` and
    ``ecu.state``, an ECU FMU: :class:`hdhils.fmi.ecu.FmuEcu`) as the ECU of a lock-step HILS run:
    its calls (``frame_io_us``) and the model's frames timed, its commands and events logged as
    :class:`HilsSide` logs them."""

    def __init__(self, ecu, interface: Interface, *, log=None, log_every: int = 10):
        self.ecu, self.state, self.interface, self.log, self.log_every = ecu, ecu.state, interface, log, log_every
        self.timing, self.frames, self.logged_events, self.returned = Timing(False), 0, 0, 0.0

    def __call__(self, t: float, values: dict) -> dict:
        entered = time.perf_counter()
        if self.frames:
            self.timing.model_us.append((entered - self.returned) * 1e6)
        if self.log is not None:
            self.log.tick(t)
        commands = self.ecu(t, values)
        if self.log is not None:
            self.logged_events = log_commands(self.log, self.state, self.interface, t, commands, self.logged_events,
                                              self.frames % self.log_every == 0)
        self.frames += 1
        self.returned = time.perf_counter()
        self.timing.io_us.append((self.returned - entered) * 1e6)
        return commands


def with_firing(commands: dict) -> dict:
    """The ECU's commands with the model's ``firing``: the ignition (key) on and no fuel cut."""
    commands["firing"] = float(commands.get("IG_In", commands.get("Keyon_In", 1.0)) > 0.5
                               and commands.get("Fuel_cut", 0.0) < 0.5)
    return commands


def _sleep_until(target: float) -> None:
    remaining = target - time.perf_counter() - SPIN_S
    if remaining > 0.0:
        time.sleep(remaining)
    while time.perf_counter() < target:
        pass


@dataclass
class HilResult:
    run: object
    state: CommandState  # the fail release: events
    timing: dict  # Timing.summary
    frames: int

    @property
    def criteria(self) -> list[dict]:
        """The run's validity criteria (docs/hil.md): no fail release (a late ECU included), no more
        overruns than the limit, no frame started later than the jitter limit (real time)."""
        t = self.timing
        rows = [{"criterion": "fail-release events (timeouts, limits, undecodable frames, late answers)",
                 "value": len(self.state.events), "limit": 0, "ok": self.state.valid},
                {"criterion": "overruns (a frame's work ending after the next frame's start)",
                 "value": t["overruns"], "limit": t["overrun_limit"], "ok": t["overruns"] <= t["overrun_limit"]}]
        if t["late_starts"] is not None:
            rows.append({"criterion": f"frames started later than {t['max_jitter_us'] / 1000:g} ms (jitter)",
                         "value": t["late_starts"], "limit": 0, "ok": t["late_starts"] == 0})
        return rows

    @property
    def valid(self) -> bool:
        return all(c["ok"] for c in self.criteria)

    @property
    def reasons(self) -> list[str]:
        return [f"{c['criterion']}: {c['value']} (limit {c['limit']})" for c in self.criteria if not c["ok"]]


def run_hil(ps, time_s, speed_kmh, *, bus, interface: Interface, frame_s: float = 0.01, realtime: bool = True,
            node=None, log=None, log_rate_hz: float = 10.0, overrun_limit: int = 0, answer_timeout_s: float = 1.0,
            wait_for_ecu_s: float | None = None, max_jitter_s: float = 0.001, max_latency_s: float | None = None,
            ecu=None, **options) -> HilResult:
    """The model over the speed trace (or ``driver_commands`` in ``options``, with its time base)
    against the ECU on ``bus``, or (``ecu``, ``bus`` None) an ECU in this process in lock-step
    (:class:`InProcessSide`); ``log`` a :class:`hdhils.hil.log.PieceLog` or None; ``options`` as
    for the model's ``simulate`` (``soc_pct``, ``ecu_constants``, ``driver_commands``, ...)."""
    from hdhils.sim import simulator
    from hdhils.sim.trace import external_log_every

    if ecu is not None:
        side = InProcessSide(ecu, interface, log=log, log_every=external_log_every(frame_s, log_rate_hz))
        state = side.state
    else:
        state = CommandState(interface, started_s=float(time_s[0]))
        side = HilsSide(interface, bus, state, frame_s=frame_s, realtime=realtime, node=node, log=log,
                        log_every=external_log_every(frame_s, log_rate_hz), answer_timeout_s=answer_timeout_s,
                        wait_for_ecu_s=wait_for_ecu_s, max_jitter_s=max_jitter_s, max_latency_s=max_latency_s)
    signals = log_signals(ps, log, side) if log is not None else None
    run = simulator(ps.model)(ps, time_s, speed_kmh, log_rate_hz=log_rate_hz, external_ecu=side, frame_s=frame_s,
                              frame_row=signals, **options)
    return HilResult(run, state, side.timing.summary(overrun_limit), side.frames)


def log_signals(ps, log, side):
    """The model's logged row at every frame's start, to the log at its rate (``frame_row`` of
    ``simulate``), with the outputs that follow from it."""
    if ps.model == "parallel":
        from hdhils.plant.parallel import derived_outputs
        from hdhils.sim.parallel_sils import CHANNELS
    else:
        from hdhils.sim.series_sils import CHANNELS

        derived_outputs = None  # the series model logs all its outputs

    def add(t: float, row) -> None:
        if side.frames % side.log_every == 0:
            columns = {name: np.array([row[j]]) for j, name in enumerate(CHANNELS)}
            if derived_outputs is not None:
                columns.update(derived_outputs(ps, columns))
            log.add("signals", t, {k: float(v[0]) for k, v in columns.items()})

    return add
