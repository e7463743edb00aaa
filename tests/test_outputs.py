"""cobot_drill.run.outputs: run folders claimed exclusively, written atomically, published whole;
and two processes on one output folder (the scripts, end to end)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cobot_drill.run import interrupts, outputs
from cobot_drill.run.interrupts import Interrupted
from cobot_drill.run.mujoco_log import MUJOCO_LOG
from cobot_drill.run.outputs import (
    OutputError,
    PublishError,
    RunDir,
    atomic_path,
    check_output_folder,
    new_run_dir,
    partial_name,
    rename_noreplace,
    to_jsonable,
    write_json,
)
from conftest import HANG_GUARD_S

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _no_interrupt():
    interrupts.reset_interrupt()
    yield
    interrupts.reset_interrupt()


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_run_folder_appears_only_when_published(tmp_path):
    with RunDir.create("x", root=tmp_path) as run:
        assert run.path == partial_name(run.final) and run.path.is_dir()
        assert not run.final.exists()  # readers see nothing under the final name yet
        run.write_json("a/b.json", {"v": np.float64(1.5), "nan": float("nan")})
        run.write_text("c.txt", "hi")
        with run.path_for("d.npz") as tmp:
            np.savez(tmp, x=np.arange(3))
        assert run.publish() == run.final
    assert run.published and run.path == run.final
    assert sorted(p.name for p in run.final.iterdir()) == ["a", "c.txt", "d.npz"]
    assert json.loads((run.final / "a" / "b.json").read_text()) == {"v": 1.5, "nan": None}
    assert np.load(run.final / "d.npz")["x"].tolist() == [0, 1, 2]
    assert _hidden(tmp_path) == []  # no claim, no temporary file left


def test_failure_or_missing_publish_removes_everything(tmp_path):
    out = tmp_path / "deep" / "er" / "out"
    with pytest.raises(RuntimeError, match="boom"):
        with RunDir.create("x", out) as run:
            run.write_text("half.txt", "...")
            raise RuntimeError("boom")
    assert not (tmp_path / "deep").exists()  # the parents it created went too
    with RunDir.create("x", root=tmp_path) as run:
        run.write_text("never.txt", "published")
    assert list(tmp_path.iterdir()) == []
    assert run.final in outputs.take_discarded()[0]


def test_an_interrupted_run_is_never_published(tmp_path):
    with pytest.raises(Interrupted):
        with RunDir.create("x", root=tmp_path) as run:
            run.write_text("a.txt", "a")
            interrupts.request_interrupt(2)  # the KeyboardInterrupt itself was swallowed somewhere
            run.publish()
    assert list(tmp_path.iterdir()) == []


def test_two_runs_never_share_a_folder(tmp_path):
    out = tmp_path / "out"
    with RunDir.create("x", out) as first:
        with pytest.raises(OutputError, match=r"is being written by another run \(\.out\.partial"):
            RunDir.create("x", out)
        a = RunDir.create("x", root=tmp_path)
        b = RunDir.create("x", root=tmp_path)  # same second, same prefix: the next name
        assert a.final != b.final and b.final.name == a.final.name + "_1"
        a.discard()
        b.discard()
        first.write_text("result.txt", "first")
        first.publish()
    with pytest.raises(OutputError, match="already exists and is not empty"):
        RunDir.create("x", out)


def test_publish_fails_if_the_name_appeared_meanwhile(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(PublishError, match="during the run; nothing published"):
        with RunDir.create("x", out) as run:
            out.mkdir()
            (out / "intruder.txt").write_text("x")
            run.publish()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # the intruder's, untouched
    # An automatic name takes the next free one instead.
    with RunDir.create("x", root=tmp_path / "runs") as run:
        run.final.mkdir()
        final = run.publish()
    assert final.name.endswith("_1") and final.is_dir()


def test_an_existing_empty_out_folder_is_used(tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    with RunDir.create("x", out) as run:
        run.write_text("a.txt", "a")
        run.publish()
    assert (out / "a.txt").read_text() == "a"


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda p: p / "f", "is a file, not a folder"),
        (lambda p: p / "f" / "sub", r"cannot create it, .*f is a file"),
        (lambda p: Path("/proc/x"), "cannot create a folder in /proc"),
        (lambda p: p / "full", "already exists and is not empty"),
        (lambda p: "", "--out is empty"),
    ],
)
def test_unusable_output_folders_are_named_before_any_work(tmp_path, make, match):
    (tmp_path / "f").write_text("a file")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("earlier result")
    target = make(tmp_path)
    with pytest.raises(OutputError, match=match):
        check_output_folder(target)
    with pytest.raises(OutputError, match=match):
        RunDir.create("x", target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f", "full"]


def test_read_only_parent(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root may write into a read-only folder")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(OutputError, match="cannot create a folder in"):
            check_output_folder(ro / "out")
    finally:
        ro.chmod(0o700)


def test_atomic_path_leaves_old_file_or_whole_new_one(tmp_path):
    target = tmp_path / "a.json"
    write_json(target, {"v": 1})
    with pytest.raises(ValueError, match="half"):
        with atomic_path(target) as tmp:
            tmp.write_text('{"v": 2, "trun')
            raise ValueError("half written")
    assert json.loads(target.read_text()) == {"v": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".json" and tmp.name.startswith(".a.tmp-")
        tmp.write_text('{"v": 2}')
    assert json.loads(target.read_text()) == {"v": 2}


def test_rename_noreplace(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    with pytest.raises(FileExistsError):
        rename_noreplace(tmp_path / "a", tmp_path / "b")  # even onto an empty folder
    rename_noreplace(tmp_path / "a", tmp_path / "c")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b", "c"]


def test_relative_names_only(tmp_path):
    with RunDir.create("x", root=tmp_path) as run:
        for bad in ("/etc/passwd", "../escape.txt", ""):
            with pytest.raises(OutputError, match="relative path inside it"):
                run.write_text(bad, "x")


def test_mujoco_log_goes_into_the_run_folder(tmp_path, monkeypatch):
    """MuJoCo writes MUJOCO_LOG.TXT into the working directory; during a run, into its folder."""
    monkeypatch.chdir(tmp_path)
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    before = mujoco.MjLogConfig.get().logfile  # the test session's (conftest.mujoco_log)
    with RunDir.create("x", root=tmp_path / "runs") as run:
        data.qpos[0] = np.nan
        mujoco.mj_step(model, data)  # "Nan, Inf or huge value in QPOS"
        final = run.publish()
    assert run.mujoco_warnings >= 1
    assert "QPOS" in (final / MUJOCO_LOG).read_text()
    assert not (tmp_path / MUJOCO_LOG).exists()
    assert mujoco.MjLogConfig.get().logfile == before  # restored afterwards


def test_new_run_dir_and_to_jsonable_keep_working(tmp_path):
    assert new_run_dir("x", tmp_path / "new") == tmp_path / "new"
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "a").write_text("a")
    with pytest.raises(OutputError, match="already exists and is not empty"):
        new_run_dir("x", tmp_path / "full")
    assert to_jsonable({1: np.array([1.0, np.inf]), "b": np.bool_(True)}) == {
        "1": [1.0, None],
        "b": True,
    }


_RACER = textwrap.dedent(
    """
    import sys, time
    from cobot_drill.run.outputs import RunDir, OutputError
    out, tag = sys.argv[1], sys.argv[2]
    try:
        with RunDir.create("race", None if out == "-" else out, root=sys.argv[3]) as run:
            run.write_text("tag.txt", tag)
            time.sleep(1.0)  # both claims overlap
            print(run.publish())
    except OutputError as exc:
        print("refused:", exc)
        sys.exit(2)
    """
)


def _in_parallel(*cmds: list[str], env: dict | None = None) -> list[tuple[int, str, str]]:
    """Start every command, then wait for all: (exit status, stdout, stderr) each."""
    procs = [
        subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        for c in cmds
    ]
    out = []
    for p in procs:
        with p:
            o, e = p.communicate(timeout=HANG_GUARD_S)
        out.append((p.returncode, o, e))
    return out


def test_concurrent_processes_on_one_folder(tmp_path):
    """Two processes, one --out: one publishes, the other is refused before it writes; two
    processes with automatic names: two folders."""
    out = tmp_path / "out"
    race = [sys.executable, "-c", _RACER]
    res = _in_parallel([*race, str(out), "A", str(tmp_path)], [*race, str(out), "B", str(tmp_path)])
    assert sorted(rc for rc, _, _ in res) == [0, 2], res
    assert "is being written by another run" in next(o for rc, o, _ in res if rc == 2)
    assert (out / "tag.txt").read_text() in ("A", "B")
    runs = tmp_path / "runs"
    res = _in_parallel([*race, "-", "A", str(runs)], [*race, "-", "B", str(runs)])
    assert [rc for rc, _, _ in res] == [0, 0], res
    folders = sorted(runs.iterdir())
    assert len(folders) == 2 and not _hidden(runs)
    assert sorted((f / "tag.txt").read_text() for f in folders) == ["A", "B"]


def test_two_scripts_on_one_out(tmp_path):
    """The issue's case: two runs given the same --out never share it; both results of two runs
    with automatic names survive."""
    script = ROOT / "scripts" / "stability_map.py"
    args = ["--n-m", "6", "--n-b", "6", "--n-robust", "0", "--no-discrete"]
    env = dict(os.environ, COBOT_DRILL_RUNS=str(tmp_path / "runs"))
    out = tmp_path / "same"

    cmd = [sys.executable, str(script), *args]
    res = _in_parallel([*cmd, "--out", str(out)], [*cmd, "--out", str(out)], env=env)
    assert sorted(rc for rc, _, _ in res) == [0, 2], res
    err = next(e for rc, _, e in res if rc == 2).strip().splitlines()
    assert len(err) == 1 and ("another run" in err[0] or "not empty" in err[0]), err
    assert (out / "stability_map.json").is_file() and not _hidden(tmp_path)
    res = _in_parallel(cmd, cmd, env=env)
    assert [rc for rc, _, _ in res] == [0, 0], res
    folders = sorted((tmp_path / "runs").iterdir())
    assert len(folders) == 2 and all((f / "stability_map.json").is_file() for f in folders)
