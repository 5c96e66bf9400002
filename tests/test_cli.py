"""The geoflow command line: run folder, validate, cases, bad input, interruption."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rasterio
import xarray as xr
from geoflow_fixtures import CONFIG, tiny_grid, write_config, write_inputs

from landlab_geoflow import cli
from landlab_geoflow.cases.registry import builtin_cases
from landlab_geoflow.run_folder import GEOTIFFS
from landlab_geoflow.terrain_io import GeoReference, write_geotiff

EXPECTED_TIFS = sorted(set(GEOTIFFS) - {"maximum_pore_pressure_ratio.tif", "erosion_depth.tif"})


def _main(capsys, *argv):
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def _assert_input_error(rc, err, *fragments):
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("geoflow: error: ")
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0], (f, lines[0])


def _nothing_written(parent: Path, out: Path):
    assert not out.exists()
    assert not [p for p in parent.iterdir() if ".partial-" in p.name]


# ------------------------------------------------------------------- end to end
def test_run_end_to_end(tmp_path, capsys):
    cfg = write_config(tmp_path)
    out = tmp_path / "runs" / "tiny"
    rc, stdout, err = _main(capsys, "run", cfg, "--out", out)
    assert rc == 0, err
    assert "runout" in stdout and "particle-steps/s" in stdout and str(out) in stdout
    assert len(stdout.splitlines()) <= 24
    files = sorted(p.name for p in out.iterdir())
    assert files == sorted([*EXPECTED_TIFS, "snapshots.nc", "map.png", "run.json"])
    for name in EXPECTED_TIFS:
        with rasterio.open(out / name) as src:
            assert src.crs.to_epsg() == 32614
            assert src.shape == (12, 30)
            assert src.dtypes[0] == "float32"
    with rasterio.open(out / "maximum_depth.tif") as src:
        assert float(src.read(1).max()) > 0.5
    with xr.open_dataset(out / "snapshots.nc") as ds:
        assert {"x", "y", "time"} <= set(ds.coords)
        assert ds.time.values.tolist() == [0.0, 1.5, 3.0]
        assert "32614" in ds["spatial_ref"].attrs["crs_wkt"]
        assert ds["spatial_ref"].dims == ()
        assert ds["debris_flow__depth"].attrs["grid_mapping"] == "spatial_ref"
    doc = json.loads((out / "run.json").read_text())
    for key in ("config", "version", "inputs", "timings", "results", "outputs", "crs"):
        assert key in doc
    assert doc["status"] == "finished" and doc["format"] == 2 and "failure" not in doc
    assert doc["config"]["material"]["terminal_velocity"] == 0.1
    assert doc["config"]["dem"]["path"] == str((tmp_path / "dem.tif").resolve())
    assert set(doc["inputs"]) == {"config", "dem", "release_mask"}
    assert all(len(v["sha256"]) == 64 for v in doc["inputs"].values())
    res = doc["results"]
    assert res["runout_m"] > 4.0
    assert res["released_solid_volume_m3"] == pytest.approx(57.6)
    assert abs(res["volume_balance_error"]) < 1e-10
    assert doc["timings"]["run_s"] > 0 and doc["timings"]["particle_steps"] > 0
    assert out.with_name("tiny").exists()
    _nothing_written(out.parent, out.parent / "absent")
    # an existing run folder is not overwritten without --overwrite
    rc, _, err = _main(capsys, "run", cfg, "--out", out)
    _assert_input_error(rc, err, "--out", "run folder exists")
    rc, _, err = _main(capsys, "run", cfg, "--out", out, "--overwrite")
    assert rc == 0, err
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]


def test_run_default_out_and_set(tmp_path, capsys, monkeypatch):
    cfg = write_config(tmp_path)
    monkeypatch.chdir(tmp_path)
    rc, stdout, err = _main(
        capsys, "run", cfg, "--set", "run.end_time=1", "--set", "run.output_times=[0, 1]",
        "--set", "output.map=false", "--set", "output.geotiffs=false",
    )  # fmt: skip
    assert rc == 0, err
    out = tmp_path / "runs" / "tiny"
    assert sorted(p.name for p in out.iterdir()) == ["run.json", "snapshots.nc"]
    doc = json.loads((out / "run.json").read_text())
    assert doc["config"]["run"]["end_time"] == 1.0
    assert doc["results"]["end_time_s"] == 1.0


def test_run_with_dewatering(tmp_path, capsys):
    text = CONFIG.replace("dewatering = false", "dewatering = true").replace(
        'closure = "previous"', 'closure = "two_layer"'
    )
    cfg = write_config(tmp_path, text)
    rc, _, err = _main(capsys, "run", cfg, "--out", tmp_path / "o")
    assert rc == 0, err
    doc = json.loads((tmp_path / "o" / "run.json").read_text())
    assert doc["config"]["model"]["dewatering"] is True


def test_run_with_consolidation(tmp_path, capsys):
    text = CONFIG.replace("consolidation = false", "consolidation = true").replace(
        "[material]\n", "[material]\ninitial_pore_pressure_ratio = 0.5\n"
    )
    cfg = write_config(tmp_path, text)
    rc, _, err = _main(capsys, "run", cfg, "--out", tmp_path / "o")
    assert rc == 0, err
    out = tmp_path / "o"
    assert (out / "maximum_pore_pressure_ratio.tif").exists()
    doc = json.loads((out / "run.json").read_text())
    assert doc["results"]["max_pore_pressure_ratio"] is not None
    with xr.open_dataset(out / "snapshots.nc") as ds:
        assert "debris_flow__pore_pressure_ratio" in ds


# ------------------------------------------------------------------- validate, cases
def test_cases_lists_builtins(capsys):
    rc, out, _ = _main(capsys, "cases")
    assert rc == 0
    names = [line.split()[0] for line in out.splitlines()]
    assert names == list(builtin_cases())
    assert {"popocatepetl", "colima"} <= set(names)


@pytest.mark.parametrize("case", sorted(builtin_cases()))
def test_validate_builtin_cases(capsys, case):
    rc, out, err = _main(capsys, "validate", "--case", case)
    assert rc == 0, err
    assert ": OK: " in out


def test_validate_popocatepetl_volumes(capsys):
    from landlab_geoflow.cases.registry import case_config_path
    from landlab_geoflow.config import load_config
    from landlab_geoflow.model_setup import prepare_inputs

    cfg = load_config(case_config_path("popocatepetl"), builtin=True)
    inp = prepare_inputs(cfg)
    g = inp.grid
    a = g.dx * g.dy
    assert g.at_node["debris_flow__release_solid_thickness"].sum() * a == pytest.approx(92000.0)
    assert g.at_node["debris_flow__release_water_thickness"].sum() * a == pytest.approx(68000.0)
    assert cfg.get("material.basal_friction_angle") == 11.0
    assert cfg.get("material.terminal_velocity") == pytest.approx(0.015)


def test_validate_tiny(tmp_path, capsys):
    rc, out, err = _main(capsys, "validate", write_config(tmp_path))
    assert rc == 0, err
    assert "OK" in out and "24 nodes" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["dem.tif", "dem.asc", "release.tif", "thick.tif", "negative.tif", "release.geojson",
         "run.toml"]
    )  # fmt: skip


# ------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "argv_tail, fragments",
    [
        (["--case", "popocatpetl"], ["unknown case 'popocatpetl'", "did you mean 'popocatepetl'"]),
        (["missing.toml"], ["missing.toml: config file not found"]),
        ([], ["give a CONFIG.toml or --case NAME"]),
        (["run.toml", "--case", "popocatepetl"], ["either CONFIG or --case"]),
        (["run.toml", "--set", "nonsense"], ["--set 'nonsense'"]),
        (["run.toml", "--set", "material.basal_friction_angle=91"],
         ["material.basal_friction_angle: out of range"]),
    ],
)  # fmt: skip
def test_run_bad_arguments(tmp_path, capsys, monkeypatch, argv_tail, fragments):
    write_config(tmp_path)
    monkeypatch.chdir(tmp_path)
    rc, _, err = _main(capsys, "run", *argv_tail, "--out", tmp_path / "out")
    _assert_input_error(rc, err, *fragments)
    _nothing_written(tmp_path, tmp_path / "out")


BAD_CONFIGS = {
    "not_toml": ("[dem\n", ["not valid TOML"]),
    "typo": (CONFIG.replace("manning_n", "maning_n"), ["material.maning_n", "'manning_n'"]),
    "unit": (CONFIG.replace('"0.1 m/s"', '"0.1 m"'), ["material.terminal_velocity", "velocity"]),
    "range": (CONFIG.replace('"15 deg"', '"90 deg"'), ["material.basal_friction_angle"]),
    "negative": (CONFIG.replace('"1 m"', '"-0.5 m"'), ["release.thickness", "out of range"]),
    "dem_missing": (CONFIG.replace('"dem.tif"', '"gone.tif"'), ["dem.path", "file not found"]),
    "dem_junk": (CONFIG.replace('"dem.tif"', '"junk.tif"'), ["dem.path", "cannot read DEM"]),
    "crs": (CONFIG.replace('"release.tif"', '"r13.tif"'), ["release.mask", "EPSG:32613"]),
    "outside": (
        CONFIG.replace('mask = "release.tif"', 'polygon = "far.geojson"'),
        ["release.polygon", "outside the DEM"],
    ),
    "negative_raster": (
        CONFIG.replace('mask = "release.tif"\nthickness = "1 m"', 'thickness = "negative.tif"'),
        ["release.thickness", "negative thickness"],
    ),
}


def _bad_inputs(folder):
    write_inputs(folder)
    (folder / "junk.tif").write_bytes(b"not a raster at all")
    g = tiny_grid()
    geo = GeoReference.from_grid(g, crs="EPSG:32613", nodata=255, dtype="uint8")
    write_geotiff(g, np.ones(g.number_of_nodes, np.uint8), folder / "r13.tif", geo)
    ring = [[0, 0], [10, 0], [10, 10], [0, 0]]
    (folder / "far.geojson").write_text(json.dumps({"type": "Polygon", "coordinates": [ring]}))


@pytest.mark.parametrize("command", ["run", "validate"])
@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_configs(tmp_path, capsys, command, case):
    _bad_inputs(tmp_path)
    text, fragments = BAD_CONFIGS[case]
    cfg = write_config(tmp_path, text, name=f"{case}.toml")
    out = tmp_path / "out"
    argv = [command, cfg] + (["--out", out] if command == "run" else [])
    rc, stdout, err = _main(capsys, *argv)
    _assert_input_error(rc, err, f"{case}.toml", *fragments)
    assert stdout == ""
    _nothing_written(tmp_path, out)


_TWO_LAYER = CONFIG.replace("dewatering = false", "dewatering = true").replace(
    'closure = "previous"', 'closure = "two_layer"'
)
#: configs the schema alone once let through but ``geoflow run`` refused (issue 16)
REFUSED_BY_RUN = {
    "explicit_scheme": (
        CONFIG.replace("[numerics]\n", '[numerics]\nconsolidation_scheme = "explicit"\n'),
        ["numerics.consolidation_scheme", "'implicit', 'trbdf2', 'backward_euler', 'ftcs'"],
    ),
    "zero_min_porosity": (
        _TWO_LAYER.replace("min_porosity = 0.2", "min_porosity = 0"),
        ["material.min_porosity", "must be > 0 with model.dewatering = true"],
    ),
    "cv_and_k": (
        CONFIG.replace("consolidation = false", "consolidation = true").replace(
            "[material]\n", '[material]\npermeability = "1 mm/s"\nconsolidation_coefficient = 1\n'
        ),
        ["material.consolidation_coefficient", "PoreConsolidation rejected the parameters",
         "give one of them, not both"],
    ),
    "snapshot_field": (
        CONFIG + '\n[output]\nsnapshot_fields = ["debris_flow__depth", "no_such_field"]\n',
        ["output.snapshot_fields", "no node field 'no_such_field'"],
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(REFUSED_BY_RUN))
def test_validate_refuses_what_run_refuses(tmp_path, capsys, case):
    """validate builds the components: the same one-line error as run, nothing written."""
    text, fragments = REFUSED_BY_RUN[case]
    cfg = write_config(tmp_path, text, name=f"{case}.toml")
    errors = []
    for argv in (["validate", cfg], ["run", cfg, "--out", tmp_path / "out"]):
        rc, stdout, err = _main(capsys, *argv)
        _assert_input_error(rc, err, f"{case}.toml", *fragments)
        assert stdout == ""
        errors.append(err)
    assert errors[0] == errors[1]
    _nothing_written(tmp_path, tmp_path / "out")


def test_validate_default_min_porosity_builds_dewatering(tmp_path, capsys):
    """With dewatering on and no min_porosity the default builds (it was 0, which cannot)."""
    text = _TWO_LAYER.replace("min_porosity = 0.2\n", "").replace(
        "solid_volume_fraction = 0.6", "solid_volume_fraction = 0.5"
    )
    rc, out, err = _main(capsys, "validate", write_config(tmp_path, text))
    assert rc == 0, err
    assert "components: SPHTwoPhaseFlow, Dewatering" in out


def test_console_script_one_line_no_traceback(tmp_path):
    """The installed entry point: exit 2, one line; --debug shows the traceback."""
    cfg = write_config(tmp_path, CONFIG.replace('"15 deg"', '"15 m"'))
    cmd = [sys.executable, "-m", "landlab_geoflow.cli", "validate", str(cfg)]
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "material.basal_friction_angle" in p.stderr
    p = subprocess.run(cmd + ["--debug"], capture_output=True, text=True, env=env, timeout=120)
    assert p.returncode != 0 and "Traceback" in p.stderr and "ConfigError" in p.stderr


def test_usage_error_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["frobnicate"])
    assert e.value.code == 2


# ------------------------------------------------------------------- interruption
def test_interrupt_while_writing_leaves_nothing(tmp_path, capsys, monkeypatch):
    from landlab_geoflow import run_folder

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_folder, "write_map", boom)  # after the GeoTIFFs and the netCDF
    cfg = write_config(tmp_path, CONFIG.replace('end_time = "3 s"', 'end_time = "1 s"').replace(
        'output_times = [0, "1.5 s", "3 s"]', "output_times = [0, 1]"))  # fmt: skip
    out = tmp_path / "out"
    rc, stdout, err = _main(capsys, "run", cfg, "--out", out)
    assert rc == 130
    assert "interrupted" in err and "Traceback" not in err
    _nothing_written(tmp_path, out)


def test_interrupt_during_run_leaves_nothing(tmp_path, capsys, monkeypatch):
    from landlab_geoflow import driver

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(driver.CoupledLoop, "run", boom)
    out = tmp_path / "out"
    rc, _, err = _main(capsys, "run", write_config(tmp_path), "--out", out)
    assert rc == 130
    _nothing_written(tmp_path, out)


def test_internal_error_exit_1(tmp_path, capsys, monkeypatch):
    from landlab_geoflow import run_folder

    def boom(*a, **k):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(run_folder, "write_map", boom)
    cfg = write_config(tmp_path, CONFIG.replace('end_time = "3 s"', 'end_time = "1 s"').replace(
        'output_times = [0, "1.5 s", "3 s"]', "output_times = [0, 1]"))  # fmt: skip
    out = tmp_path / "out"
    rc, _, err = _main(capsys, "run", cfg, "--out", out)
    assert rc == 1 and "disk on fire" in err and err.count("\n") == 1
    _nothing_written(tmp_path, out)


def test_docs_list_every_config_key(repo_root):
    from landlab_geoflow.config import SCHEMA

    text = (repo_root / "docs" / "cli.md").read_text()
    for section, keys in SCHEMA.items():
        if section:
            assert f"### `[{section}]`" in text, section
        for key in keys:
            assert f"| `{key}` |" in text, f"{section}.{key} missing from docs/cli.md"


def test_run_with_screen(tmp_path, capsys):
    write_inputs(tmp_path)
    g = tiny_grid()
    geo = GeoReference.from_grid(g, crs="EPSG:32614", nodata=255, dtype="uint8")
    screen = ((g.x_of_node - g.x_of_node.min()) > 20.0).astype(np.uint8)
    write_geotiff(g, screen, tmp_path / "screen.tif", geo, dtype="uint8")
    cfg = write_config(
        tmp_path, CONFIG + '\n[screen]\nmask = "screen.tif"\npermeability = "1 cm/s"\n'
    )
    rc, _, err = _main(capsys, "run", cfg, "--out", tmp_path / "o")
    assert rc == 0, err
    doc = json.loads((tmp_path / "o" / "run.json").read_text())
    assert "screen_mask" in doc["inputs"]
    assert doc["config"]["screen"]["permeability"] == pytest.approx(0.01)
    assert doc["results"]["drained_water_volume_m3"] >= 0.0


def test_threads_option_is_validated_and_recorded(tmp_path, capsys):
    import numba

    from landlab_geoflow.threads import max_threads

    assert (
        cli.main(["run", "--case", "popocatepetl", "--threads", "0", "--out", str(tmp_path)]) == 2
    )
    assert "--threads" in capsys.readouterr().err
    too_many = str(max_threads() + 1)
    assert cli.main(["run", "--case", "popocatepetl", "--threads", too_many,
                 "--out", str(tmp_path)]) == 2  # fmt: skip
    before = numba.get_num_threads()
    from landlab_geoflow.cases.popocatepetl import popocatepetl_config
    from landlab_geoflow.model_setup import run_config

    cfg = popocatepetl_config({"numerics.particle_spacing": "60 m", "run.end_time": "2 s",
                               "run.stop": "end_time", "run.output_times": ["0 s"]})  # fmt: skip
    r = run_config(cfg, threads=1)
    assert r.summary["threads"] == 1
    assert numba.get_num_threads() == before  # restored after the run
