"""Rerun recordings of drilling trials (3D scene, signals, the paper's AR display, events) and of
identification sweeps, written headless as ``.rrd`` files with their viewer layout; screenshots of
them in the real viewer (:mod:`.snapshot`), a trial's video (:mod:`.video`, ``render_video``) and
the colours shared with the report (:mod:`.palette`)."""

from cobot_drill.recording.hud import HUD_PX_PER_M
from cobot_drill.recording.trial import SetRecorder, TrialScene, open_viewer, record_trial, time_ns

__all__ = ["HUD_PX_PER_M", "SetRecorder", "TrialScene", "open_viewer", "record_trial", "time_ns"]
