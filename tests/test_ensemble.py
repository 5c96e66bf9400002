"""Ensembles on dask (issue 19): maps against the per-run rasters, restarts, failures,
seeds, worker counts, calibration skill and bad ensemble files."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from geoflow_fixtures import CONFIG, write_inputs  # noqa: E402

from landlab_geoflow.cli import main  # noqa: E402
from landlab_geoflow.config import ConfigError  # noqa: E402
from landlab_geoflow.ensemble import load_ensemble, run_ensemble, threshold_label  # noqa: E402
from landlab_geoflow.ensemble.aggregate import read_raster  # noqa: E402
from landlab_geoflow.ensemble.member import run_member  # noqa: E402

ENSEMBLE = """\
base = "run.toml"
name = "tiny_ensemble"

[sampling]
method = "latin_hypercube"
n = 6
seed = 3

[parameters."material.basal_friction_angle"]
distribution = "uniform"
low = "10 deg"
high = "25 deg"

[parameters."release.volume_scale"]
distribution = "loguniform"
low = 0.5
high = 2

[thresholds]
maximum_depth = ["0.05 m", "0.2 m", "0.5 m"]
maximum_speed = ["1 m/s", "3 m/s"]
"""


def _folder(tmp_path, extra=""):
    write_inputs(tmp_path)
    (tmp_path / "run.toml").write_text(CONFIG)
    p = tmp_path / "ens.toml"
    p.write_text(ENSEMBLE + extra)
    return p


def fail_member_two(task):
    """A member runner that fails member 2 (an injected failure), runs the others."""
    if task["index"] == 2:
        raise RuntimeError("injected failure")
    return run_member(task)


def _maps(out):
    return {p.name: read_raster(p)[0] for p in sorted((out / "probability").glob("*.tif"))}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A 6-run ensemble on the synthetic slope, run once with 2 workers."""
    tmp = tmp_path_factory.mktemp("ens")
    spec = load_ensemble(_folder(tmp))
    res = run_ensemble(spec, tmp / "out", workers=2, progress=False)
    return spec, res


def test_maps_are_the_fractions_of_the_runs(tiny):
    spec, res = tiny
    assert res.workers == 2 and len(res.rows) == 6
    assert all(r["status"] == "finished" for r in res.rows)
    runs = sorted(res.rows, key=lambda r: r["index"])
    for fld, values in spec.thresholds.items():
        stack = np.stack([read_raster(res.out / "runs" / r["key"] / f"{fld}.tif")[0]
                          for r in runs])  # fmt: skip
        for t in values:
            p = res.probability(threshold_label(fld, t))
            expect = (np.nan_to_num(stack, nan=-1.0) > t).mean(axis=0)
            ok = np.isfinite(stack[0])
            np.testing.assert_array_equal(p[ok], expect[ok].astype(np.float32))
            assert np.isnan(p[~ok]).all()
    depth = np.stack([read_raster(res.out / "runs" / r["key"] / "maximum_depth.tif")[0]
                      for r in runs])  # fmt: skip
    for name, expect in (("mean", depth.mean(axis=0)),
                         ("p90", np.percentile(depth, 90, axis=0))):  # fmt: skip
        got = res.probability(f"maximum_depth_{name}")
        np.testing.assert_allclose(got, expect.astype(np.float32), rtol=1e-6)
    # the maps are not trivial: the sampled volume and friction move the footprint
    p = res.probability(threshold_label("maximum_depth", 0.05))
    assert ((p > 0) & (p < 1)).any()
    assert (res.out / "probability.png").stat().st_size > 10_000


def test_csv_and_json_record_every_run(tiny):
    spec, res = tiny
    import csv

    rows = list(csv.DictReader(open(res.out / "ensemble.csv")))
    assert [int(r["index"]) for r in rows] == list(range(6))
    vols = [float(r["released_solid_volume_m3"]) for r in rows]
    scales = [float(r["release.volume_scale"]) for r in rows]
    base = vols[0] / scales[0]
    np.testing.assert_allclose(np.array(vols) / np.array(scales), base, rtol=1e-12)
    doc = json.loads((res.out / "ensemble.json").read_text())
    assert doc["status"] == "finished" and doc["finished"] == 6 and doc["runs_in_maps"] == 6
    assert doc["ensemble"]["sampling"] == {"method": "latin_hypercube", "n": 6, "seed": 3}
    assert {"dask", "distributed", "numba"} <= set(doc["versions"])
    for r in res.rows:  # the member's own record, keyed by its config
        run = json.loads((res.out / "runs" / r["key"] / "run.json").read_text())
        assert run["status"] == "finished" and run["results"]["ensemble_key"] == r["key"]
        assert run["config"]["material"]["basal_friction_angle"] == pytest.approx(
            r["material.basal_friction_angle"]
        )
        assert not (res.out / "runs" / r["key"] / "snapshots.nc").exists()  # peak outputs


