"""Benchmark of the real cases: cost per particle-step, time step and where the time goes.

For each case: particles per phase, steps, mean and minimum dt and what sets the
minimum (phase, term, smoothing length, wave, compression and bed-parallel speeds
of that particle), wall, particle-steps/s, us per particle-step, mean and max
neighbours per particle (the solid phase's own pair list, sampled every step), and
the split of the wall time: neighbour lists, SPH sums, forces, interaction, grid
output, process components (Dewatering, PoreConsolidation, DrainageScreen) and the
rest (Python overhead of the step, the driver, the time-step report).

``block`` is the bound on what individual time steps could save: after each step every
particle takes the level ``k_i = floor(log2(dt_i / dt))`` (at most 10) of its own stable
step ``dt_i`` (``flow.particle_time_steps()``, capped at ``max_time_step``; ``dt`` the
smallest of them, the next step) and would step ``2^-k_i`` times per global step;
``block`` is the sum of these over the run divided by the particles summed over the same
samples (each sample describes the step that follows it). It is a lower bound on the
work of power-of-two block steps: the levels are read each step (a real scheme holds a
level over its block) and the synchronisation of neighbours at different levels costs
nothing here. ``-`` for a tree without ``particle_time_steps``.

``regrow`` is the share of the steps that build their pair lists a second time because a
smoothing length grew past the lists' bound (docs/flow.md, Neighbour search), and so
compute the heights twice. (The other builds: one per step for velocity Verlet, and one
more after each re-sort of the particles, every 50 steps, or after particles leave.)

Each case runs in its own process, one at a time (two numba-parallel processes on
the same cores slow each other far more than 2x). ``--compare REV`` also runs every
case on a git worktree of REV (e.g. ``HEAD~3``), alternating old and new case by
case, so that both are measured in the same hour on the same machine.

Run (from the repository root, on an idle machine)::

    python benchmarks/bench_cases.py                       # every case, this tree
    python benchmarks/bench_cases.py --cases popo_20m dam_break_1e4 --compare main~5
    python benchmarks/bench_cases.py --cases popo_5m --full    # to deposition
    # the closest settings in both trees: this tree's options set to an old tree's defaults
    python benchmarks/bench_cases.py --cases popo_20m --compare 1b2fafc \
        --set material.max_porosity=1 --set numerics.smoothing_length_law=isotropic
    python benchmarks/bench_cases.py --cases flume_high --compare 1b2fafc \
        --set flow.smoothing_length_law=isotropic

Cases (simulated time in brackets; ``--full`` runs the Popocatepetl and Colima cases
to their deposition stop instead): ``popo_20m`` (100 s), ``popo_10m`` (30 s),
``popo_5m`` (60 s; 5 m is the paper's resolution), ``colima`` (60 s),
``dam_break_1e3``, ``dam_break_1e4``, ``dam_break_1e5`` (flat, 2-D, 20 steps after one
warm-up step), ``avawog`` (dry Coulomb avalanche, 5 s; the AvaFrame side-by-side is
``benchmarks/vs_avaframe/``), ``flume_low``, ``flume_high`` (the Trondheim flume with its
drainage screen, 10 s: a few hundred particles, so the cost per step outside the
kernels shows).

``--set KEY=VALUE`` (repeatable) overrides the config of the Popocatepetl, Colima and
avaWog cases (a flume case takes ``flow.KEYWORD=VALUE``, a keyword of the flow; the flat
cases none) in this tree, ``--set-old`` in the tree of ``--compare``; each value is read
as TOML, else as a string. The warm-up runs without them, so a kernel reached only
through an override compiles inside the first case that uses it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = {
    "popo_20m": dict(kind="config", case="popocatepetl", spacing=20.0, end=100.0),
    "popo_10m": dict(kind="config", case="popocatepetl", spacing=10.0, end=30.0),
    "popo_5m": dict(kind="config", case="popocatepetl", spacing=5.0, end=60.0),
    "colima": dict(kind="config", case="colima", spacing=None, end=60.0),
    "dam_break_1e3": dict(kind="flat", n=1_000, steps=20),
    "dam_break_1e4": dict(kind="flat", n=10_000, steps=20),
    "dam_break_1e5": dict(kind="flat", n=100_000, steps=20),
    "avawog": dict(kind="file", path="benchmarks/vs_avaframe/avawog.toml", spacing=None, end=5.0),
    "flume_low": dict(kind="flume", permeability="low", end=10.0),
    "flume_high": dict(kind="flume", permeability="high", end=10.0),
}
# small runs of every code path, run once per tree before the cases: numba compiles (and
# caches) each kernel on first use, which must not fall into a measured case
WARMUP = (
    dict(kind="config", case="popocatepetl", spacing=60.0, end=3.0),
    dict(kind="flat", n=1_000, steps=2),
    dict(kind="file", path="benchmarks/vs_avaframe/avawog.toml", spacing=20.0, end=0.5),
    dict(kind="flume", permeability="high", end=0.2),
)
SPLIT = ("neighbours", "summation", "forces", "interaction", "grid_output", "processes", "rest")


# ------------------------------------------------------------------ worker
def _block_work(flow):
    """``(sum_i 2^-k_i, particles)`` of the next step (see the module docstring), or None."""
    if not hasattr(flow, "particle_time_steps"):
        return None
    import numpy as np

    d = [v["dt"] for v in flow.particle_time_steps().values()]
    if not d:
        return None
    dt = np.minimum(np.concatenate(d), flow.parameters.max_time_step)
    k = np.minimum(np.floor(np.log2(dt / dt.min())), 10.0)
    return float(np.sum(2.0**-k)), dt.size


def _count_regrowth(flow):
    """A counter (a one-item list) of the pair-list builds that widen the skins: a
    smoothing length grew past the lists' bound and the step built them again; None for
    a tree whose lists take no ``skins``."""
    import inspect

    lists = getattr(getattr(flow, "_evaluator", None), "lists", None)
    if lists is None or "skins" not in inspect.signature(lists.build).parameters:
        return None
    fn, count = lists.build, [0]

    def build(*a, **k):
        if len(a) > 8 or k.get("skins") is not None:
            count[0] += 1
        return fn(*a, **k)

    lists.build = build
    return count


def _limiter(flow):
    """The particle that sets the next time step: the flow's own report where it has
    one, else the older criterion ``cfl l / (sqrt(g_n h) + |V|)`` from its cache."""
    if hasattr(flow, "time_step_limiter"):
        return flow.time_step_limiter()
    import numpy as np

    best = dict(dt=float("inf"))
    for key, p in (("s", flow.solid_particles), ("w", flow.water_particles)):
        c = flow._cache[key] if p.size else None
        if c is None:
            continue
        speed = np.sqrt(p.vx**2 + p.vy**2) * c["sf"]
        wave = np.sqrt(np.maximum(c["g_n"] * c["h"], 0.0))
        dt_i = flow._cfl * c["ell"] / (wave + speed + 1e-12)
        i = int(np.argmin(dt_i))
        if dt_i[i] < best["dt"]:
            best = dict(dt=float(dt_i[i]), phase="solid" if key == "s" else "water", index=i,
                        term="sph(|V|)", smoothing_length=float(c["ell"][i]),
                        wave_speed=float(wave[i]), compression_speed=None,
                        speed=float(speed[i]))  # fmt: skip
    return best


def _neighbours(flow):
    import numpy as np

    if hasattr(flow, "current_stage"):  # this tree: a typed stage record
        c = flow.current_stage.s or flow.current_stage.w
        start = None if c is None else c.pairs[0]
    else:  # older trees: a dict per phase
        c = flow._cache.get("s") or flow._cache.get("w")
        start = None if c is None else c["pairs"][0]
    if start is None:
        return 0.0, 0
    counts = np.diff(start)
    return float(counts.mean()) if counts.size else 0.0, int(counts.max()) if counts.size else 0


def _timed(obj, name, acc, key):
    """Wrap ``obj.name`` so that its wall time adds to ``acc[key]``."""
    fn = getattr(obj, name)

    def wrapper(*a, **k):
        t0 = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            acc[key] += time.perf_counter() - t0

    setattr(obj, name, wrapper)


def _overrides(sets) -> dict:
    """``KEY=VALUE`` items as a dict, read by the tree's own ``geoflow run --set`` parser
    (each value as TOML, else as a plain string)."""
    if not sets:
        return {}
    from landlab_geoflow.cli import InputError, _parse_set

    try:
        return _parse_set(sets)
    except InputError as e:
        raise SystemExit(str(e)) from None


def _build(spec, sets=()):
    """(flow, processes, config) of a case; ``sets``: ``KEY=VALUE`` overrides of the
    case's config (a flume case takes ``flow.KEYWORD=VALUE``, a keyword of the flow;
    the flat cases take none)."""
    over = _overrides(sets)
    if spec["kind"] == "flat":
        if over:
            raise SystemExit("the flat cases take no --set")
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from bench_dam_break import dam_break

        from landlab_geoflow import SPHTwoPhaseFlow

        flow = SPHTwoPhaseFlow(dam_break(spec["n"]), basal_friction_angle=20.0,
                               terminal_velocity=5.0)  # fmt: skip
        return flow, []
    if spec["kind"] == "flume":
        from landlab_geoflow.cases.trondheim import trondheim_flume_model

        bad = [k for k in over if not k.startswith("flow.")]
        if bad:
            raise SystemExit(f"a flume case takes flow.KEYWORD=VALUE, got {bad}")
        opts = {k[5:]: v for k, v in over.items()}
        kw = dict(flow_options=opts) if opts else {}  # (older trees take no flow_options)
        _, flow, processes, _ = trondheim_flume_model(spec["permeability"], **kw)
        return flow, list(processes), None
    from landlab_geoflow.config import load_config
    from landlab_geoflow.model_setup import build_components, prepare_inputs

    overrides = {}
    if spec.get("spacing"):
        overrides["numerics.particle_spacing"] = f"{spec['spacing']} m"
    overrides.update(over)
    if spec["kind"] == "config":
        from landlab_geoflow.cases.registry import case_config_path

        cfg = load_config(case_config_path(spec["case"]), builtin=True, overrides=overrides)
    else:
        cfg = load_config(ROOT / spec["path"], overrides=overrides)
    comps = build_components(cfg, prepare_inputs(cfg).grid)
    flow = comps.pop("flow")
    return flow, list(comps.values()), cfg


def worker(name, full, threads, sets=()):
    import numba

    if threads:
        numba.set_num_threads(threads)
    if name == "warmup":
        for spec in WARMUP:
            measure(name, spec, False)
        print("RESULT " + json.dumps(dict(case=name)))
        return
    print("RESULT " + json.dumps(measure(name, CASES[name], full, sets)))


def measure(name, spec, full, sets=()):
    """One case in this process: the row of the table (a dict)."""
    import numba
    import numpy as np

    t_setup = time.perf_counter()
    built = _build(spec, sets)
    flow, procs = built[0], built[1]
    setup = time.perf_counter() - t_setup
    acc = dict(grid_output=0.0, processes=0.0, report=0.0)
    _timed(flow, "_push_to_grid", acc, "grid_output")
    for p in procs:
        _timed(p, "run_one_step", acc, "processes")
    regrown = _count_regrowth(flow)
    dts, lim_min, nb_mean, nb_max, block = [], None, [], 0, [0.0, 0]
    state = dict(t=flow.elapsed_time)

    def on_step(t):
        if getattr(flow, "_stale", False):  # the next step's refresh, kept in the wall
            flow._refresh_stage()
        r0 = time.perf_counter()
        nonlocal lim_min, nb_max
        dt = t - state["t"]
        state["t"] = t
        dts.append(dt)
        if lim_min is None or dt < lim_min[0]:
            lim_min = (dt, last["lim"])
        last["lim"] = _limiter(flow)
        m, mx = _neighbours(flow)
        nb_mean.append(m)
        b = _block_work(flow)
        if b is not None:
            block[0] += b[0]
            block[1] += b[1]
        nb_max = max(nb_max, mx)
        acc["report"] += time.perf_counter() - r0

    last = dict(lim=_limiter(flow))
    from landlab_geoflow.driver import run_coupled

    if spec["kind"] == "flat":
        flow.run_one_step(flow.calc_time_step())  # warm-up step outside the timing
        state["t"] = flow.elapsed_time
        t0 = dict(flow.timings)
        acc.update(grid_output=0.0)
        if regrown is not None:
            regrown[0] = 0
        ps0 = flow.particle_steps
        wall0 = time.perf_counter()
        for _ in range(spec["steps"]):
            flow.run_one_step(flow.calc_time_step())
            on_step(flow.elapsed_time)
        wall = time.perf_counter() - wall0
        steps, stop = spec["steps"], "steps"
        split = {k: flow.timings[k] - t0[k] for k in t0}
        ps = flow.particle_steps - ps0
    else:
        cfg = built[2]
        run = cfg["run"] if cfg is not None else dict(stop="end_time", quiet_duration=10.0,
                                                      kinetic_energy_fraction=None)  # fmt: skip
        deposition = full and run["stop"] == "deposition"
        end = run["end_time"] if full and cfg is not None else spec["end"]
        t0 = dict(flow.timings)
        ps0 = flow.particle_steps
        wall0 = time.perf_counter()
        rec = run_coupled(flow, procs, end_time=end, progress=False, on_step=on_step,
                          kinetic_energy_fraction=run["kinetic_energy_fraction"]
                          if deposition else None,
                          quiet_duration=run["quiet_duration"])  # fmt: skip
        wall = time.perf_counter() - wall0
        steps, stop = rec.steps, f"{rec.stop_reason} at {rec.end_time:.1f} s"
        split = {k: flow.timings[k] - t0[k] for k in t0}
        ps = flow.particle_steps - ps0
    wall_net = wall - acc["report"]
    split["grid_output"] = acc["grid_output"]
    split["processes"] = acc["processes"]
    split["rest"] = wall_net - sum(split.values())
    dts = np.asarray(dts)
    out = dict(
        case=name,
        threads=numba.get_num_threads(),
        solid_particles=int(flow.solid_particles.size),
        water_particles=int(flow.water_particles.size),
        steps=int(steps),
        stop=stop,
        simulated_s=float(flow.elapsed_time),
        dt_mean=float(dts.mean()) if dts.size else 0.0,
        dt_min=float(dts.min()) if dts.size else 0.0,
        dt_min_set_by=lim_min[1] if lim_min else None,
        setup_s=setup,
        wall_s=wall_net,
        particle_steps=int(ps),
        particle_steps_per_s=ps / wall_net if wall_net > 0 else 0.0,
        us_per_particle_step=1e6 * wall_net / ps if ps else 0.0,
        neighbours_mean=float(np.mean(nb_mean)) if nb_mean else 0.0,
        neighbours_max=int(nb_max),
        split_s={k: float(split[k]) for k in SPLIT if k in split},
        block_work=block[0] / block[1] if block[1] else None,
        regrowth_per_step=regrown[0] / steps if regrown is not None and steps else None,
    )
    if spec["kind"] not in ("flat", "flume"):
        out["runout_m_or_extent"] = _extent(flow, built[2])
    return out


def _extent(flow, cfg):
    """Runout along the thalweg where the case has one, else the deposit's length."""
    from landlab_geoflow.model_setup import prepare_inputs, runout_distance

    inp = prepare_inputs(cfg)
    g = flow.grid
    thr = cfg.get("runout.depth_threshold")
    return float(runout_distance(g, g.at_node["debris_flow__maximum_depth"], inp.release_mask,
                                 thr, inp.thalweg))  # fmt: skip


