"""The README's Python example runs as written (from the repository root)."""

import re

import numpy as np


def test_readme_example_runs(repo_root, tmp_path, monkeypatch):
    text = (repo_root / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has no Python example"
    code = blocks[0].replace('"data/', f'"{repo_root}/data/')
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)
    solid, grid = ns["solid"], ns["grid"]
    assert solid.size == 1364 * 9  # 15 m nodes on a 5 m lattice
    exact = grid.at_node["debris_flow__release_solid_thickness"].sum() * grid.dx**2
    assert abs(solid.total_volume - exact) <= 1e-12 * exact
    assert np.all(ns["bed"].flag == 0)
    assert (tmp_path / "solid_depth.tif").exists()


def test_readme_commands_match_ci(repo_root):
    text = (repo_root / "README.md").read_text()
    ci = (repo_root / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert ci in text, "the README's test command must be exactly what .ci/run runs"


def test_readme_flow_example_runs(capsys):
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, flags=re.S)[1]
    ns: dict = {}
    exec(compile(code, "README.md", "exec"), ns)
    flow, grid = ns["flow"], ns["grid"]
    assert flow.elapsed_time == 10.0
    assert grid.at_node["debris_flow__maximum_depth"].max() > 0.5
    capsys.readouterr()


def test_readme_coupled_example_runs(capsys):
    """The third example continues the second: the four components in one loop."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    ns: dict = {}
    exec(compile(blocks[1] + "\n" + blocks[2], "README.md", "exec"), ns)
    flow, screen = ns["flow"], ns["screen"]
    assert flow.elapsed_time == 20.0
    released = ns["grid"].at_node["debris_flow__release_water_thickness"].sum()
    total = flow.water_volume + flow.outflow_water_volume + screen.drained_water_volume
    assert abs(total - released) <= 1e-10 * released
    capsys.readouterr()


def test_readme_map_and_entrainment_example_runs(capsys):
    """The fourth example continues the second: a friction map and entrainment."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    ns: dict = {}
    exec(compile(blocks[1] + "\n" + blocks[3], "README.md", "exec"), ns)
    ent, grid = ns["ent"], ns["grid"]
    assert ent.entrained_solid_volume > 0.0
    b = ent.budget
    assert abs(b["solid_balance"]) <= 1e-12 * b["released_solid"]
    assert grid.at_node["debris_flow__erosion_depth"].max() <= 0.5 + 1e-12
    capsys.readouterr()