def test_second_invocation_skips_finished_runs(tiny):
    spec, res = tiny
    stamps = {r["key"]: (res.out / "runs" / r["key"] / "run.json").stat().st_mtime_ns
              for r in res.rows}  # fmt: skip
    before = _maps(res.out)
    again = run_ensemble(spec, res.out, workers=1, progress=False)
    assert all(r["cached"] and r["attempts"] == 0 for r in again.rows)
    assert stamps == {r["key"]: (res.out / "runs" / r["key"] / "run.json").stat().st_mtime_ns
                      for r in again.rows}  # fmt: skip
    after = _maps(res.out)
    assert before.keys() == after.keys()
    for k in before:
        np.testing.assert_array_equal(before[k], after[k])


def test_same_seed_same_samples_and_workers_do_not_change_maps(tiny, tmp_path):
    spec, res = tiny
    again = load_ensemble(spec.path)
    assert again.samples(0) == spec.samples(0)
    from landlab_geoflow.ensemble.runner import _members

    keys = [t["key"] for t in _members(again, 0, None, tmp_path, set())]
    assert [r["key"] for r in sorted(res.rows, key=lambda r: r["index"])] == keys
    one = run_ensemble(again, tmp_path / "one", workers=1, progress=False)
    a, b = _maps(res.out), _maps(one.out)
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_injected_failure_is_isolated_and_reported(tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    spec = load_ensemble(_folder(tmp_path, "\n[runs]\nretries = 1\n"))
    res = run_ensemble(spec, tmp_path / "out", workers=2, progress=False,
                       member=fail_member_two)  # fmt: skip
    bad = [r for r in res.rows if r["status"] == "failed"]
    assert [r["index"] for r in bad] == [2]
    assert bad[0]["attempts"] == 2 and "injected failure" in bad[0]["error"]
    doc = json.loads((res.out / "runs" / bad[0]["key"] / "run.json").read_text())
    assert doc["status"] == "failed" and "injected failure" in doc["error"]
    assert res.record["finished"] == 5 and res.record["runs_in_maps"] == 5
    p = res.probability(threshold_label("maximum_depth", 0.05))
    assert set(np.round(np.unique(p[np.isfinite(p)]) * 5, 5)) <= {0.0, 1.0, 2.0, 3.0, 4.0, 5.0}


def test_calibration_finds_the_run_that_made_the_observation(tmp_path):
    """The observed footprint is member 4's own: it scores IoU 1 and is the best."""
    import rasterio

    ens = _folder(tmp_path)
    spec = load_ensemble(ens)
    first = run_ensemble(spec, tmp_path / "out", workers=2, progress=False)
    truth = next(r for r in first.rows if r["index"] == 4)
    depth, prof = read_raster(first.out / "runs" / truth["key"] / "maximum_depth.tif")
    obs = (np.nan_to_num(depth) > 0.1).astype(np.float32)
    with rasterio.open(tmp_path / "observed.tif", "w", **dict(prof, dtype="float32")) as dst:
        dst.write(obs, 1)
    ens.write_text(ENSEMBLE + '\n[observed]\nfootprint = "observed.tif"\n'
                   'field_threshold = "0.1 m"\n')  # fmt: skip
    spec = load_ensemble(ens)
    res = run_ensemble(spec, tmp_path / "cal", workers=2, progress=False, refine=1)
    best = res.best
    assert best["key"] == truth["key"] and best["iou"] == 1.0
    assert best["tpr"] == 1.0 and best["fpr"] == 0.0
    assert 0.5 < res.roc_auc <= 1.0
    assert len([r for r in res.rows if r["round"] == 1]) >= 1
    assert all(0.0 <= r["iou"] <= 1.0 for r in res.rows if r["status"] == "finished")
    doc = json.loads((res.out / "ensemble.json").read_text())
    assert doc["calibration"]["best"]["key"] == truth["key"]


@pytest.mark.parametrize(
    "extra, message",
    [
        (
            '[parameters."material.basal_frction_angle"]\ndistribution = "uniform"\nlow = 1\n'
            "high = 2\n",
            'parameters."material.basal_frction_angle": not a key of the run config',
        ),
        (
            '[parameters."material.manning_n"]\ndistribution = "gamma"\n',
            'parameters."material.manning_n".distribution: must be one of',
        ),
        (
            '[parameters."material.manning_n"]\ndistribution = "uniform"\n'
            "low = 0.05\nhigh = 0.01\n",
            'parameters."material.manning_n": needs low < high',
        ),
        (
            '[parameters."material.terminal_velocity"]\ndistribution = "uniform"\nlow = "1 m"\n'
            'high = "2 m"\n',
            'parameters."material.terminal_velocity".low: unit',
        ),
        (
            '[parameters."model.closure"]\ndistribution = "choice"\nvalues = [1]\n',
            "a str key cannot be sampled",
        ),
        (
            '[parameters."material.basal_friction_angle"]\ndistribution = "normal"\nmean = 20\n'
            "sd = 5\n",
            "truncate the normal",
        ),
        (
            '[parameters."material.water_density"]\ndistribution = "uniform"\nlow = 1500\n'
            "high = 3000\n",
            "must exceed material.water_density",
        ),
        ("[samplng]\nn = 3\n", "samplng: unknown key; did you mean 'sampling'?"),
        (
            '[parameters."material.manning_n"]\ndistribution = "uniform"\nlow = -0.01\n'
            "high = 0.05\n",
            "low: -0.01 is outside the key's range",
        ),
        (
            "[overrides]\nmaterial.basal_frction_angle = 3\n",
            "overrides.material.basal_frction_angle: not a key",
        ),
    ],
)
def test_bad_ensemble_files_get_one_line_and_nothing_is_written(tmp_path, capsys, extra,
                                                                message):  # fmt: skip
    ens = _folder(tmp_path)
    text = ENSEMBLE.replace('[parameters."material.basal_friction_angle"]\ndistribution = '
                            '"uniform"\nlow = "10 deg"\nhigh = "25 deg"\n', "")  # fmt: skip
    ens.write_text(text + extra)
    with pytest.raises(ConfigError, match=None) as e:
        load_ensemble(ens)
    assert message in str(e.value) and "\n" not in str(e.value)
    rc = main(["ensemble", str(ens), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and message in err
    assert not (tmp_path / "out").exists()


def test_sobol_needs_a_power_of_two_and_folder_of_another_ensemble(tmp_path, capsys):
    ens = _folder(tmp_path)
    ens.write_text(ENSEMBLE.replace('method = "latin_hypercube"', 'method = "sobol"'))
    with pytest.raises(ConfigError, match="sobol needs a power of 2, got 6"):
        load_ensemble(ens)
    other = tmp_path / "other"
    other.mkdir()
    (other / "ensemble.json").write_text(json.dumps({"fingerprint": "0" * 16}))
    ens.write_text(ENSEMBLE)
    rc = main(["ensemble", str(ens), "--out", str(other)])
    assert rc == 2 and "holds another ensemble" in capsys.readouterr().err


def test_designs_cover_their_points():
    from landlab_geoflow.ensemble.sampling import Distribution, design

    u = design("one_at_a_time", 3, 2)
    assert u.shape == (6, 2) and (u[:3, 1] == 0.5).all() and (u[3:, 0] == 0.5).all()
    assert design("sobol", 8, 3, seed=1).shape == (8, 3)
    c = Distribution("choice", values=(1.0, 2.0, 5.0))
    assert c.ppf(design("grid", 3, 1, choices={0: 3})[:, 0]).tolist() == [1.0, 2.0, 5.0]
    n = Distribution("normal", mean=20.0, sd=5.0, low=10.0, high=25.0)
    v = n.ppf(design("latin_hypercube", 200, 1, seed=0)[:, 0])
    assert v.min() >= 10.0 and v.max() <= 25.0 and abs(np.median(v) - 19.2) < 0.5
    ln = Distribution("lognormal", median=0.01, sigma=1.0)
    assert ln.ppf(np.array([0.5]))[0] == pytest.approx(0.01)
    nar = Distribution("loguniform", low=1e-3, high=1e-1).narrowed(1e-2, 0.5)
    assert nar.kind == "loguniform" and nar.low == pytest.approx(10**-2.5)


def test_paths_are_keyed_by_content(tmp_path):
    """Two copies of the same inputs give the same member keys."""
    from landlab_geoflow.ensemble import member_key

    keys = []
    for sub in ("a", "b"):
        spec = load_ensemble(_folder(tmp_path / sub))
        keys.append([member_key(spec.load_member(v)) for v in spec.samples(0)])
    assert keys[0] == keys[1] and len(set(keys[0])) == 6


def test_ensemble_help_lists_the_options(capsys):
    with pytest.raises(SystemExit):
        main(["ensemble", "--help"])
    out = capsys.readouterr().out
    for opt in ("--out", "--workers", "--scheduler", "--overwrite", "--refine", "--progress"):
        assert opt in out


def test_base_must_exist(tmp_path):
    p = tmp_path / "e.toml"
    p.write_text('base = "nope.toml"\n[sampling]\nn = 2\n')
    with pytest.raises(ConfigError, match="base: run config not found"):
        load_ensemble(p)
    p.write_text('base = "case:colma"\n[sampling]\nn = 2\n')
    with pytest.raises(ConfigError, match="did you mean 'colima'"):
        load_ensemble(p)
    assert Path(p).exists()


def test_an_existing_scheduler_runs_the_same_ensemble(tiny, tmp_path):
    """--scheduler: the same members and maps on a cluster started elsewhere."""
    from distributed import LocalCluster

    spec, res = tiny
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:  # fmt: skip
        other = run_ensemble(spec, tmp_path / "s", scheduler=cluster.scheduler_address,
                             progress=False)  # fmt: skip
    assert other.record["scheduler"] == cluster.scheduler_address
    a, b = _maps(res.out), _maps(other.out)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_ctrl_c_keeps_finished_runs_and_the_same_command_goes_on(tmp_path):
    import signal
    import subprocess
    import time

    ens = _folder(tmp_path)
    # members of 20 s (about 0.5-1 s of wall each, against 0.15 s at the base's 3 s): the
    # interrupt must come while members are still to run, also on a loaded machine
    ens.write_text(ENSEMBLE.replace("n = 6", "n = 12") + '\n[overrides]\nrun.end_time = "20 s"\n')
    out = tmp_path / "out"
    # the command with Python's Ctrl-C handler: a child inherits an ignored SIGINT (the test
    # run as a background job, e.g. under nohup) and Python then installs none
    launcher = ("import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
                "runpy.run_module('landlab_geoflow.cli', run_name='__main__')")  # fmt: skip
    cmd = [sys.executable, "-c", launcher, "ensemble", str(ens), "--out", str(out),
           "--workers", "1"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while time.time() - t0 < 120:
        done = [p for p in out.glob("runs/*/run.json") if '"finished"' in p.read_text()]
        if len(done) >= 2:
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the ensemble ended before the interrupt: make members longer"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "run the same command to go on" in err
    kept = {p.parent.name for p in out.glob("runs/*/run.json") if '"finished"' in p.read_text()}
    assert 2 <= len(kept) < 12
    assert json.loads((out / "ensemble.json").read_text())["status"] == "interrupted"
    import csv

    # the table lists the members the client took in before the interrupt (a member that
    # finished on a worker a moment before may be on disk only)
    listed = {r["key"] for r in csv.DictReader(open(out / "ensemble.csv"))}
    assert listed <= kept
    res = run_ensemble(load_ensemble(ens), out, workers=1, progress=False)
    cached = {r["key"] for r in res.rows if r["cached"]}
    assert kept <= cached and res.record["finished"] == 12


def test_seedless_files_sample_alike_and_overrides_may_be_dotted(tmp_path):
    ens = _folder(tmp_path)
    ens.write_text(ENSEMBLE.replace("seed = 3\n", "") + '\n[overrides]\nrun.end_time = "4 s"\n')
    a, b = load_ensemble(ens), load_ensemble(ens)
    assert a.seed == b.seed and a.samples(0) == b.samples(0)
    assert a.overrides == {"run.end_time": "4 s"}
    cfg = a.load_member(a.samples(0)[0])
    assert cfg.get("run.end_time") == 4.0 and cfg.get("material.manning_n") == 0.02
    ens.write_text(ENSEMBLE.replace('maximum_speed = ["1 m/s", "3 m/s"]', "maximum_speed = []"))
    with pytest.raises(ConfigError, match="thresholds.maximum_speed: give at least one"):
        load_ensemble(ens)


def test_observed_on_another_grid_and_overwrite_of_a_foreign_folder(tmp_path):
    import rasterio
    from affine import Affine

    ens = _folder(tmp_path)
    prof = {"driver": "GTiff", "height": 5, "width": 5, "count": 1, "dtype": "float32",
            "transform": Affine(2.0, 0.0, 0.0, 0.0, -2.0, 10.0)}  # fmt: skip
    with rasterio.open(tmp_path / "obs.tif", "w", **prof) as dst:
        dst.write(np.ones((1, 5, 5), np.float32))
    ens.write_text(ENSEMBLE + '\n[observed]\nfootprint = "obs.tif"\n')
    with pytest.raises(ConfigError, match="observed.footprint: .* 5 x 5 cells"):
        run_ensemble(load_ensemble(ens), tmp_path / "out", workers=1, progress=False)
    assert not (tmp_path / "out").exists()
    ens.write_text(ENSEMBLE)
    (tmp_path / "keep").mkdir()
    (tmp_path / "keep" / "precious.txt").write_text("x")
    with pytest.raises(FileExistsError, match="not an ensemble folder"):
        run_ensemble(load_ensemble(ens), tmp_path / "keep", overwrite=True, workers=1,
                     progress=False)  # fmt: skip
    assert (tmp_path / "keep" / "precious.txt").exists()
