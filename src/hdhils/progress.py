"""Progress of long work (over ~2 s) on stderr, so that standard output stays the result.

On a terminal one line is updated in place; anywhere else (a log file, CI, a pipe) each stage
says one line when it starts and updates say the status once a minute at most
(:data:`HEARTBEAT_S`), so a log shows where the time went, and what is left of a long run, without
thousands of lines.
"""
from __future__ import annotations

import math
import sys
import time
from contextlib import contextmanager

REDRAW_S = 0.2  # on a terminal, the line redrawn this often at most
HEARTBEAT_S = 60.0  # off a terminal, the status again after this long (a run on the HILS loop is half an hour)


class Progress:
    def __init__(self, stream=None, heartbeat_s: float | None = None):
        """``heartbeat_s``: off a terminal, the status at most this often (:data:`HEARTBEAT_S`)."""
        self.stream = stream or sys.stderr
        self.heartbeat_s = heartbeat_s
        self.terminal = self.stream.isatty()
        self.status: dict[str, str] = {}  # work that runs side by side: one entry each
        self.started: dict[str, float] = {}  # work by key: when it was first seen (its time left)
        self.stages: set[str] = set()
        self.last_line = time.monotonic()
        self.last_draw = -math.inf

    def update(self, stage: str, key: str = "", text: str = "") -> None:
        """``stage`` (a line of its own the first time, off a terminal, and then the keyed work's
        ``text`` once every :data:`HEARTBEAT_S` at most); on a terminal ``text`` of ``key`` shown
        with the others' in one line."""
        new_key = key not in self.status
        self.status[key] = text or stage
        if not self.terminal:
            now = time.monotonic()
            if stage not in self.stages:
                self.stages.add(stage)
                print(f"hdhils: {stage}", file=self.stream, flush=True)
            elif text and now - self.last_line >= (HEARTBEAT_S if self.heartbeat_s is None else self.heartbeat_s):
                shown = [v for k, v in self.status.items() if k] or list(self.status.values())
                print(f"hdhils: {', '.join(shown)}", file=self.stream, flush=True)
            else:
                return
            self.last_line = now
            return
        now = time.monotonic()
        if new_key or now - self.last_draw >= REDRAW_S:  # a run with an ECU outside the model reports every frame
            self.last_draw = now
            print("\r  " + ", ".join(self.status.values()) + "   ", end="", file=self.stream, flush=True)

    def whole_s(self, key: str, fraction: float) -> float | None:
        """The whole time of the work ``key`` at ``fraction`` done, from its pace since it was first
        seen here (None until there is a pace to go by)."""
        now = time.monotonic()
        started = self.started.setdefault(key, now)
        if fraction <= 0.0 or now - started < 1.0:
            return None
        return (now - started) / fraction

    def share(self, label: str, key: str, fraction: float) -> str:
        """``label``, the share done and the time left of the work ``key``: "city run 2  40 %, 12 min left"."""
        return f"{label} {fraction * 100:3.0f} %{self.time_left(key, fraction)}"

    def time_left(self, key: str, fraction: float) -> str:
        """The time left of the work ``key`` at ``fraction`` done (:meth:`whole_s`), as ", N min
        left" ("" until there is a pace to go by): a run on the HILS loop in real time is long."""
        whole = self.whole_s(key, fraction)
        return "" if whole is None else f", {duration_text(whole * (1.0 - fraction))} left"

    def clear(self) -> None:
        if self.terminal and self.status:
            print("\r" + " " * 79 + "\r", end="", file=self.stream, flush=True)
        self.status.clear()

    @contextmanager
    def stage(self, text: str):
        """A stage of one piece: its line while it runs."""
        self.update(text)
        try:
            yield
        finally:
            self.clear()


def duration_text(seconds: float) -> str:
    """``seconds`` as "N s", "N min" (from 2 min) or "H h MM min" (from 2 h)."""
    if seconds >= 7200.0:
        return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"
    return f"{seconds / 60.0:.0f} min" if seconds >= 120.0 else f"{seconds:.0f} s"
