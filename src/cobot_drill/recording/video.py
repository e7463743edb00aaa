"""A trial's video (H.264 ``.mp4``, the 'video' extra): MuJoCo's offscreen renderer replaying
``qpos``, force arrows and the AR display composited (OpenGL backends: docs/recording.md)."""

from __future__ import annotations

import copy
import dataclasses
import importlib
import math
import os
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from cobot_drill.errors import InputError
from cobot_drill.experiments.trial import TrialOutcome, TrialPhase
from cobot_drill.recording import hud
from cobot_drill.recording.blueprint import Eye, scene_eye
from cobot_drill.recording.palette import SIGNAL_COLORS
from cobot_drill.recording.trial import (
    ARROW_OFFSET_M,
    ARROW_SITES,
    TrialScene,
    force_magnitudes,
    force_vectors,
    scene_points,
    stop_text,
)

#: Force arrows in the video: length per newton [m/N], radius [m].
FORCE_ARROW_M_PER_N = 0.005
FORCE_ARROW_RADIUS_M = 0.006
#: Camera distance against the recording's default eye (MuJoCo's 45° field of view is narrower).
VIEW_DISTANCE = 1.3
#: The AR display's width as a fraction of the frame's (top right, above the arm).
HUD_FRAME_FRACTION = 0.33
#: Margins of the display and the caption against the frame's width [-].
MARGIN_FRAME_FRACTION = 1 / 80
#: The encoder's settings (imageio-ffmpeg).
FFMPEG = dict(codec="libx264", pixelformat="yuv420p", macro_block_size=16, ffmpeg_log_level="error")


@dataclasses.dataclass(frozen=True)
class Layout:
    """Where the overlays go on a ``width × height`` px frame (sizes [px])."""

    hud_scale: float  # the AR display's against its 400 × 200 px canvas
    hud_xy: tuple[int, int]  # its top left corner
    font_px: int
    margin_px: int

    @property
    def hud_size(self) -> tuple[int, int]:
        return round(hud.HUD_WIDTH * self.hud_scale), round(hud.HUD_HEIGHT * self.hud_scale)

    def caption_xy(self, width: int, height: int, caption_px: float) -> tuple[int, int]:
        """The caption's top left corner: beside the display if it fits, else bottom left."""
        if self.margin_px + caption_px <= self.hud_xy[0] - self.margin_px:
            return self.margin_px, self.margin_px
        return self.margin_px, height - self.margin_px - self.font_px


