"""A variable admittance checked against the robot as simulated
(:func:`~cobot_drill.validation.boundary.episode_loop_model`) before a trial runs it."""

from __future__ import annotations

from cobot_drill.analysis.rays import RayEngine
from cobot_drill.analysis.switching import Schedule, SwitchingVerdict, require_stable
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.experiments.episodes import EpisodeSettings
from cobot_drill.model.robot import RobotModel
from cobot_drill.validation.boundary import episode_loop_model

#: The stiffest environment of the paper's box: where the loop model is linearised.
K_EQ_MAX = 17000.0


def check_schedule_on(
    robot: RobotModel, schedule: Schedule, controller: ControllerSpec | None = None
) -> SwitchingVerdict:
    """The schedule's margins and switching on ``robot`` as simulated; ScheduleError if rejected."""
    settings = EpisodeSettings(controller=controller)
    engine = RayEngine(episode_loop_model(robot, settings, K_EQ_MAX, label=robot.name))
    return require_stable(schedule, engine)
