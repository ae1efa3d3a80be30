"""A vehicle family at scale (``hdhils batch``): one procedure over a table of variants, each a
task on a Dask cluster (dask.distributed): a LocalCluster of processes on this machine's cores
(127.0.0.1 only), or a running cluster at ``tcp://HOST:PORT`` whose workers have this hdhils
version, or (``scheduler="none"``) one after another in this process.

    from hdhils.batch import run
    table = run("variants.csv", base="parallel", procedure="fuel-economy")   # a pyarrow Table

:mod:`hdhils.batch.variants` reads and validates the variants (all before any work),
:mod:`hdhils.batch.work` runs one on a worker, :mod:`hdhils.batch.table` writes the results as
they finish. A variant that fails while running gets its error in its row; the others finish.
"""
from __future__ import annotations

import time

from hdhils.batch.variants import Variant, read_variants
from hdhils.batch.work import PROCEDURES, run_variant
from hdhils.errors import HdhilsError

__all__ = ["run", "run_records", "read_variants", "Variant", "PROCEDURES"]


def run(variants, *, base=None, procedure: str = "fuel-economy", options: dict | None = None, client=None,
        scheduler: str = "local", workers: int | None = None, out=None, resume: bool = False):
    """The results table (pyarrow) of ``variants`` (a file, read over ``base``, or
    :class:`Variant` objects); see :func:`run_records` for the rest."""
    import pyarrow as pa

    from hdhils.batch.table import row

    if not isinstance(variants, (list, tuple)):
        variants = read_variants(variants, base or "parallel", procedure, (options or {}).get("transmission"))
    records = run_records(variants, procedure=procedure, options=options, client=client, scheduler=scheduler,
                          workers=workers, out=out, resume=resume)
    return pa.Table.from_pylist([row(r) for r in records])


def run_records(variants: list[Variant], *, procedure: str, options: dict | None = None, client=None,
                scheduler: str = "local", workers: int | None = None, out=None, resume: bool = False,
                command: str = "", progress=None) -> list[dict]:
    """Each variant's record (:func:`hdhils.batch.work.run_variant`), in the variants' order.

    ``client``: a ``dask.distributed.Client`` of the user's; else ``scheduler`` "local" (a
    LocalCluster of ``workers`` processes, the machine's cores by default, closed after), a
    ``tcp://`` address, or "none" (this process, one after another). ``out``: the results table,
    written with each variant's record as each finishes (:mod:`hdhils.batch.table`); ``resume``:
    the records in ``out``'s folder of the same inputs are taken, not made again.
    ``progress(done, total, failed)`` after each."""
    from hdhils.batch import table

    if procedure not in PROCEDURES:
        raise HdhilsError(f"procedure: expected one of {', '.join(PROCEDURES)}, found {procedure!r}")
    options = dict(options or {})
    check_options(procedure, options)
    hashes = {v.input_sha256(procedure, options): v for v in variants}
    done = table.finished(out, set(hashes)) if resume and out is not None else {}
    records = {h: r for h, r in done.items()}
    todo = [v for h, v in hashes.items() if h not in done]

    def finish(record: dict) -> None:
        records[record["input_sha256"]] = record
        if out is not None:
            _write(out, record, [records[h] for h in hashes if h in records])
        if progress is not None:
            progress(len(records), len(hashes), sum(r["error"] is not None for r in records.values()))

    if progress is not None:
        progress(len(records), len(hashes), 0)
    if todo and client is None and scheduler == "none":
        for variant in todo:
            finish(run_variant(variant, procedure, options, command))
    elif todo:
        with _client(client, scheduler, workers, todo) as dask_client:
            from distributed import as_completed

            futures = [dask_client.submit(run_variant, v, procedure, options, command, pure=False, key=f"variant-{k}")
                       for k, v in enumerate(todo)]
            for future in as_completed(futures):
                finish(future.result())
    return [records[h] for h in hashes]


