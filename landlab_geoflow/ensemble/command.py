"""``geoflow ensemble``: the command-line side of :func:`~landlab_geoflow.ensemble.run_ensemble`.

Usage::

    geoflow ensemble ENSEMBLE.toml [--out DIR] [--workers N] [--scheduler ADDRESS]
                     [--overwrite] [--refine K] [--progress {auto,on,off}]

Exit codes as ``geoflow run``: 0 when the ensemble finished (some members may have
failed: they are listed), 2 for a bad ensemble file or folder (one line, nothing
written), 3 when every member failed, 130 on Ctrl-C (finished runs are kept; the same
command goes on).
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["add_parser", "command"]


def add_parser(sub, common):
    """The ``ensemble`` sub-command of the ``geoflow`` parser."""
    p = sub.add_parser("ensemble", parents=[common],
                       help="run an ensemble: probability maps and calibration")  # fmt: skip
    p.add_argument("ensemble", type=Path, help="TOML ensemble file (docs/ensembles.md)")
    p.add_argument("--out", type=Path, help="ensemble folder (default: ensembles/NAME)")
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes of the local cluster (default: the cores)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a running dask scheduler (e.g. tcp://host:8786) instead of a local one",
    )
    p.add_argument("--overwrite", action="store_true", help="start afresh in an existing folder")
    p.add_argument(
        "--refine",
        type=int,
        metavar="K",
        help="calibration rounds around the best run (default: refine.rounds)",
    )
    p.add_argument(
        "--progress",
        choices=("auto", "on", "off"),
        default="auto",
        help="progress bar on stderr (auto: only on a terminal)",
    )
    return p


def command(args, input_error) -> int:
    """Run ``geoflow ensemble``; ``input_error``: the CLI's exception for bad input."""
    from . import load_ensemble, run_ensemble

    if args.workers is not None and args.workers < 1:
        raise input_error(f"--workers: expected an integer >= 1, got {args.workers}")
    if args.workers is not None and args.scheduler is not None:
        raise input_error("--workers: the cluster at --scheduler has its own workers")
    if args.refine is not None and args.refine < 0:
        raise input_error(f"--refine: expected an integer >= 0, got {args.refine}")
    spec = load_ensemble(args.ensemble)
    if args.refine and spec.observed is None:
        raise input_error("--refine: calibration needs an [observed] event in the ensemble file")
    out = args.out if args.out is not None else Path("ensembles") / spec.name
    progress = {"auto": None, "on": True, "off": False}[args.progress]
    try:
        res = run_ensemble(spec, out, workers=args.workers, scheduler=args.scheduler,
                           overwrite=args.overwrite, progress=progress,
                           refine=args.refine)  # fmt: skip
    except FileExistsError as e:
        raise input_error(f"--out: {e}") from None
    except KeyboardInterrupt:
        print(f"geoflow: interrupted; finished runs are kept in {out}: run the same command "
              "to go on", file=sys.stderr)  # fmt: skip
        return 130
    rec = res.record
    print(
        f"ensemble     {spec.name}: {rec['members']} runs, {rec['finished']} finished, "
        f"{rec['failed']} failed, {res.workers} workers, {res.wall_s:.1f} s"
    )
    for r in res.rows:
        if r["status"] != "finished":
            print(f"  failed     round {r['round']} member {r['index']} ({r['key']}): {r['error']}")
    print(f"maps         {res.out / 'probability'} ({rec['runs_in_maps']} runs)")
    if res.best is not None:
        shown = ", ".join(f"{p.key} = {res.best[p.key]:.4g}" for p in spec.parameters)
        print(
            f"best         IoU {res.best['iou']:.3f} (TPR {res.best['tpr']:.3f}, FPR "
            f"{res.best['fpr']:.4f}): {shown}; ROC AUC of the map {res.roc_auc:.3f}"
        )
    print(f"table        {res.out / 'ensemble.csv'}")
    return 0 if rec["finished"] else 3
