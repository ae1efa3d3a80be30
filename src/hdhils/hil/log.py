"""The HILS run's log as ASAM MDF4 (asammdf), written in pieces: every ``piece_s`` of the run the
log so far is saved to a temporary file beside the output and renamed over it, by a writer process
of its own (a save of a long run takes longer than a frame and must not hold up the loop). A
killed run leaves the file of its last piece, complete and readable; a killed save leaves the
previous one.

Channel groups, all on the model's time (the HILS's clock, s from the run's start):

* ``signals``: every Table 2 / 3 signal at the log rate, with the tables' units;
* ``commands``: each ECU command at the log rate, as received (``rx_<port>``, the newest frame's
  value after the interface's level tuning, before fail release) and as applied
  (``applied_<port>``);
* ``timing`` (frame rate): ``frame_compute_us``, and in real time ``frame_jitter_us`` and
  ``frame_overrun``;
* ``CAN_DataFrame``: the CAN frames both ways in ASAM's bus-logging structure (``Dir`` 0 received,
  1 sent), readable by asammdf's bus logging and python-can's MF4Reader;
* ``events``: the fail-release events as text (``port (signal): cause``).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hdhils.errors import HdhilsError

def frame_dtype(data_bytes: int = 8) -> np.dtype:
    """ASAM's bus-logging structure of a CAN frame, its data ``data_bytes`` wide (8; 64 for an
    interface with CAN FD messages of more)."""
    return np.dtype([("CAN_DataFrame.BusChannel", "<u1"), ("CAN_DataFrame.ID", "<u4"), ("CAN_DataFrame.IDE", "<u1"),
                     ("CAN_DataFrame.DLC", "<u1"), ("CAN_DataFrame.DataLength", "<u1"),
                     ("CAN_DataFrame.DataBytes", f"({data_bytes},)u1"), ("CAN_DataFrame.Dir", "<u1")])


# CAN FD's data length codes 9-15 (12 ... 64 bytes); 0-8 are the length itself
FD_LENGTHS = (12, 16, 20, 24, 32, 48, 64)
EVENT_BYTES = 120
SEND_S = 1.0  # the buffer goes to the writer this often (model time)
GROUPS = ("signals", "commands", "timing")


def frames_array(direction, frame_id, data, extended=0, data_bytes: int = 8) -> np.ndarray:
    """Frames (direction 0 rx / 1 tx, id, data bytes, 29-bit identifier) as the bus-logging
    structure, each frame's data up to ``data_bytes``."""
    out = np.zeros(len(data), dtype=frame_dtype(data_bytes))
    out["CAN_DataFrame.ID"] = frame_id
    out["CAN_DataFrame.IDE"] = extended
    out["CAN_DataFrame.Dir"] = direction
    lengths = [min(len(d), data_bytes) for d in data]
    out["CAN_DataFrame.DataLength"] = lengths
    out["CAN_DataFrame.DLC"] = [n if n <= 8 else 9 + FD_LENGTHS.index(n) if n in FD_LENGTHS else 15 for n in lengths]
    padded = b"".join(bytes(d)[:data_bytes].ljust(data_bytes, b"\0") for d in data)
    out["CAN_DataFrame.DataBytes"] = np.frombuffer(padded, dtype=np.uint8).reshape(-1, data_bytes)
    return out


