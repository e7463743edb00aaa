"""The sensitivity of b_min to the joints' physics (issue 14, item 4): the variants and the
study's rows are the analysis of the changed robot."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cobot_drill.identification import sensitivity as S
from cobot_drill.identification.plant import episode_loop_at, tool_mass_beyond_sensor
from cobot_drill.model.robots import build_robot, load_robot_spec


@pytest.fixture(scope="module")
def spec():
    return load_robot_spec("iiwa7_physical")


def test_stiffness_variant_keeps_the_damping_ratio(spec):
    v = S.stiffness_variant(spec, 2.0)
    np.testing.assert_allclose(v.physics.stiffness_N_m_per_rad,
                               2.0 * np.array(spec.physics.stiffness_N_m_per_rad))  # fmt: skip
    np.testing.assert_allclose(
        v.physics.damping_N_m_s_per_rad,
        math.sqrt(2.0) * np.array(spec.physics.damping_N_m_s_per_rad),
    )
    assert v.physics.coulomb_N_m == spec.physics.coulomb_N_m


def test_tool_variant_changes_the_simulation_and_the_controller(spec):
    r = build_robot(S.tool_variant(spec, 1.0))
    assert tool_mass_beyond_sensor(r) == pytest.approx(3.15)
    r0 = build_robot(spec)
    assert r.pin_model.inertias[7].mass - r0.pin_model.inertias[7].mass == pytest.approx(1.0)


def test_rows_are_the_changed_robots_analysis(spec):
    ideal = dataclasses.replace(spec, physics=None)
    row = S.b_min_row(ideal)
    loop = episode_loop_at(build_robot(ideal), k_eq=17000.0)
    for m in S.MASSES_KG:
        for c in S.CORNERS:
            assert row[S.study_key(m, c)] == pytest.approx(loop.lowest_stable_b(m, (c,), 17000.0))
    assert 500.0 < row[S.study_key(20.0, S.CORNERS[0])] < 700.0  # iiwa7's 599


def test_damping_variant_scales_the_damping_only(spec):
    v = S.damping_variant(spec, 3.0)
    assert np.allclose(v.physics.damping_N_m_s_per_rad,
                       3.0 * np.array(spec.physics.damping_N_m_s_per_rad))  # fmt: skip
    assert np.array_equal(v.physics.stiffness_N_m_per_rad, spec.physics.stiffness_N_m_per_rad)


def test_the_table_lists_every_variant():
    rows = {S.study_key(m, c): 1.0 for m in S.MASSES_KG for c in S.CORNERS}
    sens = S.Sensitivity("x", ((1.0, 5000.0, rows),), ((0.0, 2.15, rows),), ((0.0, 2.15, rows),),
                         (("sourced values", rows),), (("stiff", rows),))  # fmt: skip
    table = S.sensitivity_table(sens)
    assert table.count("\n") == 1 + 5 and "K x1 (J2 5000" in table
    assert sens.to_dict()["stiffness"][0]["b_min"] == rows


def test_quick_study_has_the_sourced_and_ideal_rows_only():
    sens = S.run_sensitivity(scales=(1.0,), tool_extra_kg=(0.0,), assumptions=False,
                             damping_scales=(1.0,))  # fmt: skip
    assert [lab for lab, _ in sens.assumptions] == ["sourced values",
                                                    "ideal joints (today's default)"]  # fmt: skip
    assert sens.servo == ()
    assert sens.stiffness[0][2] == sens.assumptions[0][1] == sens.tool[0][2]
    assert sens.damping[0][2] == sens.assumptions[0][1]  # D x1 is the sourced robot
    header, rows = S.sensitivity_rows(sens)
    assert header[0] == "variant" and len(header) == 5 and len(rows) == 6
    assert rows[-1][1] == f"{sens.assumptions[1][1][header[1]]:.0f}"


def test_a_missing_b_min_is_named_not_nan():
    rows = {S.study_key(m, c): math.nan for m in S.MASSES_KG for c in S.CORNERS}
    sens = S.Sensitivity("x", (), (), (), (("sourced values", rows),), ())
    assert S.sensitivity_rows(sens)[1][0][1] == "none ≤ 5000"


@pytest.mark.slow
def test_write_sensitivity_writes_its_files(tmp_path):
    sens = S.run_sensitivity()
    S.write_sensitivity(sens, tmp_path)
    for name in ("sensitivity.json", "sensitivity.png", "sensitivity.md"):
        assert (tmp_path / name).is_file()
    assert len(sens.stiffness) == len(S.STIFFNESS_SCALES)
