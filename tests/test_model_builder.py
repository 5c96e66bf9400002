"""The one model builder: order, switches, errors, and the config path equal to a hand build."""

from __future__ import annotations

import numpy as np
import pytest
from geoflow_fixtures import CONFIG, write_config
from landlab import RasterModelGrid

from landlab_geoflow import Dewatering, PoreConsolidation, SPHTwoPhaseFlow
from landlab_geoflow.config import ConfigError, load_config
from landlab_geoflow.driver import run_coupled
from landlab_geoflow.model_builder import (
    BuildError,
    ModelParameters,
    build_components,
    build_model,
    config_key,
    model_parameters,
)
from landlab_geoflow.model_setup import prepare_inputs


def _grid():
    g = RasterModelGrid((6, 10), xy_spacing=1.0)
    g.add_field("topographic__elevation", 0.2 * (10.0 - g.x_of_node), at="node")
    hs = g.add_zeros("debris_flow__release_solid_thickness", at="node")
    hw = g.add_zeros("debris_flow__release_water_thickness", at="node")
    sel = (g.x_of_node >= 2) & (g.x_of_node <= 4) & (g.y_of_node >= 2) & (g.y_of_node <= 3)
    hs[sel], hw[sel] = 0.6, 0.4
    return g


def _state(flow):
    p, w = flow.solid_particles, flow.water_particles
    return np.concatenate([p.x, p.y, p.vx, p.vy, p.height, w.x, w.y, w.vx, w.vy, w.height])


def test_order_and_switches():
    g = _grid()
    g.add_zeros("drainage_screen__mask", at="node", dtype=np.uint8)[g.x_of_node > 6] = 1
    m = build_model(g, ModelParameters(closure={"min_porosity": 0.3}, dewatering=True,
                                       consolidation={}, screen={}))  # fmt: skip
    assert [type(c).__name__ for c in m.processes] == [
        "Dewatering", "PoreConsolidation", "DrainageScreen"]  # fmt: skip
    assert list(m.components()) == ["flow", "dewatering", "pore", "screen"]
    assert m.dewatering.min_porosity == 0.3
    m = build_model(_grid(), ModelParameters())
    assert m.processes == [] and list(m.components()) == ["flow"]


def test_closure_without_dewatering_sets_the_flow_closure():
    ref = SPHTwoPhaseFlow(_grid())
    ref.set_closure(True, 0.3, 0.1)
    m = build_model(_grid(), ModelParameters(closure={"min_porosity": 0.3,
                                                      "upper_layer_saturation": 0.1}))  # fmt: skip
    assert m.processes == []
    for flow in (ref, m.flow):
        run_coupled(flow, end_time=0.2, progress=False)
    assert np.array_equal(_state(ref), _state(m.flow))


@pytest.mark.parametrize(
    "params, part, fragment",
    [
        (ModelParameters(flow={"cfl": 2.0}), "flow", "cfl"),
        (ModelParameters(closure={"min_porosity": 0.0}, dewatering=True), "dewatering",
         "min_porosity must be in (0, 1)"),
        (ModelParameters(consolidation={"scheme": "explicit"}), "consolidation", "scheme"),
        (ModelParameters(screen={}), "screen", "missing required input field: drainage_screen"),
    ],
)  # fmt: skip
def test_refusals_name_the_part(params, part, fragment):
    with pytest.raises(BuildError) as info:
        build_model(_grid(), params)
    assert info.value.part == part and fragment in str(info.value)
    assert isinstance(info.value, ValueError)


def test_config_key_of_a_refusal():
    assert config_key("flow", "cfl must be in (0, 1], got 2.0") == "numerics.cfl"
    assert config_key("consolidation", "scheme must be one of ...") == (
        "numerics.consolidation_scheme")  # fmt: skip
    assert config_key("consolidation", "n_levels must be >= 3") == "numerics.consolidation_levels"
    assert config_key("screen", "screen_permeability must be >= 0") == "screen.permeability"
    assert config_key("screen", "drainage_screen__mask: no mask") == "screen.mask"


def test_config_path_equals_a_hand_build(tmp_path):
    """build_components gives the same model as the components built by hand, to the bit."""
    text = CONFIG.replace("dewatering = false", "dewatering = true").replace(
        "consolidation = false", "consolidation = true").replace(
        'closure = "previous"', 'closure = "two_layer"')  # fmt: skip
    cfg = load_config(write_config(tmp_path, text))
    p = model_parameters(cfg)
    assert p.flow["terminal_velocity"] == 0.1 and p.flow["basal_friction_angle"] == 15.0
    assert p.closure == {"min_porosity": 0.2, "upper_layer_saturation": 0.0}
    assert p.dewatering and p.consolidation["n_levels"] == 21 and p.screen is None
    built = build_components(cfg, prepare_inputs(cfg).grid)
    g = prepare_inputs(cfg).grid
    flow = SPHTwoPhaseFlow(g, basal_friction_angle=15.0, manning_n=0.02, terminal_velocity=0.1,
                           particle_spacing=2.0)  # fmt: skip
    hand = [Dewatering(g, flow=flow, min_porosity=0.2), PoreConsolidation(g, flow=flow)]
    assert list(built) == ["flow", "dewatering", "pore"]
    run_coupled(built["flow"], [built["dewatering"], built["pore"]], end_time=1.0, progress=False)
    run_coupled(flow, hand, end_time=1.0, progress=False)
    assert np.array_equal(_state(built["flow"]), _state(flow))
    at_b, at_h = built["flow"].grid.at_node, g.at_node
    for name in ("debris_flow__depth", "debris_flow__pore_pressure_ratio"):
        assert np.array_equal(at_b[name], at_h[name], equal_nan=True), name


def test_config_refusal_names_the_key(tmp_path):
    text = CONFIG.replace("consolidation = false", "consolidation = true").replace(
        "[material]\n", '[material]\npermeability = "1 mm/s"\nconsolidation_coefficient = 0.1\n'
    )
    cfg = load_config(write_config(tmp_path, text))
    with pytest.raises(ConfigError) as info:
        build_components(cfg, prepare_inputs(cfg).grid)
    msg = str(info.value)
    assert (
        ": material.consolidation_coefficient: PoreConsolidation rejected the parameters: " in msg
    )
    assert "give one of them, not both" in msg
