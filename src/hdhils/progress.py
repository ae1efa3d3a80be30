"""Progress of long work (over ~2 s) on stderr, so that standard output stays the result.

On a terminal one line is updated in place; anywhere else (a log file, CI, a pipe) each stage
says one line when it starts and updates say nothing, so a log shows where the time went without
thousands of lines.
"""
from __future__ import annotations

import sys
from contextlib import contextmanager


class Progress:
    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.terminal = self.stream.isatty()
        self.status: dict[str, str] = {}  # work that runs side by side: one entry each
        self.started: dict[str, float] = {}  # work by key: when it was first seen (its time left)
        self.stages: set[str] = set()

    def update(self, stage: str, key: str = "", text: str = "") -> None:
        """``stage`` (a line of its own the first time, off a terminal); on a terminal ``text`` of
        ``key`` shown with the others' in one line."""
        if not self.terminal:
            if stage not in self.stages:
                self.stages.add(stage)
                print(f"hdhils: {stage}", file=self.stream, flush=True)
            return
        self.status[key] = text or stage
        print("\r  " + ", ".join(self.status.values()) + "   ", end="", file=self.stream, flush=True)

    def time_left(self, key: str, fraction: float) -> str:
        """The time left of the work ``key`` at ``fraction`` done, from its pace since it was first
        seen here ("" until there is a pace to go by): a run on the HILS loop in real time is long."""
        import time

        now = time.monotonic()
        started = self.started.setdefault(key, now)
        if fraction <= 0.0 or now - started < 1.0:
            return ""
        left = (now - started) * (1.0 - fraction) / fraction
        return f", {left / 60.0:.0f} min left" if left >= 120.0 else f", {left:.0f} s left"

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
