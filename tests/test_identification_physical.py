"""Identification that measures the arm (issues 14, 24): with elastic joints under their
calibrated controller the sweep of the reported position (the link through the torque sensor)
reproduces the paper's T_i at θ_nom, and the hand, a heavier tool or another pose change what it
measures; the amplitude planner foresees the joints' resonances."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.identification import SweepConfig, identify, tf21_response
from cobot_drill.identification.sweep import SweepRig, torque_budget
from cobot_drill.model.robots import load_named_robot
from conftest import PAPER_T

DENSE = np.geomspace(0.01, 20.0, 300)


@pytest.fixture(scope="module")
def phys():
    return load_named_robot("iiwa7_physical")


@pytest.fixture(scope="module")
def dyn():
    return load_joint_dynamics()


def _dev(H, H_ref):
    r = H / H_ref
    return (float(np.max(np.abs(20 * np.log10(np.abs(r))))),
            float(np.max(np.abs(np.degrees(np.angle(r))))))  # fmt: skip


def test_fast_physical_identification_matches_the_paper(phys, dyn):
    """CI variant (the slow test: the full sweep): 6 stepped sines 2-20 Hz, J2 and J4, through
    the links' resonances (issue 24's tolerance, met since the jerk feed-forward; before: J2
    0.29 dB / 6.96 deg)."""
    cfg = SweepConfig(joints=(2, 4), fmin=2.0, fmax=20.0, nfreq=6, multisine_below_hz=0.0,
                      workers=1)  # fmt: skip
    ident = identify(phys, dyn, cfg)
    for j in (2, 4):
        frf = ident.sweep.frf[j]
        assert not frf.flagged.any()
        db, deg = _dev(frf.H, tf21_response(np.array(PAPER_T[j]), frf.freqs_hz))
        assert db <= 0.5 and deg <= 3.0, (j, db, deg)
        # What is reported is the link (through the torque sensor, docs/robot.md).
        db_l, _ = _dev(frf.H_link, frf.H)
        assert db_l < 1e-9


def test_the_hand_changes_what_the_sweep_measures(phys, dyn):
    """A 5 kg hand the controller's model does not know loads the motors through the springs:
    T2 moves by decibels around the link's resonance (with ideal joints: a fraction of one)."""
    cfg = SweepConfig(joints=(2,), fmin=2.5, fmax=6.0, nfreq=4, multisine_below_hz=0.0,
                      workers=1)  # fmt: skip
    base = identify(phys, dyn, cfg).sweep.frf[2]
    hand = identify(phys, dyn, cfg, rig=SweepRig(hand_kg=5.0)).sweep.frf[2]
    db, deg = _dev(hand.H, base.H)
    assert db > 1.0 or deg > 10.0


def test_amplitude_planner_foresees_the_joints_resonance(phys, robot):
    b_rigid, b_el = torque_budget(robot, robot.q_nom), torque_budget(phys, phys.q_nom)
    w = 2 * np.pi * 1.0
    assert b_rigid.impedance(2, 1.0)[1] == pytest.approx(b_rigid.inertia[1] * w * w)
    assert np.count_nonzero(b_rigid.impedance(2, 1.0)) == 1
    # Slow: motor and link move together; at the link's resonance the springs load J2 and J4.
    assert b_el.impedance(2, 0.2)[1] == pytest.approx(b_el.inertia[1] * (2 * np.pi * 0.2) ** 2,
                                                      rel=0.05)  # fmt: skip
    z = b_el.impedance(2, 5.6)
    assert z[1] > 3 * b_el.inertia[1] * (2 * np.pi * 5.6) ** 2 and z[3] > 0


@pytest.mark.slow
def test_full_physical_sweep_matches_the_paper(phys, dyn):
    ident = identify(phys, dyn, SweepConfig())
    for j, p in PAPER_T.items():
        frf = ident.sweep.frf[j]
        assert not frf.flagged.any()
        db, deg = _dev(frf.H, tf21_response(np.array(p), frf.freqs_hz))
        assert db <= 0.5 and deg <= 3.0, (j, db, deg)
        db, deg = _dev(ident.fits[j].freqresp(DENSE), tf21_response(np.array(p), DENSE))
        assert db <= 0.5 and deg <= 3.0, (j, db, deg)


def test_payload_study_puts_each_case_beside_the_paper():
    from cobot_drill.identification.payload import payload_study, payload_table, study_to_dict

    cfg = SweepConfig(joints=(2,), fmin=2.5, fmax=8.0, nfreq=4, multisine_below_hz=0.0,
                      workers=1)  # fmt: skip
    study = payload_study("iiwa7_physical", config=cfg)
    assert list(study) == ["nominal", "hand 5 kg", "tool +2 kg"]
    nominal = study["nominal"][0]  # its tolerance: test_fast_physical_identification_...
    assert nominal.fit_link is not None and not np.isnan(nominal.max_db)
    assert study["hand 5 kg"][0].max_db > nominal.max_db
    table = payload_table(study)
    assert "paper" in table and table.count("link") == 3 and table.count("reported") == 3
    assert study_to_dict(study)["nominal"][0]["joint"] == 2


def test_case_check_is_the_worse_of_fit_and_points():
    """The issue's check: the paper's own T2 passes; the measured points' deviation or a fit 0.6 dB
    off anywhere in 0.01-20 Hz fails it."""
    from cobot_drill.identification.fit import Fit21
    from cobot_drill.identification.payload import JointCase, case_check, fit_deviation

    exact = Fit21(*PAPER_T[2], fit_percent=100.0, max_db_dev=0.0, max_deg_dev=0.0, n_points=4)
    assert fit_deviation(exact, 2) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert case_check(JointCase(2, exact, max_db=0.1, max_deg=0.2)) == pytest.approx(
        (0.1, 0.2, True)
    )
    assert case_check(JointCase(2, exact, max_db=0.6, max_deg=0.2))[2] is False
    b1, b0, a1, a0 = PAPER_T[2]
    g = 10 ** (0.6 / 20)  # 0.6 dB at every frequency
    off = Fit21(b1 * g, b0 * g, a1, a0, 100.0, 0.0, 0.0, 4)
    db, deg, ok = case_check(JointCase(2, off, max_db=0.0, max_deg=0.0))
    assert db == pytest.approx(0.6) and deg == pytest.approx(0.0, abs=1e-9) and not ok