def check_options(procedure: str, options: dict) -> None:
    """The files the procedure's options name, read before any work (not once per variant)."""
    from hdhils.cycles import load_cycle

    for key in ("cycle", "intercity"):
        if options.get(key) is not None:
            load_cycle(options[key])
    if options.get("category") is not None:
        from hdhils.procedures.categories import category_spec

        category_spec(options["category"])


def _write(out, record: dict, records: list[dict]) -> None:
    """A finished variant's record beside the results, and the table of the records so far."""
    from hdhils.batch import table
    from hdhils.fileio import write_files_atomically

    path, text = table.record_file(out, record)
    path.parent.mkdir(exist_ok=True)
    write_files_atomically({path: text})
    write_files_atomically({out: table.table_bytes(out, [table.row(r) for r in records])})


class _client:
    """The Dask client of a batch: the user's, a LocalCluster's (made here, closed after) or a
    running cluster's (its workers' hdhils version checked)."""

    def __init__(self, client, scheduler: str, workers: int | None, todo: list[Variant]):
        self.given, self.scheduler, self.workers, self.todo = client, scheduler, workers, todo
        self.cluster = self.client = None

    def __enter__(self):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise HdhilsError("hdhils batch needs dask.distributed: python -m pip install 'hdhils[batch]' (or give "
                              "--scheduler none)") from None
        if self.given is not None:
            return self.given
        if self.scheduler == "local":
            import logging
            import os

            warm_kernels(self.todo)
            self.cluster = LocalCluster(n_workers=self.workers or os.cpu_count() or 1, threads_per_worker=1,
                                        processes=True, host="127.0.0.1", dashboard_address=None,
                                        silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
        elif self.scheduler.startswith("tcp://"):
            try:
                self.client = Client(self.scheduler, timeout="10s")
            except (OSError, TimeoutError) as e:
                raise HdhilsError(f"--scheduler {self.scheduler}: no Dask scheduler answered ({e})") from None
            try:
                _check_versions(self.client, self.scheduler)
            except HdhilsError:
                self.client.close()  # __exit__ is not called when __enter__ fails
                raise
        else:
            raise HdhilsError(f"--scheduler: expected local, none or tcp://HOST:PORT, found {self.scheduler!r}")
        return self.client

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def warm_kernels(variants: list[Variant]) -> None:
    """The compiled kernel of each model among ``variants`` loaded (or compiled into the cache)
    here, before a LocalCluster's workers start: each then loads it from the cache."""
    import numpy as np

    from hdhils.sim import simulator

    for model in sorted({v.ps.model for v in variants}):
        ps = next(v.ps for v in variants if v.ps.model == model)
        simulator(model)(ps, np.array([0.0, 1.0]), np.zeros(2))


def _hdhils_version() -> str:
    import hdhils

    return hdhils.__version__


def _check_versions(client, scheduler: str) -> None:
    """Every worker of a running cluster runs this hdhils version (a variant's figures are its)."""
    from hdhils import __version__

    versions = client.run(_hdhils_version)
    if not versions:
        raise HdhilsError(f"--scheduler {scheduler}: the cluster has no workers")
    other = {w: v for w, v in versions.items() if v != __version__}
    if other:
        worker, version = sorted(other.items())[0]
        raise HdhilsError(f"--scheduler {scheduler}: worker {worker} runs hdhils {version}, this is {__version__} "
                          f"({len(other)} of {len(versions)} workers differ); install the same version on every worker")


def progress_text(done: int, total: int, failed: int, started: float, resumed: int = 0) -> str:
    """``[######..........] 12/40 variants, 1 failed, 8 min left`` (the time left from the pace of
    the variants made since ``started``, those ``resumed`` not counted)."""
    from hdhils.progress import duration_text

    elapsed, made = time.monotonic() - started, done - resumed
    left = f", {duration_text(elapsed / made * (total - done))} left" if 0 < made and done < total and elapsed > 1.0 \
        else ""
    bar = "#" * round(16 * done / total) if total else ""
    return f"[{bar:.<16}] {done}/{total} variants" + (f", {failed} failed" if failed else "") + left
