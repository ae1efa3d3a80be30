"""The whole Chapter 5 verification on the example vehicle test, as a user starts it.

    python benchmarks/verify.py [--repeat N]

``wall_s``: ``hdhils verify --one-heap examples/verification/one_heap.csv --full
examples/verification/full.csv --max-lag-s 0.5 --json OUT`` in a new process, the compile cache
warm (a first untimed run warms it): both records read and checked, both HILS runs made by hdhils
(the one heap driven by the record's pedals, gear and clutch; the entire JE05 by the driver model
on JE05's speed), the lag searched, every item and ratio computed. The best of ``--repeat`` runs,
as JSON. Target of the Chapter 5 issue on two cores: <= 10 s warm.

Measured here (2 cores, 2026-12-16, the machine's speed varying by ~40 %): 3.5-5.8 s.
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "verification"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "v.json"
        command = [sys.executable, "-m", "hdhils", "verify", "--one-heap", str(EXAMPLE / "one_heap.csv"), "--full",
                   str(EXAMPLE / "full.csv"), "--max-lag-s", "0.5", "--json", str(out)]
        walls = []
        for k in range(args.repeat + 1):
            t0 = time.perf_counter()
            done = subprocess.run(command, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if done.returncode not in (0, 3):
                sys.exit(f"hdhils verify failed ({done.returncode}):\n{done.stderr}")
            print(f"{wall:7.2f} s{' (warming the cache, not counted)' if k == 0 else ''}", file=sys.stderr)
            walls.append(wall)
        doc = json.loads(out.read_text())
    print(json.dumps({"wall_s": round(min(walls[1:]), 3), "criteria_met": doc["criteria_met"],
                      "one_heap_lag_s": doc["one_heap"]["lag_s"]}, indent=1))


if __name__ == "__main__":
    main()
