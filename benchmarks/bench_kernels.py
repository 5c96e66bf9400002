"""Benchmark of the numba kernels on the inputs of a real case, this tree against an older one.

A case (Popocatepetl at a given particle spacing, through its process components) runs
in this tree up to ``--end`` seconds; the first call of every kernel in its last simulated
second is recorded with its inputs. Each tree then times every kernel on those same
inputs (best of ``--repeat`` calls), in its own process, the trees taking turns for
``--rounds`` rounds in alternate order, so that the drift of a shared machine (20-40 %
from hour to hour here) falls on both alike. ``--compare REV`` adds a git worktree of
REV; a kernel whose signature differs there is reported, not timed. Outputs are
compared between the trees: ``same`` says whether every returned and in-place array is
bit-identical (dtype, shape and bytes).

Run (from the repository root, on an idle machine)::

    python benchmarks/bench_kernels.py --spacing 10 --end 30 --compare HEAD~2

Columns: kernel, the median over rounds of each tree's best time (ms), new/old, and
whether the outputs agree. The whole case's cost per particle-step is
``benchmarks/bench_cases.py``'s business; this one isolates the kernels.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pickle
import pkgutil
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def record(spacing: float, end: float, path: str) -> None:
    """Run the case in this process and pickle ``{kernel: (args, kwargs)}`` to ``path``."""
    from numba.core.registry import CPUDispatcher

    import landlab_geoflow
    from landlab_geoflow.cases.registry import case_config_path
    from landlab_geoflow.config import load_config
    from landlab_geoflow.model_setup import build_components, prepare_inputs

    calls, on = {}, [False]

    def spy(name, f):
        def wrapped(*a, **k):
            if on[0] and name not in calls:
                calls[name] = (_copied(a), _copied(k))
            return f(*a, **k)

        return wrapped

    # kernels are imported by name into the modules above them: wrap them there
    for info in pkgutil.walk_packages(landlab_geoflow.__path__, "landlab_geoflow."):
        if info.name.startswith(("landlab_geoflow.kernels", "landlab_geoflow.ensemble")):
            continue
        mod = importlib.import_module(info.name)
        for key, val in list(vars(mod).items()):
            if isinstance(val, CPUDispatcher):
                setattr(mod, key, spy(f"{val.__module__}:{key}", val))
    cfg = load_config(case_config_path("popocatepetl"), builtin=True,
                      overrides={"numerics.particle_spacing": f"{spacing} m"})  # fmt: skip
    comps = build_components(cfg, prepare_inputs(cfg).grid)
    flow = comps.pop("flow")
    procs = list(comps.values())
    while flow.elapsed_time < end:
        on[0] = flow.elapsed_time >= end - 1.0
        dt = flow.calc_time_step()
        for c in (flow, *procs):
            c.run_one_step(dt)
    with open(path, "wb") as fh:
        pickle.dump(calls, fh)


def _copied(v):
    """A copy of the arrays in ``v`` (nested in tuples, lists and dicts), in C or F
    order as given and read-only where given so (numba compiles per array type)."""
    import numpy as np

    if isinstance(v, np.ndarray):
        c = np.array(v, copy=True, order="K")
        c.flags.writeable = v.flags.writeable
        return c
    if isinstance(v, (tuple, list)):
        return type(v)(_copied(x) for x in v)
    if isinstance(v, dict):
        return {k: _copied(x) for k, x in v.items()}
    return v


def _arrays(v):
    """The arrays in ``v`` (nested as in :func:`_copied`), in order."""
    import numpy as np

    if isinstance(v, np.ndarray):
        return [v]
    if isinstance(v, (tuple, list)):
        return [a for x in v for a in _arrays(x)]
    if isinstance(v, dict):
        return [a for x in v.values() for a in _arrays(x)]
    return []


def time_kernels(path: str, repeat: int, out: str) -> None:
    """Time every recorded kernel of this tree; pickle ``{kernel: (ms, outputs)}``."""

    with open(path, "rb") as fh:
        calls = pickle.load(fh)
    res = {}
    for name, (args, kw) in calls.items():
        mod, fn = name.split(":")
        f = getattr(importlib.import_module(mod), fn.split(".")[-1], None)
        if f is None:
            res[name] = ("missing", None)
            continue

        try:  # kernels that work in place get fresh inputs every call
            a, k = _copied(args), _copied(kw)
            ret = f(*a, **k)
        except Exception as e:  # another signature in the other tree
            res[name] = (f"not run: {type(e).__name__}", None)
            continue
        best = float("inf")
        for _ in range(repeat):
            a, k = _copied(args), _copied(kw)
            t0 = time.perf_counter()
            f(*a, **k)
            best = min(best, time.perf_counter() - t0)
        res[name] = (1e3 * best, (ret, _arrays((a, k))))
    with open(out, "wb") as fh:
        pickle.dump(res, fh)


def _same(a, b) -> bool:
    """Bit-identical: arrays of one dtype and shape with the same bytes (so -0.0 differs
    from 0.0 and NaN payloads count), other values equal."""
    import numpy as np

    if isinstance(a, (tuple, list)):
        return (isinstance(b, (tuple, list)) and len(a) == len(b)
                and all(_same(x, y) for x, y in zip(a, b, strict=True)))  # fmt: skip
    if isinstance(a, np.ndarray):
        if not (isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape):
            return False
        return np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()
    return a == b or (a != a and b != b)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spacing", type=float, default=10.0, help="particle spacing (m)")
    ap.add_argument("--end", type=float, default=30.0, help="simulated time recorded at (s)")
    ap.add_argument("--compare", metavar="REV", help="also time a git worktree of REV")
    ap.add_argument("--rounds", type=int, default=3, help="turns of the trees")
    ap.add_argument("--repeat", type=int, default=30, help="calls per kernel and turn")
    ap.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        time_kernels(args.worker[0], int(args.worker[1]), args.worker[2])
        return
    if not (args.spacing > 0.0 and args.end > 1.0 and args.rounds >= 1 and args.repeat >= 1):
        raise SystemExit("--spacing > 0, --end > 1, --rounds >= 1 and --repeat >= 1 please")
    tmp = Path(tempfile.mkdtemp(prefix="bench_kernels_"))
    inputs = str(tmp / "inputs.pkl")
    print(f"machine: {os.cpu_count()} cores; started {time.strftime('%Y-%m-%d %H:%M')}; "
          f"Popocatepetl at {args.spacing:g} m, inputs of {args.end - 1:g}-{args.end:g} s",
          flush=True)  # fmt: skip
    trees = [("new", ROOT)]
    old = None
    times, outputs = {"new": {}, "old": {}}, {}
    try:
        record(args.spacing, args.end, inputs)
        if args.compare:
            old = tmp / "old"
            cmd = ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old), args.compare]
            git = subprocess.run(cmd, capture_output=True, text=True)
            if git.returncode:
                old = None
                raise SystemExit(f"git worktree add {args.compare}: {git.stderr.strip()}")
            trees.insert(0, ("old", old))
        for rnd in range(args.rounds):
            # the trees take turns, in alternate order (old, new, new, old, ...), so that
            # a steady drift of the machine falls on both alike
            for label, tree in trees if rnd % 2 == 0 else trees[::-1]:
                out = str(tmp / f"{label}_{rnd}.pkl")
                cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", inputs,
                       str(args.repeat), out]  # fmt: skip
                env = dict(os.environ, PYTHONPATH=str(tree))
                subprocess.run(cmd, cwd=tree, env=env, check=True)
                with open(out, "rb") as fh:
                    res = pickle.load(fh)
                for name, (ms, outs) in res.items():
                    times[label].setdefault(name, []).append(ms)
                    if rnd == 0:
                        outputs.setdefault(name, {})[label] = outs
    finally:
        if old is not None:
            git = subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                  str(old)], capture_output=True, text=True)  # fmt: skip
            if git.returncode:
                print(f"note: the worktree {old} is left: {git.stderr.strip()}", file=sys.stderr)
        shutil.rmtree(tmp, ignore_errors=True)

    def median(v):
        v = sorted(v)
        h = len(v) // 2
        return v[h] if len(v) % 2 else 0.5 * (v[h - 1] + v[h])

    rows = []
    for name in times["new"]:
        new = times["new"][name]
        row = [name.split(":")[-1], None, None, None, ""]
        if isinstance(new[0], float):
            row[2] = median(new)
        else:
            row[4] = f"new: {new[0]}"
        if old is not None:
            o = times["old"].get(name, ["missing"])
            if isinstance(o[0], float):
                row[1] = median(o)
            else:
                row[4] = f"old: {o[0]}"
            if row[1] is not None and row[2] is not None:
                row[3] = row[2] / row[1]
                row[4] = "yes" if _same(outputs[name]["old"], outputs[name]["new"]) else "no"
        rows.append(row)
    rows.sort(key=lambda r: -(r[2] or 0.0))

    def num(v, p=3):
        return f"{v:>9.{p}f}" if v is not None else f"{'-':>9}"

    print(f"{'kernel':<28}{'old ms':>9}{'new ms':>9}{'new/old':>9}  same")
    for k, o, n, r, s in rows:
        print(f"{k:<28}{num(o)}{num(n)}{num(r, 2)}  {s}")


if __name__ == "__main__":
    main()
