"""Run AvaFrame com1DFA on avaWog (dry Coulomb, mu 0.155, 1 m release) and time it.

Run with the Python of AvaFrame's own virtual environment (README.md here), from the
repository root::

    /path/to/avaenv/bin/python benchmarks/vs_avaframe/run_avaframe.py --out runs/avaframe_wog

It lays out an AvaFrame avalanche directory (``Inputs/avaWog.asc``, ``Inputs/REL/relWog.*``
from ``data/avawog/``), sets com1DFA to ``frictModel = Coulomb`` with ``mucoulomb``, the
release thickness, the end time and one CPU, runs ``com1DFAMain``, and writes
``avaframe.json`` (wall time of the simulation, particles, simulated time, the peak flow
thickness raster's path) into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "avawog"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="work folder (replaced)")
    ap.add_argument("--mu", type=float, default=0.155, help="Coulomb friction coefficient")
    ap.add_argument("--end", type=float, default=40.0, help="simulated time (s)")
    ap.add_argument("--cpus", type=int, default=1, help="AvaFrame nCPU")
    args = ap.parse_args(argv)

    from avaframe.com1DFA import com1DFA
    from avaframe.in3Utils import cfgUtils, logUtils

    ava = args.out.resolve()
    if ava.exists():
        shutil.rmtree(ava)
    (ava / "Inputs" / "REL").mkdir(parents=True)
    shutil.copy(DATA / "avaWog.asc", ava / "Inputs" / "avaWog.asc")
    for f in (DATA / "REL").iterdir():
        shutil.copy(f, ava / "Inputs" / "REL" / f.name)

    cfg_main = cfgUtils.getGeneralConfig()
    cfg_main["MAIN"]["avalancheDir"] = str(ava)
    cfg_main["MAIN"]["nCPU"] = str(args.cpus)
    cfg_main["FLAGS"]["savePlot"] = "False"
    cfg_main["FLAGS"]["createReport"] = "False"
    cfg_main["FLAGS"]["showPlot"] = "False"
    logUtils.initiateLogger(str(ava), "runAvaframe")
    cfg = cfgUtils.getModuleConfig(com1DFA, str(ava), toPrint=False)
    g = cfg["GENERAL"]
    g["frictModel"] = "Coulomb"
    g["mucoulomb"] = str(args.mu)
    g["tEnd"] = str(args.end)
    g["simTypeList"] = "null"  # no entrainment, no resistance
    g["relThFromFile"] = "False"
    g["relTh"] = "1.0"
    g["resType"] = "pft|pfv"
    t0 = time.perf_counter()
    com1DFA.com1DFAMain(cfg_main, cfgInfo=cfg)
    wall = time.perf_counter() - t0
    log = "".join(p.read_text() for p in sorted(ava.glob("runAvaframe*.log")))
    counts = [int(m) for m in re.findall(r"(\d+) particles in", log)]
    peaks = sorted((ava / "Outputs" / "com1DFA" / "peakFiles").glob("*_pft.asc"))
    out = dict(
        tool="AvaFrame com1DFA",
        frictModel="Coulomb",
        mu=args.mu,
        release_thickness_m=1.0,
        simulated_s=args.end,
        cpus=args.cpus,
        wall_s=wall,
        particles_logged=counts[:3],
        peak_flow_thickness=str(peaks[0]) if peaks else None,
    )
    (ava / "avaframe.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
