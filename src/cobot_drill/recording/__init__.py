"""Rerun recordings (``.rrd``, with their layout) of drilling trials and identification sweeps,
their screenshots (:mod:`.snapshot`), a trial's video (:mod:`.video`) and the shared colours."""

from cobot_drill.recording.hud import HUD_PX_PER_M
from cobot_drill.recording.trial import SetRecorder, TrialScene, open_viewer, record_trial, time_ns

__all__ = ["HUD_PX_PER_M", "SetRecorder", "TrialScene", "open_viewer", "record_trial", "time_ns"]
