"""The library's map runs write a folder that appears complete or not at all (RunDir), as the
scripts' folders do: without ``out`` one of ``runs/``, with ``out`` that folder unless it lies in a
run folder being written (whose publish covers it); robot iiwa7 (the paper's G)."""

from __future__ import annotations

import pytest

from cobot_drill.analysis import MapGrid, load_analysis_config
from cobot_drill.report import maps
from cobot_drill.run.outputs import RunDir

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


@pytest.mark.parametrize(
    ("run", "plot", "record"),
    [
        (maps.run_stability_map, "plot_stability", "stability_map.json"),
        (maps.run_transparency_map, "plot_transparency", "transparency_map.json"),
    ],
)
def test_map_into_own_out_is_published_or_left_out(tmp_path, monkeypatch, run, plot, record):
    plant, config = maps.resolve_plant("iiwa7", "paper"), load_analysis_config()
    own = tmp_path / "study" / "map"
    real_plot = getattr(maps, plot)

    def cut(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(maps, plot, cut)
    with pytest.raises(KeyboardInterrupt):
        run(plant, 17000.0, GRID, config, own)
    assert not (tmp_path / "study").exists()  # nothing left, not even the parent it made
    monkeypatch.setattr(maps, plot, real_plot)
    assert run(plant, 17000.0, GRID, config, own) == own and (own / record).is_file()
    assert sorted(p.name for p in (tmp_path / "study").iterdir()) == ["map"]
    with RunDir.create("outer", root=tmp_path / "runs") as outer:  # inside a run being written
        inner = outer.path / "maps" / "a"
        assert run(plant, 17000.0, GRID, config, inner) == inner and (inner / record).is_file()