class Accumulated:
    """The log so far: per group a time list and channel lists; the frames and events."""

    def __init__(self, data_bytes: int = 8):
        self.data_bytes = data_bytes
        self.groups = {g: {"time_s": [], "columns": {}} for g in GROUPS}
        self.frames_t, self.frames = [], []
        self.events: list[tuple[float, str]] = []

    def add(self, piece: dict) -> None:
        for g in GROUPS:
            if g in piece:
                t, columns = piece[g]
                self.groups[g]["time_s"].append(np.asarray(t, dtype=float))
                for name, v in columns.items():
                    self.groups[g]["columns"].setdefault(name, []).append(np.asarray(v))
        if "frames" in piece:
            t, direction, frame_id, data, extended = piece["frames"]
            self.frames_t.append(np.asarray(t, dtype=float))
            self.frames.append(frames_array(direction, frame_id, data, extended, self.data_bytes))
        self.events += piece.get("events", [])

    def replace_signals(self, time_s, columns) -> None:
        self.groups["signals"] = {"time_s": [np.asarray(time_s, dtype=float)],
                                  "columns": {k: [np.asarray(v)] for k, v in columns.items()}}

    def mdf(self, units: dict, comment: str):
        from asammdf import MDF, Signal
        from asammdf.blocks.v4_blocks import SourceInformation
        from asammdf.blocks.v4_constants import BUS_TYPE_CAN, SOURCE_BUS

        mdf = MDF(version="4.10")
        mdf.header.comment = comment
        for g in GROUPS:
            group = self.groups[g]
            if not group["time_s"]:
                continue
            t = np.concatenate(group["time_s"])
            mdf.append([Signal(np.concatenate(v), t, name=name, unit=units.get(name, ""))
                        for name, v in group["columns"].items()], acq_name=g, comment=g)
        t = np.concatenate(self.frames_t) if self.frames_t else np.zeros(0)
        frames = np.concatenate(self.frames) if self.frames else np.zeros(0, dtype=frame_dtype(self.data_bytes))
        bus = SourceInformation(source_type=SOURCE_BUS, bus_type=BUS_TYPE_CAN)
        mdf.append(Signal(frames, t, name="CAN_DataFrame", source=bus), comment="CAN frames")
        text = np.array([e[1].encode()[:EVENT_BYTES] for e in self.events], dtype=f"S{EVENT_BYTES}")
        mdf.append(Signal(text, np.array([e[0] for e in self.events], dtype=float), name="event", encoding="utf-8"),
                   acq_name="events", comment="events")
        return mdf


def save(acc: Accumulated, path: Path, units: dict, comment: str) -> None:
    """The log so far to ``path``, through a temporary file beside it renamed over it."""
    tmp = path.with_name(f".{path.stem}.piece.mf4")
    mdf = acc.mdf(units, comment)
    try:
        mdf.save(tmp, overwrite=True)
    finally:
        mdf.close()
    os.replace(tmp, path)


def _writer(stream, path: str) -> None:
    """The writer process (``python -m hdhils.hil.log PATH``, pieces pickled on its stdin): a piece
    at a time until "close" or the end of its input (the run was killed: the pieces that came are
    saved)."""
    import pickle

    units, comment, data_bytes = pickle.load(stream)
    acc, dirty = Accumulated(data_bytes), False
    while True:
        try:
            kind, payload = pickle.load(stream)
        except (EOFError, pickle.UnpicklingError):
            if dirty:
                save(acc, Path(path), units, comment)
            return
        if kind in ("data", "piece"):
            acc.add(payload)
            dirty = True
        if kind == "piece":
            save(acc, Path(path), units, comment)
            dirty = False
        elif kind == "close":
            signals, prov = payload
            if signals is not None:
                acc.replace_signals(*signals)
            if prov is None:
                save(acc, Path(path), units, comment)
            else:  # the record sealed by the data as saved and read back, then saved with it
                from hdhils import provenance

                save(acc, Path(path), units, provenance.compact(prov))
                digest = provenance.record_digest(Path(path))
                save(acc, Path(path), units, provenance.compact(provenance.sealed(prov, digest)))
            return


def log_beside_tables(path) -> dict[str, tuple[str, int]] | None:
    """What of a HIL log (an MDF4 file of this module's layout) is no column of a table: its
    fail-release events and its CAN frames, each as CSV text (``kind -> (text, rows)``: ``events``,
    ``frames``); None for a file that is no HIL log."""
    import csv
    import io

    from hdhils.records import open_mdf

    mdf = open_mdf(path)
    try:
        if "event" not in mdf.channels_db:
            return None
        events = mdf.get("event")
        event_rows = [(f"{t:.6f}", bytes(e).rstrip(b"\0").decode("utf-8", "replace"))
                      for t, e in zip(events.timestamps, events.samples)]
        frame_rows = []
        if "CAN_DataFrame" in mdf.channels_db:
            frames = mdf.get("CAN_DataFrame")
            s = frames.samples
            for t, d, i, x, n, b in zip(frames.timestamps, s["CAN_DataFrame.Dir"], s["CAN_DataFrame.ID"],
                                        s["CAN_DataFrame.IDE"], s["CAN_DataFrame.DataLength"],
                                        s["CAN_DataFrame.DataBytes"]):
                frame_rows.append((f"{t:.6f}", "tx" if d else "rx", f"0x{int(i):X}", int(x), int(n),
                                   bytes(b[:n]).hex().upper()))
    finally:
        mdf.close()

    def table(header, rows) -> tuple[str, int]:
        text = io.StringIO()
        csv.writer(text, lineterminator="\n").writerows([header, *rows])
        return text.getvalue(), len(rows)

    return {"events": table(("time_s", "event"), event_rows),
            "frames": table(("time_s", "direction", "id", "extended", "dlc", "data"), frame_rows)}


