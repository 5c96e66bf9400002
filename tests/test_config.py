"""Config loading: units, ranges, unknown keys, release modes, input checks."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from geoflow_fixtures import CONFIG, DX, X0, Y0, tiny_grid, write_config, write_inputs

from landlab_geoflow.config import ConfigError, load_config, output_times, parse_quantity
from landlab_geoflow.model_setup import points_in_polygons, prepare_inputs, runout_distance
from landlab_geoflow.terrain_io import GeoReference, write_geotiff


def _cfg(tmp_path, text=CONFIG):
    return write_config(tmp_path, text)


def _replace(old, new, text=CONFIG):
    assert old in text, old
    return text.replace(old, new)


def _error(tmp_path, text, deep=False):
    path = _cfg(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        cfg = load_config(path)
        if deep:
            prepare_inputs(cfg)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(str(path.resolve()) + ": ")
    return msg


@pytest.mark.parametrize(
    "value, dim, expected",
    [
        ("15 mm/s", "velocity", 0.015),
        ("11 deg", "angle", 11.0),
        ("1e7 Pa", "pressure", 1e7),
        ("10 min", "time", 600.0),
        ("2.5 MPa", "pressure", 2.5e6),
        ("1 g/cm3", "density", 1000.0),
        ("0.015 s/m^(1/3)", "manning", 0.015),
        ("50 cm", "length", 0.5),
        ("92000 m3", "volume", 92000.0),
        (3, "time", 3.0),
        ("4", "length", 4.0),
        (f"{math.pi} rad", "angle", 180.0),
    ],
)
def test_parse_quantity(value, dim, expected):
    assert parse_quantity(value, dim) == pytest.approx(expected)


@pytest.mark.parametrize("value", ["5 m", "1 Pa", "fast", "3 parsecs", True])
def test_parse_quantity_rejects(value):
    with pytest.raises(ValueError):
        parse_quantity(value, "velocity")


def test_resolved_config(tmp_path):
    cfg = load_config(_cfg(tmp_path))
    assert cfg.name == "tiny"
    assert cfg.get("material.terminal_velocity") == 0.1
    assert cfg.get("material.basal_friction_angle") == 15.0
    assert cfg.get("dem.path") == (tmp_path / "dem.tif").resolve()
    assert cfg.get("material.solid_density") == 2400.0  # default filled in
    assert output_times(cfg) == [0.0, 1.5, 3.0]
    d = cfg.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert d["dem"]["path"] == str((tmp_path / "dem.tif").resolve())


def test_unknown_key_suggests_closest(tmp_path):
    msg = _error(tmp_path, _replace("basal_friction_angle", "basal_frction_angle"))
    assert "material.basal_frction_angle: unknown key; did you mean 'basal_friction_angle'?" in msg


def test_key_in_wrong_section(tmp_path):
    msg = _error(tmp_path, _replace("[numerics]\n", "[numerics]\nmanning_n = 0.01\n"))
    assert "numerics.manning_n: unknown key; it belongs in [material]" in msg


def test_unknown_section(tmp_path):
    msg = _error(tmp_path, CONFIG + "\n[materials]\nx = 1\n")
    assert "materials: unknown section; did you mean [material]?" in msg


@pytest.mark.parametrize(
    "old, new, key, why",
    [
        ('terminal_velocity = "0.1 m/s"', 'terminal_velocity = "5 m"', "material.terminal_velocity",
         "not a velocity"),
        ('basal_friction_angle = "15 deg"', "basal_friction_angle = 95",
         "material.basal_friction_angle", "out of range"),
        ('basal_friction_angle = "15 deg"', 'basal_friction_angle = "15 kPa"',
         "material.basal_friction_angle", "not an angle"),
        ("manning_n = 0.02", 'manning_n = "0.02 m/s"', "material.manning_n", "not a manning"),
        ("min_porosity = 0.2", "min_porosity = 1.2", "material.min_porosity", "out of range"),
        ("[material]\n", "[material]\ninitial_pore_pressure_ratio = 1.5\n",
         "material.initial_pore_pressure_ratio", "out of range"),
        ("[material]\n", "[material]\nsolid_density = 900\n", "material.solid_density",
         "must exceed material.water_density"),
        ("[material]\n", "[material]\nwater_density = -1\n", "material.water_density",
         "out of range"),
        ('end_time = "3 s"', "end_time = 0", "run.end_time", "out of range"),
        ('end_time = "3 s"', "end_time = true", "run.end_time", "expected a number"),
        ('end_time = "3 s"', 'end_time = "3 m"', "run.end_time", "not a time"),
        ('output_times = [0, "1.5 s", "3 s"]', 'output_times = [0, "1 min"]', "run.output_times",
         "must not exceed"),
        ('output_times = [0, "1.5 s", "3 s"]', 'output_times = [0, "1 kg"]', "run.output_times[1]",
         "unit"),
        ('thickness = "1 m"', 'thickness = "-1 m"', "release.thickness", "out of range"),
        ("solid_volume_fraction = 0.6", "solid_volume_fraction = 1.6",
         "release.solid_volume_fraction", "out of range"),
        ('closure = "previous"', 'closure = "two_layers"', "model.closure", "did you mean"),
        ("dewatering = false", "dewatering = true", "model.closure", "two_layer"),
        ("dewatering = false", "dewatering = 1", "model.dewatering", "true or false"),
        ('path = "dem.tif"', 'path = "nope.tif"', "dem.path", "file not found"),
        ('mask = "release.tif"', 'mask = "nope.tif"', "release.mask", "file not found"),
        ('thickness = "1 m"\n', "", "release.thickness", "required"),
        ('[dem]\npath = "dem.tif"\n', "", "dem.path", "required key missing"),
        ('mask = "release.tif"', 'mask = "release.tif"\npolygon = "release.geojson"',
         "release.polygon", "either"),
    ],
)  # fmt: skip
def test_bad_values(tmp_path, old, new, key, why):
    msg = _error(tmp_path, _replace(old, new))
    assert f": {key}: " in msg
    assert why in msg


def test_min_porosity_below_initial(tmp_path):
    text = _replace("min_porosity = 0.2", "min_porosity = 0.45")
    text = _replace('closure = "previous"', 'closure = "two_layer"', text)
    msg = _error(tmp_path, text)
    assert "material.min_porosity: must be below the initial porosity 0.4" in msg


def test_zero_min_porosity_refused_with_dewatering(tmp_path):
    text = _replace("min_porosity = 0.2", "min_porosity = 0")
    text = _replace('closure = "previous"', 'closure = "two_layer"', text)
    assert load_config(_cfg(tmp_path, text)).get("material.min_porosity") == 0.0  # no Dewatering
    msg = _error(tmp_path, _replace("dewatering = false", "dewatering = true", text))
    assert "material.min_porosity: must be > 0 with model.dewatering = true" in msg


def test_min_porosity_default_is_dewaterings(tmp_path):
    cfg = load_config(_cfg(tmp_path, _replace("min_porosity = 0.2\n", "")))
    assert cfg.get("material.min_porosity") == 0.4


@pytest.mark.parametrize("scheme", ["implicit", "trbdf2", "backward_euler", "ftcs", "explicit"])
def test_consolidation_schemes(tmp_path, scheme):
    text = _replace("[numerics]\n", f'[numerics]\nconsolidation_scheme = "{scheme}"\n')
    if scheme == "explicit":  # once accepted here, always refused by PoreConsolidation
        assert "numerics.consolidation_scheme: must be one of" in _error(tmp_path, text)
    else:
        assert load_config(_cfg(tmp_path, text)).get("numerics.consolidation_scheme") == scheme


def test_not_toml_and_missing(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[dem\npath = 1\n")
    with pytest.raises(ConfigError, match=r"bad.toml: not valid TOML"):
        load_config(p)
    with pytest.raises(ConfigError, match=r"missing.toml: config file not found"):
        load_config(tmp_path / "missing.toml")
    (tmp_path / "binary.toml").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ConfigError, match=r"binary.toml: cannot read config"):
        load_config(tmp_path / "binary.toml")


def test_paths_relative_to_config_folder(tmp_path, monkeypatch):
    write_inputs(tmp_path / "inputs")
    text = CONFIG.replace('"dem.tif"', '"inputs/dem.tif"').replace(
        '"release.tif"', '"inputs/release.tif"'
    )
    (tmp_path / "run.toml").write_text(text)
    monkeypatch.chdir(tmp_path / "inputs")
    cfg = load_config(tmp_path / "run.toml")
    assert cfg.get("dem.path") == (tmp_path / "inputs" / "dem.tif").resolve()


# ------------------------------------------------------------------ release modes
def _volumes(grid):
    a = grid.dx * grid.dy
    at = grid.at_node
    return (
        float(at["debris_flow__release_solid_thickness"].sum() * a),
        float(at["debris_flow__release_water_thickness"].sum() * a),
    )


def test_release_mask_thickness(tmp_path):
    inp = prepare_inputs(load_config(_cfg(tmp_path)))
    n = int(inp.release_mask.sum())
    assert n == 24
    assert _volumes(inp.grid) == pytest.approx((0.6 * n * 4.0, 0.4 * n * 4.0))
    assert set(inp.files) == {"config", "dem", "release_mask"}
    assert all(len(v["sha256"]) == 64 for v in inp.files.values())


def test_release_mask_volumes_exact(tmp_path):
    text = _replace(
        'thickness = "1 m"\nsolid_volume_fraction = 0.6',
        'solid_volume = "92 m3"\nwater_volume = 68',
    )
    inp = prepare_inputs(load_config(_cfg(tmp_path, text)))
    vs, vw = _volumes(inp.grid)
    assert vs == pytest.approx(92.0, rel=1e-12) and vw == pytest.approx(68.0, rel=1e-12)


def test_release_polygon(tmp_path):
    text = _replace('mask = "release.tif"', 'polygon = "release.geojson"')
    inp = prepare_inputs(load_config(_cfg(tmp_path, text)))
    g = inp.grid
    s, t = g.x_of_node - X0, g.y_of_node - Y0
    expected = (s > 3) & (s < 11) & (t > 5) & (t < 17)
    assert np.array_equal(inp.release_mask, expected)


def test_release_thickness_raster_and_partial_rasters(tmp_path):
    text = _replace('mask = "release.tif"\nthickness = "1 m"', 'thickness = "thick.tif"')
    inp = prepare_inputs(load_config(_cfg(tmp_path, text)))
    assert _volumes(inp.grid) == pytest.approx((0.6 * 96.0, 0.4 * 96.0))
    text = _replace(
        'mask = "release.tif"\nthickness = "1 m"\nsolid_volume_fraction = 0.6',
        'solid_thickness = "thick.tif"\nwater_thickness = "thick.tif"',
    )
    inp = prepare_inputs(
        load_config(
            _cfg(
                tmp_path,
                text,
            )
        )
    )
    assert _volumes(inp.grid) == pytest.approx((96.0, 96.0))


def test_esri_ascii_dem_with_crs(tmp_path):
    text = _replace('path = "dem.tif"', 'path = "dem.asc"\ncrs = "EPSG:32614"')
    inp = prepare_inputs(load_config(_cfg(tmp_path, text)))
    assert inp.georef.crs.to_epsg() == 32614
    assert inp.release_mask.sum() == 24


def test_bad_crs_string(tmp_path):
    text = _replace('path = "dem.tif"', 'path = "dem.tif"\ncrs = "EPSG:nonsense"')
    assert "dem.crs: not a CRS" in _error(tmp_path, text, deep=True)


# ------------------------------------------------------------------ input files
def test_unreadable_dem(tmp_path):
    write_inputs(tmp_path)
    (tmp_path / "junk.tif").write_bytes(b"this is not a GeoTIFF")
    msg = _error(tmp_path, _replace('"dem.tif"', '"junk.tif"'), deep=True)
    assert "dem.path: cannot read DEM" in msg and "junk.tif" in msg


def test_release_crs_mismatch(tmp_path):
    write_inputs(tmp_path)
    g = tiny_grid()
    geo = GeoReference.from_grid(g, crs="EPSG:32613", nodata=255, dtype="uint8")
    write_geotiff(g, np.ones(g.number_of_nodes, np.uint8), tmp_path / "r13.tif", geo)
    msg = _error(tmp_path, _replace('"release.tif"', '"r13.tif"'), deep=True)
    assert "release.mask: CRS of r13.tif (EPSG:32613) differs from the DEM's (EPSG:32614)" in msg


def test_polygon_crs_mismatch(tmp_path):
    write_inputs(tmp_path)
    doc = json.loads((tmp_path / "release.geojson").read_text())
    doc["crs"] = {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::4326"}}
    (tmp_path / "p.geojson").write_text(json.dumps(doc))
    text = _replace('mask = "release.tif"', 'polygon = "p.geojson"')
    msg = _error(tmp_path, text, deep=True)
    assert "release.polygon: CRS of p.geojson (EPSG:4326) differs" in msg


def test_raster_extent_mismatch(tmp_path):
    write_inputs(tmp_path)
    from landlab import RasterModelGrid

    g = RasterModelGrid((5, 5), xy_spacing=DX, xy_of_lower_left=(X0, Y0))
    geo = GeoReference.from_grid(g, crs="EPSG:32614", nodata=255, dtype="uint8")
    write_geotiff(g, np.ones(25, np.uint8), tmp_path / "small.tif", geo)
    msg = _error(tmp_path, _replace('"release.tif"', '"small.tif"'), deep=True)
    assert "release.mask: not on the DEM's grid" in msg


def test_release_outside_dem(tmp_path):
    write_inputs(tmp_path)
    ring = [[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]]
    (tmp_path / "far.geojson").write_text(json.dumps({"type": "Polygon", "coordinates": [ring]}))
    text = _replace('mask = "release.tif"', 'polygon = "far.geojson"')
    msg = _error(tmp_path, text, deep=True)
    assert "release.polygon: the release lies outside the DEM" in msg


def test_release_on_nodata(tmp_path):
    write_inputs(tmp_path)
    g = tiny_grid()
    z = g.at_node["topographic__elevation"].copy()
    s = g.x_of_node - X0
    z[s <= 12.0] = -9999.0
    geo = GeoReference.from_grid(g, crs="EPSG:32614", nodata=-9999.0)
    write_geotiff(g, z, tmp_path / "holey.tif", geo, mask_closed=False)
    msg = _error(tmp_path, _replace('"dem.tif"', '"holey.tif"'), deep=True)
    assert "release.mask: the release lies entirely on DEM nodata" in msg
    text = _replace('"dem.tif"', '"holey.tif"', _replace(
        'mask = "release.tif"\nthickness = "1 m"', 'thickness = "thick.tif"'))  # fmt: skip
    assert "release.thickness: the release is entirely on DEM nodata" in _error(
        tmp_path, text, deep=True
    )


def test_negative_thickness_raster(tmp_path):
    text = _replace('mask = "release.tif"\nthickness = "1 m"', 'thickness = "negative.tif"')
    msg = _error(tmp_path, text, deep=True)
    assert "release.thickness: negative thickness in negative.tif (min -1 m)" in msg


def test_screen_crs_mismatch(tmp_path):
    write_inputs(tmp_path)
    g = tiny_grid()
    geo = GeoReference.from_grid(g, crs="EPSG:32613", nodata=255, dtype="uint8")
    write_geotiff(g, np.ones(g.number_of_nodes, np.uint8), tmp_path / "s13.tif", geo)
    msg = _error(tmp_path, CONFIG + '\n[screen]\nmask = "s13.tif"\n', deep=True)
    assert "screen.mask: CRS of s13.tif (EPSG:32613) differs" in msg


# ------------------------------------------------------------------ geometry helpers
def test_points_in_multipolygon_with_hole():
    outer = [[0, 0], [10, 0], [10, 10], [0, 10]]
    hole = [[4, 4], [6, 4], [6, 6], [4, 6]]
    other = [[20, 0], [22, 0], [22, 2]]
    inside = points_in_polygons([1, 5, 21.5, 15], [1, 5, 0.5, 5], [[outer, hole], [other]])
    assert inside.tolist() == [True, False, True, False]


def test_runout_along_thalweg_and_from_release():
    from landlab import RasterModelGrid

    g = RasterModelGrid((3, 10), xy_spacing=10.0)
    release = np.zeros(30, bool)
    release[[10, 11]] = True
    depth = np.zeros(30)
    depth[10:17] = 1.0
    depth[20] = 0.05  # below the threshold
    assert runout_distance(g, depth, release, 0.1) == 50.0
    thalweg = np.array([[0.0, 10.0, 100.0], [50.0, 10.0, 150.0], [90.0, 10.0, 190.0]])
    assert runout_distance(g, depth, release, 0.1, thalweg) == pytest.approx(60.0)
    assert runout_distance(g, np.zeros(30), release, 0.1) == 0.0
