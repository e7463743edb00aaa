"""Cartesian contact episodes beside the MIMO analysis on iiwa7_physical (elastic joints under the
calibrated joint controller): the face scene rebuilt from the loader's scene spec, and the points
around the boundaries (a few at the boundary: tests/test_cartesian_poles.py; the full check: README,
"Every Cartesian direction")."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from cobot_drill import constants as C
from cobot_drill.analysis.loop import Corner
from cobot_drill.control.spec import direction_of
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.cartesian import FACE_BODY, FACE_JOINT, face_scene
from cobot_drill.experiments.episodes import EpisodeSettings
from cobot_drill.model.robots import (
    load_named_robot,
    load_robot_spec,
    mjcf_scene_spec,
    model_differences,
)
from cobot_drill.report.cartesian import sim_mimo_loop
from cobot_drill.validation.cartesian_poles import around, boundaries, run_cartesian_poles

ROBOT = "iiwa7_physical"  # elastic joints: the MIMO loop's PhysicalCartesianPlant
K_EQ, K_H = 17000.0, 401.0


@pytest.fixture(scope="module")
def physical():
    return load_named_robot(ROBOT)


def _factory(robot, settings):
    def make(q):
        return sim_mimo_loop(robot, settings.controller, K_EQ - K_H, K_H, 0.0, q0=q)

    return make


def test_the_loaders_scene_spec_compiles_to_the_pristine_scene(physical):
    """mjcf_scene_spec (the loader's variant and joint physics) compiles to the robot's pristine
    scene in every model array; the face scene adds one body and one slide joint at the end and
    moves the hand body only (to the tip)."""
    assert physical.pristine_scene is not None
    plain = mjcf_scene_spec(load_robot_spec(ROBOT))[0].compile()
    assert model_differences(plain, physical.pristine_scene) == []
    model, _ = face_scene(physical, direction_of("y"))
    p = physical.pristine_scene
    assert (model.nbody, model.njnt, model.nq) == (p.nbody + 1, p.njnt + 1, p.nq + 1)
    assert model.body(FACE_BODY).id == p.nbody and model.joint(FACE_JOINT).id == p.njnt
    hand = p.body(C.BODY_HAND).id
    moved = np.flatnonzero(np.any(model.body_pos[: p.nbody] != p.body_pos, axis=1))
    assert moved.tolist() == [hand]
    for name in ("body_mass", "jnt_stiffness", "dof_armature", "tendon_stiffness", "actuator_gear"):
        a, b = getattr(model, name), getattr(p, name)
        np.testing.assert_array_equal(a[: len(b)], b, err_msg=name)


def test_an_edited_robot_has_no_face_scene(physical):
    """A robot that no longer matches its definition's scene (here a heavier drill) is refused."""
    m = copy.deepcopy(physical.mj_model)
    m.body_mass[m.body(C.BODY_DRILL).id] += 1.0
    with pytest.raises(ConfigError, match="differs from its definition's scene in body_mass"):
        face_scene(dataclasses.replace(physical, mj_model=m), direction_of("x"))


def test_the_offsets_shrink_below_a_small_boundary():
    assert around(599.2, (-40.0, 0.0, 40.0)) == [559.2, 599.2, 639.2]
    assert around(35.6, (-40.0, 0.0, 40.0)) == [17.8, 35.6, 53.4]


@pytest.mark.slow
def test_the_boundaries_at_the_hands_corners(physical):
    """y and xyz at m = 20 kg, the corners (0, 0) and (5, 41), three b around the boundary: every
    point within the goal and both boundaries within 2 %."""
    settings = EpisodeSettings()
    cmp = run_cartesian_poles(
        _factory(physical, settings), ROBOT, ("y", "xyz"), K_EQ, (20.0,), settings,
        corners=(Corner(0.0, 0.0), Corner(5.0, 41.0)),
    )  # fmt: skip
    assert len(cmp) == 12
    assert all(c.within_goal for c in cmp), [c.as_dict() for c in cmp if not c.within_goal]
    assert all(b.within_goal for b in boundaries(cmp)), [b.as_dict() for b in boundaries(cmp)]


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="measured (validate_poles.py --axes x,y,z,xyz --robot "
    "iiwa7_physical): at m = 10 along z, corner 0/0, b = 35.1 (b_min/2, σ +1.63 1/s "
    "predicted) the episode loses contact 5.2 s after taring, before three periods "
    "of the 2.4 Hz mode are in the fit window: no σ, so no crossing, although at "
    "b_min = 70.3 σ_sim −0.0009 / σ_an −0.0006 1/s (5/192 points, 3/64 boundaries)",
)
def test_the_unstable_side_at_m_10_along_z(physical):
    """z at m = 10 kg, the corner (0, 0), three b around the boundary: all within the goal."""
    settings = EpisodeSettings()
    cmp = run_cartesian_poles(
        _factory(physical, settings), ROBOT, ("z",), K_EQ, (10.0,), settings,
        corners=(Corner(0.0, 0.0),),
    )  # fmt: skip
    assert all(c.within_goal for c in cmp) and all(b.within_goal for b in boundaries(cmp))