def layout(width: int, height: int, hud_fraction: float = HUD_FRAME_FRACTION) -> Layout:
    """The overlays of a frame: the display ``hud_fraction`` of its width, the font 1/40 of its
    height (at least 10 px)."""
    margin = max(4, round(width * MARGIN_FRAME_FRACTION))
    scale = hud_fraction * width / hud.HUD_WIDTH
    x = width - round(hud.HUD_WIDTH * scale) - margin
    return Layout(scale, (x, margin), max(10, height // 40), margin)


def _font(size: int) -> ImageFont.ImageFont:
    for name in ("DejaVuSans.ttf", "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"):
        try:
            return ImageFont.truetype(name, size)
        except OSError:
            continue
    return ImageFont.load_default()


def hud_image(
    depth: float,
    shown_depth: float,
    distance: float,
    thickness: float,
    target_depth: float,
    touched: bool,
    active: bool,
    stop_text: str | None = None,
    scale: float = 1.0,
) -> Image.Image:
    """The AR display at one moment (lengths [m]) as an RGBA image of :mod:`.hud`'s geometry times
    ``scale``: the bars once ``touched``, the green circle while ``active``."""
    s = float(scale)
    img = Image.new("RGBA", (round(hud.HUD_WIDTH * s), round(hud.HUD_HEIGHT * s)), hud.CANVAS)
    dr = ImageDraw.Draw(img)
    font = _font(round(13 * s))

    def box(x0, y0, w, h, color, outline=hud.OUTLINE):
        dr.rectangle([x0 * s, y0 * s, (x0 + w) * s, (y0 + h) * s], fill=color, outline=outline)

    def text(x, y, msg, color=hud.TEXT):
        dr.text((x * s, y * s), msg, fill=color, font=font, anchor="mm")

    if active:
        (x, y), r = hud.ACTIVE_XY, hud.ACTIVE_R * s
        dr.ellipse([x * s - r, y * s - r, x * s + r, y * s + r], fill=hud.GREEN)
        text(*hud.ACTIVE_TEXT_XY, "controller active")
    elif stop_text:
        text(*hud.STATUS_XY, stop_text, hud.RED)
    if not touched:
        text(*hud.DISTANCE_XY, hud.distance_text(distance))
        return img
    for x0, w, color in hud.board_bars(thickness, target_depth):
        box(x0, hud.BAR_Y, w, hud.BAR_H, color)
    (mins,), (sizes,) = hud.blue_bar(np.array([shown_depth]))
    if sizes[0] > 0:
        box(*mins, *sizes, hud.BLUE, outline=hud.BLUE_OUTLINE)
    text(*hud.DEPTH_TEXT_XY, hud.depth_text(shown_depth, target_depth, depth))
    return img


class _Offscreen:
    """An offscreen MuJoCo renderer on a copy of the model (its framebuffer sized to the frame)."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int):
        backend = os.environ.get("MUJOCO_GL", "").lower()
        if not backend and not os.environ.get("DISPLAY"):
            backend = "egl"
        backend = backend if backend in ("egl", "osmesa") else "glfw"
        GLContext = importlib.import_module(f"mujoco.{backend}").GLContext
        self.model = copy.deepcopy(model)
        self.model.vis.global_.offwidth = max(width, self.model.vis.global_.offwidth)
        self.model.vis.global_.offheight = max(height, self.model.vis.global_.offheight)
        self.gl = GLContext(width, height)
        self.gl.make_current()
        self.ctx = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self.ctx)
        self.scene = mujoco.MjvScene(self.model, maxgeom=2000)
        self.opt = mujoco.MjvOption()
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.rgb = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData, cam: mujoco.MjvCamera, arrows) -> np.ndarray:
        mujoco.mjv_updateScene(
            self.model, data, self.opt, None, cam, mujoco.mjtCatBit.mjCAT_ALL.value, self.scene
        )
        for start, end, rgba in arrows:
            if self.scene.ngeom >= self.scene.maxgeom or np.linalg.norm(end - start) < 1e-4:
                continue
            g = self.scene.geoms[self.scene.ngeom]
            z, arrow = np.zeros(3), mujoco.mjtGeom.mjGEOM_ARROW
            mujoco.mjv_initGeom(g, arrow, z, z, np.zeros(9), np.asarray(rgba, np.float32))
            mujoco.mjv_connector(g, arrow, FORCE_ARROW_RADIUS_M, start, end)
            self.scene.ngeom += 1
        mujoco.mjr_render(self.rect, self.scene, self.ctx)
        mujoco.mjr_readPixels(self.rgb, None, self.rect, self.ctx)
        return np.flipud(self.rgb).copy()

    def close(self) -> None:
        self.ctx.free()
        self.gl.free()


def free_camera(eye: Eye) -> mujoco.MjvCamera:
    """A free ``MjvCamera`` at ``eye.position`` looking at ``eye.look_target`` (z up)."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    p, t = np.asarray(eye.position, float), np.asarray(eye.look_target, float)
    f = t - p
    dist = float(np.linalg.norm(f))
    f /= dist
    cam.lookat[:] = t
    cam.distance = dist
    cam.azimuth = math.degrees(math.atan2(f[1], f[0]))
    cam.elevation = math.degrees(math.asin(f[2]))
    return cam


def frame_rows(n_rows: int, rate_hz: float, fps: float, start_s: float, end_s: float) -> np.ndarray:
    """Log rows of the frames at ``start_s + i / fps`` up to ``end_s`` [s] (nearest row)."""
    n = math.floor((end_s - start_s) * fps + 1e-9) + 1
    t = start_s + np.arange(n) / fps
    return np.clip(np.round(t * rate_hz).astype(int), 0, n_rows - 1)


def render_video(
    scene: TrialScene,
    outcome: TrialOutcome,
    path: str | Path,
    *,
    fps: float = 30.0,
    size: tuple[int, int] = (1280, 720),
    start_s: float = 0.0,
    end_s: float | None = None,
    hud_fraction: float = HUD_FRAME_FRACTION,
) -> Path:
    """Render ``start_s``..``end_s`` [s] of the trial (default all), ``floor((end_s − start_s) fps)
    + 1`` frames of ``size`` [px] (multiples of 16), to the new ``.mp4`` ``path``; returns it.
    InputError: bad fps, size, time range or path."""
    try:  # the optional 'video' extra
        import imageio.v2 as imageio
    except ImportError:
        raise InputError(
            "a video needs the 'video' extra: pip install -e '.[video]' (imageio, imageio-ffmpeg)"
        ) from None

    path = Path(path)
    log = outcome.log
    duration = float(log["t"][-1])
    end_s = duration if end_s is None else float(end_s)
    w, h = (int(v) for v in size)
    if not (math.isfinite(fps) and 1 <= fps <= 240):
        raise InputError(f"fps must be in [1, 240], got {fps}")
    if w % 16 or h % 16 or not (64 <= w <= 3840 and 64 <= h <= 2160):
        raise InputError(f"size {w}x{h}: width and height must be multiples of 16, 64..3840 px")
    if not (0.0 <= start_s <= end_s <= duration):
        raise InputError(
            f"time range {start_s:g}..{end_s:g} s outside the trial's 0..{duration:g} s"
        )
    if path.suffix.lower() != ".mp4" or path.exists() or not path.parent.is_dir():
        raise InputError(f"{path}: expected a new .mp4 file in an existing folder")
    if not (isinstance(hud_fraction, (int, float)) and 0.1 <= hud_fraction <= 0.6):
        raise InputError(
            f"hud_fraction must be in [0.1, 0.6] of the frame width, got {hud_fraction}"
        )

    m = scene.model
    rows = frame_rows(len(log["t"]), outcome.rate_hz, fps, start_s, end_s)
    p = scene_points(scene, outcome)
    cam = free_camera(scene_eye(p["base"], p["tool"], p["board"]))
    cam.distance *= VIEW_DISTANCE
    data = mujoco.MjData(m)
    sites = {n: m.site(ARROW_SITES[n]).id for n in ("F_int", "F_h")}
    forces = {n: force_vectors(outcome, n) for n in sites}  # base frame [N]
    shown = {n: force_magnitudes(outcome, n) for n in sites}  # the caption's [N]
    depth = log["depth"]
    shown_depth = log["display_depth"]
    distance = log["distance"]
    phase = log["phase"].astype(int)
    touched = np.maximum.accumulate(hud.touching(phase))
    stopped = np.maximum.accumulate(phase == TrialPhase.STOPPED)
    status = stop_text(outcome)
    lay = layout(w, h, hud_fraction)
    font = _font(lay.font_px)
    renderer = _Offscreen(m, w, h)
    tmp = path.with_name(f".{path.name}.part.mp4")
    try:
        with imageio.get_writer(tmp, fps=fps, **FFMPEG) as writer:
            for k in rows:
                data.qpos[:] = log.qpos[k]
                mujoco.mj_kinematics(m, data)
                mujoco.mj_camlight(m, data)
                arrows = []
                for name, sid in sites.items():
                    start = data.site_xpos[sid] + ARROW_OFFSET_M[name]
                    end = start + FORCE_ARROW_M_PER_N * forces[name][k]
                    arrows.append((start, end, (*np.array(SIGNAL_COLORS[name]) / 255, 1.0)))
                frame = Image.fromarray(renderer.render(data, cam, arrows))
                panel = hud_image(
                    float(depth[k]),
                    float(shown_depth[k]),
                    float(distance[k]),
                    scene.thickness,
                    outcome.target_depth,
                    touched=bool(touched[k]),
                    active=not bool(stopped[k]),
                    stop_text=status,
                    scale=lay.hud_scale,
                )
                frame.paste(panel, lay.hud_xy, panel)
                caption = (
                    f"t = {log['t'][k]:5.2f} s   {TrialPhase(int(phase[k])).name.lower()}"
                    f"   F_h {shown['F_h'][k]:5.1f} N (blue)   F_int {shown['F_int'][k]:5.1f} N"
                    " (red)"
                )
                at = lay.caption_xy(w, h, font.getlength(caption))
                ImageDraw.Draw(frame).text(at, caption, fill=(255, 255, 255), font=font)
                writer.append_data(np.asarray(frame))
        tmp.rename(path)
    finally:
        renderer.close()
        tmp.unlink(missing_ok=True)
    return path
