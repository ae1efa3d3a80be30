"""A family's batch on Dask (``hdhils batch``, the batch issue's figures): 16 variants of the
embedded parallel set, four final ratios x four categories, of the fuel-economy procedure, run
one after another in this process (``--scheduler none``), on a LocalCluster of one worker (the
scheduler's overhead) and of ``--workers`` workers (2 by default).

    python benchmarks/batch.py [--workers 2] [--variants 16]

Prints JSON: each way's wall time and variants per minute, the speed-up of the cluster over the
serial run, and the scheduler's overhead per variant (the one-worker cluster's time less the
serial one's, per variant, against a variant's time). The kernel is compiled (or loaded) before the
clock starts. Target on two cores: speed-up >= 1.8, overhead <= 5 % of a variant's time.
"""
import argparse
import itertools
import json
import os
import tempfile
import time
from pathlib import Path

from cold_start import python_additions_ms  # this folder's: the machine's speed of the moment

from hdhils.batch import read_variants, run_records, warm_kernels


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--variants", type=int, default=16)
    args = parser.parse_args()
    ratios, categories = (4.0, 4.5, 4.9, 5.5), ("T4", "T5", "T6", "T7")
    rows = list(itertools.product(ratios, categories))[:args.variants]
    with tempfile.TemporaryDirectory() as tmp:
        family = Path(tmp) / "family.csv"
        family.write_text("variant,nf,category\n" + "".join(f"nf{r:g}-{c},{r:g},{c}\n" for r, c in rows))
        variants = read_variants(family, "parallel", "fuel-economy")
        warm_kernels(variants)
        out = {"machine": {"python_1m_additions_ms": python_additions_ms(), "cores": os.cpu_count()},
               "variants": len(variants)}
        figures = {}
        for name, settings in (("serial", dict(scheduler="none")), ("cluster_1_worker", dict(workers=1)),
                               (f"cluster_{args.workers}_workers", dict(workers=args.workers))):
            t0 = time.perf_counter()
            records = run_records(variants, procedure="fuel-economy", **settings)
            wall = time.perf_counter() - t0
            assert all(r["error"] is None for r in records), [r["error"] for r in records if r["error"]]
            figures[name] = [r["figures"]["combined_km_per_l"] for r in records]
            out[name] = {"wall_s": round(wall, 2), "variants_per_min": round(len(records) / wall * 60.0, 2)}
        serial, one = out["serial"]["wall_s"], out["cluster_1_worker"]["wall_s"]
        out["speed_up"] = round(serial / out[f"cluster_{args.workers}_workers"]["wall_s"], 2)
        out["overhead_per_variant_s"] = round((one - serial) / len(variants), 3)
        out["overhead_share_of_a_variant"] = round((one - serial) / serial, 3)
        out["figures_equal"] = len({tuple(v) for v in figures.values()}) == 1
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
