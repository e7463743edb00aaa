"""The design's recommendation checked in simulation: measured margins and the verdict."""

from __future__ import annotations

import dataclasses

import pytest

from cobot_drill.analysis.box import BoxPoint
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.experiments.episodes import EpisodeSettings
from cobot_drill.experiments.metrics import TrialMetrics
from cobot_drill.run.backends import LocalBackend
from cobot_drill.validation.design_check import (
    Candidate,
    DesignCheck,
    MeasuredMargin,
    _measure_margins,
    check_design,
)


def test_measured_gain_margin_of_set_ii_is_the_predicted():
    """Scaling (m, b) by 1/κ multiplies the loop gain by κ: the episodes' σ crosses zero at the
    κ of the analysis' gain margin (4.03 dB for set II at m_eq = b_eq = 0, k_eq = 17000)."""
    (mm,) = _measure_margins([("II", 20.0, 900.0, 4.03, BoxPoint(0.0, 0.0, 17000.0))],
                             EpisodeSettings(),
                             LocalBackend(threads=2), robot="iiwa7")  # fmt: skip
    assert mm.measured_db == pytest.approx(4.03, abs=0.1), mm
    assert mm.bracket_db <= 0.1 and len(mm.episodes) <= 6


def _metrics(F, E, v) -> TrialMetrics:
    names = [f.name for f in dataclasses.fields(TrialMetrics)]
    vals = dict.fromkeys(names, 0.0) | {"rep": 0, "hole": 0, "completed": True,
                                         "safety_stop": None, "stop_time_s": None,
                                         "contact_losses": 0}  # fmt: skip
    return TrialMetrics(**(vals | {"mean_F_h_drive": F, "E_h_drive": E, "mean_v_drive": v}))


def test_the_verdict_names_what_does_not_hold():
    """The recommendation beats set II only with lower force and effort, higher speed (beyond the
    standard error) and no loss of margin; otherwise each reason is named."""
    ii = Candidate("II", AdmittancePair(20.0, 900.0), None, 4.0)
    rec = Candidate("recommended", AdmittancePair(1.0, 727.0), None, 4.0)
    weak = Candidate("weak", AdmittancePair(1.0, 500.0), None, 1.0)
    trials = {"II": (_metrics(21, 3.6, 0.022), _metrics(21.2, 3.62, 0.0221)),
              "recommended": (_metrics(18, 3.2, 0.0235), _metrics(18.1, 3.19, 0.0234)),
              "weak": (_metrics(21.1, 3.61, 0.0225), _metrics(21.0, 3.6, 0.0226))}  # fmt: skip
    margins = (MeasuredMargin("II", 20, 900, 4.0, 4.0, 0.01, ()),
               MeasuredMargin("recommended", 1, 727, 4.0, 4.01, 0.01, ()),
               MeasuredMargin("weak", 1, 500, 1.0, 1.0, 0.01, ()))  # fmt: skip
    dc = DesignCheck((ii, rec, weak), trials, margins, None, None)
    assert dc.beats_set_ii() == (True, [])
    ok, why = dc.beats_set_ii("weak")
    assert not ok and any(w.startswith("F_h driving") for w in why)
    assert any("predicted margin 1.00 dB < set II's 4.00" in w for w in why)
    assert any("measured margin 1.00 dB < set II's 4.00" in w for w in why)


@pytest.mark.slow
def test_check_design_recommendation_beats_set_ii():
    dc = check_design(seeds=(0,), reps=2, backend=LocalBackend(threads=2), robot_name="iiwa7")
    ok, why = dc.beats_set_ii()
    assert ok, why
    for m in dc.margins:
        assert m.measured_db == pytest.approx(m.predicted_db, abs=0.1), m


def test_the_design_text_says_where_each_worst_case_lies():
    """The report names each pair's worst point as measured (iiwa7: all at m_eq = b_eq = 0,
    k_eq = 17000; iiwa7_physical: set II's at the soft end), not a fixed corner."""
    from types import SimpleNamespace

    from cobot_drill.report.stages.design import ABOUT, _worst_points

    stiff, soft = BoxPoint(0.0, 0.0, 17000.0), BoxPoint(5.0, 0.0, 401.66)
    one = SimpleNamespace(
        margins=(
            MeasuredMargin("II", 20, 900, 4.03, 4.03, 0.01, (), stiff),
            MeasuredMargin("I", 20, 1500, 9.0, 9.0, 0.01, (), stiff),
        )
    )
    assert _worst_points(one) == (
        "for every pair here the worst case is m_eq = 0 kg, b_eq = 0 N·s/m, k_eq = 17000 N/m"
    )
    two = SimpleNamespace(
        margins=(
            MeasuredMargin("II", 20, 900, 12.4, float("nan"), 0.0, (), soft),
            MeasuredMargin("III", 50, 900, 12.6, 12.6, 0.01, (), stiff),
        )
    )
    text = ABOUT.format(worst=_worst_points(two))
    assert "II at m_eq = 5 kg, b_eq = 0 N·s/m, k_eq = 401.66 N/m; III at m_eq = 0 kg" in text


@pytest.mark.parametrize("own", ["recommended", "schedule"])
def test_a_set_named_as_a_candidate_is_refused_before_any_work(monkeypatch, own):
    from cobot_drill.control.parameter_sets import AdmittanceSet
    from cobot_drill.errors import ConfigError
    from cobot_drill.validation import design_check

    def sets():
        return {"II": AdmittanceSet("II", 20.0, 900.0), own: AdmittanceSet(own, 30.0, 800.0)}

    monkeypatch.setattr(design_check, "load_sets", sets)
    monkeypatch.setattr(design_check, "load_named_robot", lambda *_: pytest.fail("work began"))
    with pytest.raises(ConfigError, match=rf"paper_sets.toml: a set named '{own}' has the name"):
        design_check.check_design()
