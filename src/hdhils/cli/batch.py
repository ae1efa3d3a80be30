"""``hdhils batch``: one procedure over a family's variants on a Dask cluster (:mod:`hdhils.batch`).
Exit 0 when every variant ran and passed, 3 when a verdict failed, 1 when a variant erred (its
error in its row, the others finished) or on a user error (nothing run)."""
from __future__ import annotations

import json
import time
from pathlib import Path

from hdhils.cli.common import PERCENT, COUNT, OPERATION_CHECK_OPTION
from hdhils.errors import HdhilsError
from hdhils.fileio import check_outputs, write_files_atomically


PROGRESS_S = 5.0  # off a terminal, the batch's status line this often at most (a variant takes seconds)


def cmd_batch(args) -> int:
    from hdhils import batch, provenance
    from hdhils.batch import table
    from hdhils.progress import Progress

    out = Path(args.output)
    table.check_table_output(out)
    check_outputs([out, args.json], folders=[table.records_folder(out)], reports=[args.report])
    if args.scheduler != "local" and args.workers is not None:
        raise HdhilsError("--workers: the number of a LocalCluster's workers; goes with --scheduler local")
    if args.resume and not table.records_folder(out).is_dir():
        raise HdhilsError(f"--resume: {table.records_folder(out)} holds no finished variants of {out}")
    options = {k: v for k, v in (("transmission", args.transmission), ("category", args.category),
                                 ("intercity", args.intercity), ("operation_check", args.operation_check),
                                 ("verification", args.verification), ("cycle", args.cycle), ("soc", args.soc))
               if v is not None}
    for option, value, procedures in (("--category", args.category, ("fuel-economy",)),
                                      ("--intercity", args.intercity, ("fuel-economy",)),
                                      ("--cycle", args.cycle, ("simulate",)), ("--soc", args.soc, ("simulate",))):
        if value is not None and args.procedure not in procedures:
            raise HdhilsError(f"{option}: goes with --procedure {' or '.join(procedures)}")
    variants = batch.read_variants(args.variants, args.base, args.procedure, args.transmission)
    shown, started, resumed = Progress(heartbeat_s=PROGRESS_S), time.monotonic(), []

    def progress(done, total, failed):
        if not resumed:  # the first call: the variants taken from --resume
            resumed.append(done)
        shown.update(f"batch: {total} variants of {args.procedure} ({args.scheduler})", "batch",
                     batch.progress_text(done, total, failed, started, resumed[0]))

    try:
        records = batch.run_records(variants, procedure=args.procedure, options=options, scheduler=args.scheduler,
                                    workers=args.workers, out=out, resume=args.resume, command=args.command_line,
                                    progress=progress)
    finally:
        shown.clear()
    erred = [r for r in records if r["error"] is not None]
    failed = [r for r in records if r["error"] is None and r["pass"] is False]
    rows = [table.row(r) for r in records]
    prov = provenance.record("batch", command=args.command_line, model=None, ecu=None, inputs=[Path(args.variants)],
                             valid=not erred and not failed, reasons=[f"variant {r['variant']}: {r['error']}"
                                                                      for r in erred]
                             + [f"variant {r['variant']}: not PASS" for r in failed], procedure=args.procedure)
    files = {}
    if args.json:
        doc = {"procedure": args.procedure, "variants": len(records), "erred": len(erred), "not_pass": len(failed),
               "results": str(out), "records": str(table.records_folder(out)), "rows": rows}
        files[Path(args.json)] = json.dumps(provenance.with_json(doc, prov), indent=1, default=str) + "\n"
    if args.report:
        from hdhils.report.batch import batch_report
        from hdhils.report.html import render

        built = batch_report(rows, args.procedure, Path(args.variants), args.base)
        built.manifest["provenance"] = prov
        built.outputs = [str(out)]
        files.update({Path(args.report) / name: text for name, text in render(built).items()})
    write_files_atomically(files, [args.report])
    verdicts = "" if args.procedure == "simulate" else \
        f"{sum(r['pass'] is True for r in records)} PASS, {len(failed)} not PASS, "
    print(f"{len(records)} variants of {args.procedure}: {verdicts}{len(erred)} erred; wrote {out} and "
          f"{table.records_folder(out)}/")
    for r in erred:
        print(f"  {r['variant']}: error: {r['error']}")
    return 1 if erred else 3 if failed else 0


def add_commands(sub) -> None:
    from hdhils.batch.work import PROCEDURES

    p = sub.add_parser("batch", help="one procedure over a family's variants (a table of parameter settings), on "
                                     "this machine's cores or a Dask cluster; exit 1 if a variant erred, 3 if a "
                                     "verdict failed")
    p.add_argument("variants", help="CSV or TOML of the variants: a column per parameter (nf, driveline.nf, "
                                    "gear_rate[3]), and variant, category, vehicle, fragment (docs/batch.md)")
    p.add_argument("--base", default="parallel", help="the set the variants change: 'parallel', 'series' or a "
                                                      "parameter file (default parallel)")
    p.add_argument("--procedure", choices=PROCEDURES, default="fuel-economy",
                   help="what is run on each variant (default fuel-economy)")
    p.add_argument("--category", help="fuel-economy: the category of variants without a 'category' column")
    p.add_argument("--transmission", choices=["MT", "AT", "AMT"], help="fuel-economy, emission-cycle: as the "
                                                                       "command's (default AMT, parallel)")
    p.add_argument("--intercity", help="fuel-economy: the intercity mode CSV (default: the stand-in)")
    p.add_argument(*OPERATION_CHECK_OPTION[0], **OPERATION_CHECK_OPTION[1])
    p.add_argument("--verification", metavar="VERIFY.json", help="fuel-economy, emission-cycle: the HILS's "
                                                                  "verification (Ch.5) the verdicts rest on")
    p.add_argument("--cycle", help="simulate: the trace (je05, whvc, hd-udds, urban or a CSV; default je05)")
    p.add_argument("--soc", type=PERCENT, help="simulate: the initial SOC [%%] (default: the set's)")
    p.add_argument("--scheduler", default="local", metavar="local|none|tcp://HOST:PORT",
                   help="local: a Dask LocalCluster on this machine's cores (127.0.0.1; the default); tcp://HOST:PORT: "
                        "a running cluster whose workers have this hdhils version; none: one after another here")
    p.add_argument("--workers", type=COUNT, help="--scheduler local: its workers (default: the machine's cores)")
    p.add_argument("-o", "--output", required=True, metavar="RESULTS.parquet",
                   help="the results, a row per variant (.parquet, or .csv); each variant's record in "
                        "RESULTS.variants/ beside it, both written as variants finish")
    p.add_argument("--json", metavar="OUT.json", help="the batch's summary and rows as JSON, with its provenance")
    p.add_argument("--report", metavar="DIR", help="an HTML page of the variants' verdicts and figures, each "
                                                   "headline figure plotted against each swept setting")
    p.add_argument("--resume", action="store_true", help="take the finished variants of the same inputs from "
                                                         "RESULTS.variants/ and run the others")
    p.set_defaults(func=cmd_batch)