# ------------------------------------------------------------------ parent
def run_case(tree: Path, name: str, full: bool, threads: int | None, timeout: float,
             sets=()) -> dict:  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", name]
    for kv in sets if name != "warmup" else ():
        cmd += ["--set", kv]
    if full:
        cmd.append("--full")
    if threads:
        cmd += ["--threads", str(threads)]
    try:
        proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True,
                              timeout=timeout)  # fmt: skip
    except subprocess.TimeoutExpired:
        return dict(case=name, error=f"timed out after {timeout:.0f} s")
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    return dict(case=name, error=(proc.stderr or proc.stdout).strip().splitlines()[-1:])


def fmt(r: dict, label: str) -> str:
    if "error" in r:
        return f"{label:<6}{r['case']:<15} ERROR {r['error']}"
    sp = r["split_s"]
    w = r["wall_s"]
    split = "/".join(f"{100 * sp.get(k, 0.0) / w:.0f}" for k in SPLIT)
    lim = r.get("dt_min_set_by") or {}
    who = f"{lim.get('phase', '?')}:{lim.get('term', '?')}"
    return (f"{label:<6}{r['case']:<15}{r['solid_particles']:>7d}{r['water_particles']:>7d}"
            f"{r['steps']:>7d}{r['simulated_s']:>8.1f}{r['dt_mean']:>9.4f}{r['dt_min']:>9.4f}"
            f" {who:<14}{w:>8.1f}{r['particle_steps_per_s']:>10.3e}"
            f"{r['us_per_particle_step']:>8.2f}{r['neighbours_mean']:>6.1f}"
            f"{r['neighbours_max']:>5d}{_opt(r.get('block_work')):>7}"
            f"{_opt(r.get('regrowth_per_step'), 3):>7}  {split}")  # fmt: skip


