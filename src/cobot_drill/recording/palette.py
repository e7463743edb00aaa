"""The project's colours (RGB 0..255) for the recordings and the report's figures; pure data that
imports nothing from the package (docs/recording.md, "Colours")."""

from __future__ import annotations

RGB = tuple[int, int, int]

#: Parameter sets I, II, III (Okabe-Ito blue, vermillion, bluish green).
SET_COLORS: dict[str, RGB] = {"I": (0, 114, 178), "II": (213, 94, 0), "III": (0, 158, 115)}
#: Sets beyond I-III (custom pairs), in order of appearance (Okabe-Ito, continued).
EXTRA_SET_COLORS: tuple[RGB, ...] = ((204, 121, 167), (230, 159, 0), (86, 180, 233), (90, 90, 90))

SIGNAL_COLORS: dict[str, RGB] = {
    "F_int": (220, 60, 60),
    "F_filt": (240, 130, 130),
    "F_h": (70, 130, 235),
    "F_contact": (240, 170, 40),
    "v": (40, 175, 95),
    "v_ref": (160, 160, 160),
    "x": (40, 175, 95),
    "x_ref": (160, 160, 160),
    "depth": (60, 120, 245),
    "display_depth": (20, 60, 170),
    "tip_depth": (150, 195, 250),
    "target_depth": (200, 200, 200),
    "distance": (210, 200, 70),
    "E_h": (175, 95, 210),
}

#: Arm joints j1..j7 (tab10 without grey and olive), base to flange.
JOINT_COLORS: tuple[RGB, ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
)

#: Task phases by name (``TrialPhase`` member names, lower case): muted tones, drawn as bands
#: under data in the signal colours above.
PHASE_COLORS: dict[str, RGB] = {
    "driving": (88, 98, 140),
    "penetration": (150, 95, 50),
    "withdrawal": (60, 125, 105),
    "stopped": (170, 40, 60),
}

#: The paper's AR display: red (not to be penetrated), white (target), blue (hole depth), green
#: (controller active), text, and the display's own background.
HUD_COLORS: dict[str, RGB] = {
    "red": (220, 40, 40),
    "white": (245, 245, 245),
    "blue": (40, 110, 240),
    "green": (40, 200, 70),
    "text": (235, 235, 235),
    "canvas": (34, 44, 60),
}


def set_color(name: str, order: int = 0) -> RGB:
    """The colour of parameter set ``name``; other names get :data:`EXTRA_SET_COLORS[order]`."""
    if name in SET_COLORS:
        return SET_COLORS[name]
    return EXTRA_SET_COLORS[order % len(EXTRA_SET_COLORS)]


def lighter(rgb: RGB, amount: float = 0.5) -> RGB:
    """``rgb`` blended towards white by ``amount`` (0: unchanged, 1: white)."""
    if not 0.0 <= amount <= 1.0:
        raise ValueError(f"amount must be in [0, 1], got {amount}")
    return tuple(round(c + (255 - c) * amount) for c in rgb)  # type: ignore[return-value]


def to_mpl(rgb: RGB) -> tuple[float, float, float]:
    """An RGB 0..255 colour as matplotlib's 0..1 tuple."""
    return tuple(c / 255.0 for c in rgb)  # type: ignore[return-value]
