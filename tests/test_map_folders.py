"""The library's map runs without ``out`` write a ``runs/`` folder that appears complete or not at
all (RunDir), as the scripts' folders do; robot iiwa7 (the paper's G)."""

from __future__ import annotations

import pytest

from cobot_drill.analysis import MapGrid, load_analysis_config
from cobot_drill.report import maps

GRID = MapGrid(n_m=4, n_b=4)


@pytest.mark.parametrize(
    ("run", "plot", "record"),
    [
        (maps.run_stability_map, "plot_stability", "stability_map.json"),
        (maps.run_transparency_map, "plot_transparency", "transparency_map.json"),
    ],
)
def test_map_without_out_is_published_or_left_out(tmp_path, monkeypatch, run, plot, record):
    monkeypatch.setenv("COBOT_DRILL_RUNS", str(tmp_path / "runs"))
    plant, config = maps.resolve_plant("iiwa7", "paper"), load_analysis_config()
    done = run(plant, 17000.0, GRID, config)
    assert done.parent == tmp_path / "runs" and (done / record).is_file()
    assert [p.name for p in (tmp_path / "runs").iterdir()] == [done.name]

    def cut(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(maps, plot, cut)
    with pytest.raises(KeyboardInterrupt):
        run(plant, 17000.0, GRID, config)
    assert [p.name for p in (tmp_path / "runs").iterdir()] == [done.name]