class PieceLog:
    """``add_*`` buffer the run's data; every second of model time the buffer goes to the writer
    process (a small message: no frame waits for it), every ``piece_s`` the writer saves the whole
    log so far. ``close(time_s, columns, prov)`` saves the final log with the run's complete signals
    in place of the pieces' and its provenance record (:mod:`hdhils.provenance`, sealed by the data
    saved) in the header, and waits for it. ``comment``, the pieces' header, says the run is not
    over."""

    def __init__(self, path, units: dict, comment: str, piece_s: float = 30.0, data_bytes: int = 8):
        import subprocess
        import sys

        self.path, self.piece_s = Path(path), float(piece_s)
        # a process, not a thread: a save holds the interpreter for longer than a frame
        self.process = subprocess.Popen([sys.executable, "-m", "hdhils.hil.log", str(self.path)], stdin=subprocess.PIPE)
        self._send((units, comment, data_bytes))
        self._clear()
        self.next_send_s = self.next_piece_s = None

    def _send(self, obj) -> None:
        import pickle

        pickle.dump(obj, self.process.stdin, protocol=pickle.HIGHEST_PROTOCOL)
        self.process.stdin.flush()

    def _clear(self):
        self.buf = {g: ([], {}) for g in GROUPS}
        self.frames = ([], [], [], [], [])  # time, direction, id, data, 29-bit
        self.events: list[tuple[float, str]] = []

    def add(self, group: str, time_s: float, values: dict) -> None:
        t, columns = self.buf[group]
        t.append(time_s)
        for name, v in values.items():
            columns.setdefault(name, []).append(v)

    def add_frames(self, time_s: float, direction: int, frames) -> None:
        """Frames (:class:`hdhils.hil.interface.Frame`) sent (1) or received (0) at ``time_s``."""
        t, dirs, ids, data, extended = self.frames
        for frame in frames:
            t.append(time_s)
            dirs.append(direction)
            ids.append(frame[0])
            data.append(frame[1])
            extended.append(frame[2] if len(frame) > 2 else False)

    def add_event(self, time_s: float, text: str) -> None:
        self.events.append((time_s, text))

    def tick(self, time_s: float) -> None:
        """Between frames: the buffer to the writer every second, and a piece when its time has come."""
        if self.next_send_s is None:
            self.next_send_s, self.next_piece_s = time_s + SEND_S, time_s + self.piece_s
        elif time_s >= self.next_send_s - 1e-9:
            piece = time_s >= self.next_piece_s - 1e-9
            self.flush("piece" if piece else "data")
            self.next_send_s += SEND_S
            if piece:
                self.next_piece_s += self.piece_s

    def flush(self, kind: str = "data") -> None:
        piece = {g: (np.array(t), {k: np.array(v) for k, v in cols.items()})
                 for g, (t, cols) in self.buf.items() if t}
        piece["frames"] = self.frames
        piece["events"] = self.events
        self._send((kind, piece))
        self._clear()

    def close(self, time_s=None, columns=None, prov: dict | None = None) -> None:
        self.flush()
        self._send(("close", (None if columns is None else (time_s, columns), prov)))
        self.process.stdin.close()
        if self.process.wait() != 0:
            raise HdhilsError(f"{self.path}: the log's writer failed (exit {self.process.returncode})")

    def abandon(self) -> None:
        """A run that failed: the writer ends without saving, the partial file goes."""
        self.process.kill()
        self.process.wait()
        for p in (self.path, self.path.with_name(f".{self.path.stem}.piece.mf4")):
            p.unlink(missing_ok=True)


if __name__ == "__main__":
    import signal
    import sys

    # Ctrl-C reaches the whole process group: the HILS's process decides (it abandons the log, whose
    # pipe then ends this one), the writer says nothing of its own
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _writer(sys.stdin.buffer, sys.argv[1])