def _opt(v, digits=3):
    return "-" if v is None else f"{v:.{digits}f}"


HEADER = (f"{'tree':<6}{'case':<15}{'solid':>7}{'water':>7}{'steps':>7}{'sim s':>8}"
          f"{'dt mean':>9}{'dt min':>9} {'min set by':<14}{'wall s':>8}{'p-steps/s':>10}"
          f"{'us/p-s':>8}{'nb':>6}{'nbmax':>5}{'block':>7}{'regrow':>7}"
          f"  split % ({'/'.join(SPLIT)})")  # fmt: skip


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    ap.add_argument("--compare", metavar="REV", help="also run a git worktree of REV")
    ap.add_argument("--full", action="store_true", help="real cases to deposition")
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default all)")
    ap.add_argument("--timeout", type=float, default=3600.0, help="per case and tree (s)")
    ap.add_argument("--json", metavar="FILE", help="also write every result to FILE")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="config override of the cases (flume: flow.KEYWORD=VALUE), this tree",
    )
    ap.add_argument(
        "--set-old",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="the same for the tree of --compare",
    )
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.worker, args.full, args.threads, args.set)
        return
    trees = [("new", ROOT)]
    tmp = None
    if args.compare:
        tmp = tempfile.mkdtemp(prefix="bench_old_")
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", tmp,
                        args.compare], check=True, capture_output=True)  # fmt: skip
        # the old tree reads the data and benchmark inputs of this checkout
        for extra in ("data", "benchmarks"):
            subprocess.run(["cp", "-rn", str(ROOT / extra), tmp], check=True)
        trees.insert(0, ("old", Path(tmp)))
    print(f"machine: {os.cpu_count()} cores; started {time.strftime('%Y-%m-%d %H:%M')}")
    print(HEADER, flush=True)
    results = []
    try:
        for label, tree in trees:
            r = run_case(tree, "warmup", False, args.threads, args.timeout)
            if "error" in r:
                raise SystemExit(f"warm-up of the {label} tree failed: {r['error']}")
        for name in args.cases:
            for label, tree in trees:
                sets = args.set_old if label == "old" else args.set
                r = run_case(tree, name, args.full, args.threads, args.timeout, sets)
                r["tree"] = label
                r["set"] = list(sets)
                results.append(r)
                print(fmt(r, label), flush=True)
    finally:
        if tmp:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", tmp],
                           capture_output=True)  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
