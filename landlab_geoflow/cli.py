"""The ``geoflow`` command line: run, validate and list configured debris-flow runs.

Usage::

    geoflow run CONFIG.toml [--out DIR] [--overwrite] [--set KEY=VALUE ...]
    geoflow run --case popocatepetl [--out DIR]
    geoflow validate CONFIG.toml | --case NAME
    geoflow cases
    geoflow ensemble ENSEMBLE.toml [--out DIR] [--workers N] [--scheduler ADDRESS]

``--debug`` (anywhere) shows tracebacks. Exit codes: 0 success, 1 internal
error, 2 bad input (config, input files, run folder), 130 interrupted. Bad
input gives one line ``geoflow: error: FILE: KEY: why`` on stderr and nothing
is written. Reference: ``docs/cli.md``.

Examples
--------
>>> main(["cases"])  # doctest: +ELLIPSIS
colima ...
popocatepetl ...
0
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tomllib
from pathlib import Path

from .ensemble.command import add_parser as ensemble_parser
from .ensemble.command import command as ensemble_command

__all__ = [
    "main",
    "build_parser",
    "EXIT_OK",
    "EXIT_INTERNAL",
    "EXIT_INPUT",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
]

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class InputError(Exception):
    """A user-facing input problem (exit code 2)."""


def _parse_set(items) -> dict:
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise InputError(f"--set {item!r}: expected SECTION.KEY=VALUE")
        try:
            out[key] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = value.strip()
    return out


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``geoflow``."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks"
    )
    p = argparse.ArgumentParser(
        prog="geoflow",
        description="Two-phase SPH-FD debris-flow and lahar runs from TOML configs.",
        parents=[common],
    )
    sub = p.add_subparsers(dest="command", required=True,
                           metavar="{run,validate,cases,ensemble}")  # fmt: skip

    def source(sp):
        sp.add_argument("config", nargs="?", type=Path, help="TOML run configuration")
        sp.add_argument("--case", help="a built-in case instead of CONFIG (see: geoflow cases)")
        sp.add_argument(
            "--set",
            action="append",
            metavar="SECTION.KEY=VALUE",
            help="override a config value (TOML syntax, e.g. numerics.particle_spacing=5)",
        )

    run = sub.add_parser("run", parents=[common], help="run a config or a built-in case")
    source(run)
    run.add_argument("--out", type=Path, help="run folder (default: runs/NAME)")
    run.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="go on from the last checkpoint in run folder DIR ([run] checkpoint_interval)",
    )
    run.add_argument("--overwrite", action="store_true", help="replace an existing run folder")
    run.add_argument(
        "--progress",
        choices=("auto", "on", "off"),
        default="auto",
        help="progress bar on stderr (auto: only on a terminal)",
    )
    run.add_argument(
        "--threads",
        type=int,
        metavar="N",
        help="numba threads for this run (default: all cores; 1 for ensembles of processes)",
    )
    val = sub.add_parser("validate", parents=[common], help="check a config without running")
    source(val)
    sub.add_parser("cases", parents=[common], help="list the built-in cases")
    ensemble_parser(sub, common)
    return p


def _load(args):
    from .cases.registry import case_config_path
    from .config import load_config

    overrides = _parse_set(args.set)
    if args.case is not None and args.config is not None:
        raise InputError("give either CONFIG or --case, not both")
    if args.case is not None:
        try:
            path = case_config_path(args.case)
        except KeyError as e:
            raise InputError(f"--case: {e.args[0]}") from None
        return load_config(path, builtin=True, overrides=overrides)
    if args.config is None:
        raise InputError("give a CONFIG.toml or --case NAME")
    return load_config(args.config, overrides=overrides)


def _describe(cfg, inputs, components) -> str:
    g, geo = inputs.grid, inputs.georef
    crs = "no CRS" if geo.crs is None else (f"EPSG:{geo.crs.to_epsg()}" if geo.crs.to_epsg()
                                            else "custom CRS")  # fmt: skip
    area = g.dx * g.dy
    hs = g.at_node["debris_flow__release_solid_thickness"]
    hw = g.at_node["debris_flow__release_water_thickness"]
    dp = cfg.get("numerics.particle_spacing") or g.dx
    n_rel = int(inputs.release_mask.sum())
    parts = max(1, round(n_rel * area / dp**2))
    comps = ", ".join(["SPHTwoPhaseFlow", *components])
    win = inputs.notes.get("dem_window")
    where = f" (a window of the {win['dem_rows']}x{win['dem_cols']} DEM)" if win else ""
    return (
        f"{cfg.path}: OK: {cfg.name}: DEM {g.shape[0]}x{g.shape[1]}{where} at {g.dx:g} m ({crs}); "
        f"release {n_rel} nodes, {hs.sum() * area:.4g} m3 solid + {hw.sum() * area:.4g} m3 "
        f"water (~{parts} particles per phase at {dp:g} m); components: {comps}"
    )


def _cmd_cases(args) -> int:
    from .cases.registry import builtin_cases, case_description

    for name in builtin_cases():
        print(f"{name:14s} {case_description(name)}")
    return EXIT_OK


def _cmd_validate(args) -> int:
    from .model_setup import check_run

    cfg = _load(args)
    inputs, components = check_run(cfg)
    names = [type(c).__name__ for k, c in components.items() if k != "flow"]
    print(_describe(cfg, inputs, names))
    return EXIT_OK


def _cmd_run(args, argv) -> int:
    from .model_setup import prepare_inputs, resume_run, run_config
    from .run_folder import check_out_dir, prepare_checkpoint_folder
    from .threads import check_threads

    try:
        threads = check_threads(args.threads)
    except ValueError as e:
        raise InputError(f"--threads: {e}") from None
    progress = {"auto": None, "on": True, "off": False}[args.progress]
    cmd = ["geoflow", *argv]
    if args.resume is not None:
        given = [f for f, v in (("CONFIG", args.config), ("--case", args.case),
                                ("--set", args.set), ("--out", args.out)) if v]  # fmt: skip
        if given or args.overwrite:
            raise InputError(f"--resume: goes on with the checkpointed run's own config and "
                             f"folder; drop {', '.join(given) or '--overwrite'}")  # fmt: skip
        # the folder is the checkpointed run's own: its record is replaced, whatever it says
        return _finish_run(lambda: resume_run(args.resume, progress, threads), args.resume, cmd,
                           overwrite=True, checkpoints=True)  # fmt: skip
    cfg = _load(args)
    out = args.out if args.out is not None else Path("runs") / cfg.name
    try:
        check_out_dir(out, args.overwrite)
    except FileExistsError as e:
        raise InputError(f"--out: {e}") from None
    inputs = prepare_inputs(cfg)
    checkpoints = None
    if cfg["run"]["checkpoint_interval"] is not None:
        checkpoints = prepare_checkpoint_folder(out, cfg.name)
    return _finish_run(
        lambda: run_config(
            cfg, inputs, progress=progress, threads=threads, checkpoint_dir=checkpoints
        ),  # fmt: skip
        out,
        cmd,
        overwrite=args.overwrite,
        checkpoints=checkpoints is not None,
    )


def _finish_run(go, out, cmd, overwrite=False, checkpoints=False) -> int:
    """Run ``go()`` and write its run folder (or the failed run's record: exit 3);
    ``checkpoints``: the run checkpoints into ``out``."""
    from .checkpoint import CHECKPOINT, CheckpointError, running_record
    from .failures import FlowFailure
    from .run_folder import summary_text, write_failed_run_folder, write_run_folder

    try:
        result = go()
    except CheckpointError as e:
        raise InputError(f"--resume: {e}") from None
    except KeyboardInterrupt:
        if running_record(out) is None:
            raise
        if not (Path(out) / CHECKPOINT).is_file():  # before the first checkpoint: nothing
            shutil.rmtree(out, ignore_errors=True)
            raise
        print(f"geoflow: interrupted; go on with: geoflow run --resume {out}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except FlowFailure as e:  # a blow-up: the record of the failed run, exit 3
        ctx = getattr(e, "context", None)
        try:
            folder = write_failed_run_folder(out, e, ctx.cfg, ctx.inputs.georef,
                                             ctx.inputs.files, command=cmd,
                                             overwrite=overwrite,
                                             keep_checkpoint=checkpoints)  # fmt: skip
            where = f"record in {folder / 'run.json'}"
        except Exception as w:  # noqa: BLE001 - the failure itself must still be told
            where = f"no record written ({type(w).__name__}: {' '.join(str(w).split())})"
        print(f"geoflow: run failed: {e}; {where}", file=sys.stderr)
        return EXIT_FAILED
    inputs = result.components["inputs"]
    cfg = result.components["config"]
    try:
        folder = write_run_folder(out, result, cfg, inputs.georef, command=cmd,
                                  overwrite=overwrite)  # fmt: skip
    except FileExistsError as e:
        raise InputError(f"--out: {e}") from None
    print(summary_text(result.summary, folder))
    return EXIT_OK


def main(argv=None) -> int:
    """Entry point of the ``geoflow`` console script; returns the exit code."""
    from .config import ConfigError

    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)  # exits 2 on usage errors, as argparse does
    debug = getattr(args, "debug", False)
    try:
        if args.command == "cases":
            return _cmd_cases(args)
        if args.command == "validate":
            return _cmd_validate(args)
        if args.command == "ensemble":
            return ensemble_command(args, InputError)
        return _cmd_run(args, argv)
    except (ConfigError, InputError) as e:
        if debug:
            raise
        msg = " ".join(str(e).split())
        print(f"geoflow: error: {msg}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        if debug:
            raise
        print("geoflow: interrupted; no run folder written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:  # noqa: BLE001 - last line of defence of the CLI
        if debug:
            raise
        msg = " ".join(f"{type(e).__name__}: {e}".split())
        print(f"geoflow: internal error: {msg} (rerun with --debug for the traceback)",
              file=sys.stderr)  # fmt: skip
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
