"""The command line's converters (``type=``): each checks an option's text against its ``bounds``
(said in the help), else an ArgumentTypeError naming value and range; light to import."""

from __future__ import annotations

import argparse
import dataclasses
import math
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cobot_drill.config import load_toml, resolve_toml, toml_source
from cobot_drill.errors import ConfigError, InputError
from cobot_drill.resources import scenarios_dir
from cobot_drill.run import outputs
from cobot_drill.run.backends import max_workers
from cobot_drill.run.quantities import (
    ADMITTANCE_DAMPING,
    ADMITTANCE_MASS,
    BOARD_TILT,
    CORNER_DAMPING,
    CORNER_MASS,
    EPISODE_MAP_POINTS,
    MAP_POINTS,
    SEED,
    SEED_MAX,
    STIFFNESS,
    Integer,
    Real,
)

__all__ = [
    "ADMITTANCE_DAMPING", "ADMITTANCE_MASS", "BOARD_TILT", "CORNER_DAMPING", "CORNER_MASS",
    "EPISODE_MAP_POINTS", "FAULT_SETS", "MAP_POINTS", "MAX_INPUT_BYTES", "PAIR", "SEED_MAX",
    "STIFFNESS", "Integer", "MaterialSpec", "OutFolder", "PlantSpec", "Real", "Scenario", "Text",
    "Vector", "check_new_folder", "check_only_labels", "check_recording_file", "check_robot_name",
    "check_text_file", "count_or_off", "fault_scenario_files", "fault_scenario_labels",
    "fault_trial_labels", "from_param", "integer", "material",
    "material_table", "max_workers", "out_folder", "real", "robot_names", "scenario",
    "scenario_path", "seed", "text", "vector", "workers",
]  # fmt: skip

#: Largest input file read by a converter's check [bytes] (scenario files are a few kB).
MAX_INPUT_BYTES = 16 * 2**20


#: Converters: a finite float in ``[lo, hi]`` [unit] (``lo_open``/``hi_open``: open ends); an
#: integer in ``[lo, hi]``.
real, integer = Real, Integer


def count_or_off(lo: int, hi: int, zero: str = "off", unit: str = "") -> Integer:
    """Converter: 0 (meaning ``zero``) or an integer in ``[lo, hi]``, e.g. ``--n-robust``."""
    return Integer(int(lo), int(hi), unit, zero)


def seed() -> Integer:
    """Converter: a random seed, an integer in [0, 2**32 - 1]."""
    return SEED


def workers() -> Integer:
    """Converter: worker threads/processes, 0 (all cores) or 1 .. :func:`max_workers`."""
    return Integer(1, max_workers(), zero="all cores")


@dataclasses.dataclass(frozen=True)
class Text:
    """A non-empty single-line string; ``choices``: one of them."""

    what: str = "a name"
    choices: tuple[str, ...] | None = None

    @property
    def bounds(self) -> str | None:
        return f"one of {', '.join(self.choices)}" if self.choices else None

    def __call__(self, text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"is empty; give {self.what}")
        if any(c in text for c in "\n\r\0"):
            raise argparse.ArgumentTypeError(f"{text!r} holds a line break or NUL character")
        if self.choices and text not in self.choices:
            raise argparse.ArgumentTypeError(f"{text!r} is not {self.bounds}")
        return text


def text(what: str = "a name", choices: Sequence[str] | None = None) -> Text:
    """Converter: a non-empty one-line string (``choices``: one of them)."""
    return Text(what, tuple(choices) if choices else None)


def check_text_file(path: Path, what: str = "file") -> Path:
    """``path`` if a readable UTF-8 text file of sane size, else ArgumentTypeError saying why."""
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{path}: {what} not found")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{path}: is not a file")
    try:
        size = path.stat().st_size
        if size > MAX_INPUT_BYTES:
            raise argparse.ArgumentTypeError(
                f"{path}: {size} bytes is larger than a {what} can be ({MAX_INPUT_BYTES} bytes)"
            )
        data = path.read_bytes()
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"{path}: cannot be read: {exc.strerror}") from None
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise argparse.ArgumentTypeError(
            f"{path}: not a text file (byte {data[exc.start]:#04x} at offset {exc.start} is not "
            "UTF-8)"
        ) from None
    if b"\0" in data:
        raise argparse.ArgumentTypeError(f"{path}: not a text file (it holds NUL bytes)")
    return path


@dataclasses.dataclass(frozen=True)
class Scenario:
    """Converter: an existing text scenario file, by name (``folder``: of that sub-folder first) or
    path (:func:`scenario_path`); returns the text as given."""

    what: str = "scenario file"
    folder: str = ""

    @property
    def bounds(self) -> str:
        where = f"scenarios/{self.folder}" if self.folder else "scenarios/"
        return f"a .toml file (the suffix may be left out) or a name of {where}, not empty"

    def __call__(self, value: str) -> str:
        Text(f"a {self.what}")(value)
        p = Path(value)
        if p.suffix not in ("", ".toml"):
            raise argparse.ArgumentTypeError(
                f"{value!r}: a {self.what} is a .toml file (the suffix may be left out) or a "
                "name of scenarios/"
            )
        path = scenario_path(value, self.folder)
        check_text_file(path, self.what)
        try:
            empty = not tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError:
            empty = False  # the loader reports the syntax error, naming the file and line
        if empty:
            raise argparse.ArgumentTypeError(
                f"{path}: the {self.what} is empty (omit the option to use the default)"
            )
        return value


@dataclasses.dataclass(frozen=True)
class MaterialSpec:
    """Converter ``--material``: a name, an own file of one material or ``FILE:NAME`` (bounds)."""

    bounds = (
        "a name of scenarios/materials.toml, your own FILE holding one material, or FILE:NAME "
        "(FILE with or without .toml)"
    )

    def __call__(self, value: str) -> str:
        Text("a material")(value)
        if ":" in value:
            file, name = value.rsplit(":", 1)
            if not file.strip() or not name.strip():
                raise argparse.ArgumentTypeError(
                    f"{value!r}: give FILE:NAME (the file and a material in it)"
                )
        elif "/" in value or value.endswith(".toml"):
            file = value
        else:
            return value  # a name of materials.toml (or a file of that name in the cwd)
        if Path(file).suffix not in ("", ".toml"):
            raise argparse.ArgumentTypeError(
                f"{file!r}: a material file is a .toml file (the suffix may be left out)"
            )
        check_text_file(resolve_toml(file), "material file")
        return value


@dataclasses.dataclass(frozen=True)
class PlantSpec:
    """Converter: ``paper``, ``model``, ``sim`` or the path of an ``identification.json``."""

    keywords: tuple[str, ...] = ("paper", "model", "sim")

    @property
    def bounds(self) -> str:
        return f"{', '.join(self.keywords)} or an identification.json path"

    def __call__(self, value: str) -> str:
        Text("a plant")(value)
        if value in self.keywords:
            return value
        path = Path(value)
        if not path.exists() and path.suffix != ".json" and len(path.parts) == 1:
            raise argparse.ArgumentTypeError(
                f"{value!r} is not one of {', '.join(self.keywords)}, nor an identification file "
                f"({value}: not found)"
            )
        check_text_file(path, "identification file")
        return value


@dataclasses.dataclass(frozen=True)
class Vector:
    """Comma-separated numbers, one per component ``(name, Real)``."""

    parts: tuple[tuple[str, Real], ...]
    example: str = ""
    what: str = ""

    @property
    def bounds(self) -> str:
        return ", ".join(f"{n} in {r.bounds}" for n, r in self.parts)

    def __call__(self, value: str) -> tuple[float, ...]:
        names = ",".join(n for n, _ in self.parts)
        items = [v.strip() for v in value.split(",")]
        if len(items) != len(self.parts):
            ex = f", e.g. {self.example}" if self.example else ""
            what = f"{self.what} " if self.what else ""
            raise argparse.ArgumentTypeError(
                f"{what}{value!r} must be '{names}' ({len(self.parts)} comma-separated numbers{ex})"
            )
        out = []
        for item, (name, conv) in zip(items, self.parts, strict=True):
            try:
                out.append(conv(item))
            except argparse.ArgumentTypeError as exc:
                raise argparse.ArgumentTypeError(f"{name} {exc}") from None
        return tuple(out)


def vector(*parts: tuple[str, Real], example: str = "", what: str = "") -> Vector:
    """Converter: comma-separated numbers, each of ``parts`` ``(name, Real)`` within its bounds."""
    return Vector(tuple(parts), example, what)


@dataclasses.dataclass(frozen=True)
class OutFolder:
    """Converter ``--out``: a new or empty folder that can be created (``check_output_folder``)."""

    bounds = "a new or empty folder"

    def __call__(self, value: str) -> Path:
        try:
            return outputs.check_output_folder(value)
        except outputs.OutputError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix("--out ")) from None


#: The converter classes under their option-style names (``type=cli.scenario("...")``).
scenario, material, out_folder = Scenario, MaterialSpec, OutFolder


def scenario_path(value: str, folder: str = "") -> Path:
    """A scenario option's file: of ``scenarios/folder`` if there, else ``resolve_toml``'s."""
    p = Path(value)
    if folder and p.suffix != ".toml" and not p.is_absolute():
        packaged = resolve_toml(Path(folder) / p)
        if packaged.is_file():
            return packaged
    return resolve_toml(p)


def from_param(
    cls: type, name: str, lo: float | None = None, hi: float | None = None
) -> Real | Integer:
    """Converter with the range of ``cls``'s :func:`~cobot_drill.config.param` field ``name``
    (``lo``/``hi`` narrow it); ValueError: no finite range."""
    f = {f.name: f for f in dataclasses.fields(cls)}[name]
    meta = dict(f.metadata)
    lo_v = meta.get("lo") if lo is None else lo
    hi_v = meta.get("hi") if hi is None else hi
    if lo_v is None or hi_v is None:
        raise ValueError(f"{cls.__name__}.{name} has no finite range; give lo and hi")
    if f.type in (int, "int"):
        return Integer(math.ceil(lo_v), math.floor(hi_v), meta.get("unit", ""))
    opens = (bool(meta.get("lo_open")) and lo is None, bool(meta.get("hi_open")) and hi is None)
    return Real(float(lo_v), float(hi_v), meta.get("unit", ""), *opens)


#: An admittance pair ``--pair M,B`` (repeatable on the map scripts and compare_sets.py).
PAIR = vector(("m", ADMITTANCE_MASS), ("b", ADMITTANCE_DAMPING), example="35,1100", what="pair")


def robot_names() -> list[str]:
    """The robots of ``scenarios/robots/`` (``model.robots.robot_names``, light; tested alike)."""
    return sorted(p.stem for p in (scenarios_dir() / "robots").glob("*.toml"))


def check_robot_name(name: str, names: Sequence[str] | None = None, option: str = "") -> str:
    """``name`` if one of ``names`` (:func:`robot_names`), else ConfigError listing them (after
    ``argument OPTION:`` when ``option`` names the command-line option)."""
    names = robot_names() if names is None else names
    if name not in names:
        where = f"argument {option}: " if option else ""
        raise ConfigError(f"{where}unknown robot {name!r}; valid robots: {', '.join(names)}")
    return name


def material_table(spec: str, path: str = "materials") -> tuple[str, dict[str, Any], str]:
    """``(name, table, source)`` of a material of ``path``, ``FILE:name`` or ``FILE`` (one
    material): ``load_material``'s check; ConfigError saying what is wrong."""
    name = spec
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"a material name is needed, got {name!r}")
    if ":" in name:
        path, name = name.rsplit(":", 1)
    elif path == "materials" and _is_material_file(name):
        path, name = name, ""
    data = load_toml(path)
    src = toml_source(path)
    if not name:
        if len(data) != 1:
            raise ConfigError(
                f"{src}: holds {len(data)} materials ({', '.join(data) or 'none'}); name one as "
                f"{path}:NAME"
            )
        (name,) = data
    if name not in data:
        own = " (or your own file: FILE, or FILE:NAME for one of several)"
        own = own if path == "materials" else ""
        raise ConfigError(f"{src}: unknown material {name!r}; valid: {', '.join(data)}{own}")
    table = data[name]
    if not isinstance(table, dict):
        raise ConfigError(f"{src}: [{name}] must be a table, got {type(table).__name__}")
    if "name" in table:
        raise ConfigError(f"{src}: [{name}]: the material's name is its table's; remove key 'name'")
    return name, table, src


def _is_material_file(spec: str) -> bool:
    try:
        return resolve_toml(spec).is_file() and ("/" in spec or spec.endswith(".toml"))
    except ConfigError:
        return False


#: The sets a fault scenario's trials run when its ``[scenario]`` names none.
FAULT_SETS = ("I", "II", "III")


def fault_trial_labels(
    sets: Sequence[str], pairs: Sequence[tuple[float, float]]
) -> tuple[str, ...]:
    """A fault scenario's trial labels, in order: the sets, then ``m<m>_b<b>`` per extra pair."""
    return (*sets, *(f"m{m:g}_b{b:g}" for m, b in pairs))


def fault_scenario_files() -> list[Path]:
    """The scenario files of ``scenarios/faults/`` (human files excluded)."""
    files = sorted((scenarios_dir() / "faults").glob("*.toml"))
    return [p for p in files if "human" not in load_toml(p)]


def fault_scenario_labels(path: str | Path) -> tuple[str, ...] | None:
    """A fault scenario file's trial labels; None if its ``[scenario]`` is malformed."""
    table = load_toml(path).get("scenario")
    if not isinstance(table, dict):
        return None
    sets, pairs = table.get("sets", FAULT_SETS), table.get("pairs", ())

    def number(v: Any) -> bool:
        return isinstance(v, int | float) and not isinstance(v, bool)

    sets_ok = isinstance(sets, list | tuple) and all(isinstance(x, str) for x in sets)
    pairs_ok = isinstance(pairs, list | tuple) and all(
        isinstance(p, list | tuple) and len(p) == 2 and all(map(number, p)) for p in pairs
    )
    return fault_trial_labels(sets, pairs) if sets_ok and pairs_ok else None


def check_only_labels(only: Sequence[str], labels: dict[str, Sequence[str]]) -> None:
    """``--only``: each label some scenario's trial, each scenario with one; else ConfigError."""
    known = {lab for labs in labels.values() for lab in labs}
    unknown = [o for o in only if o not in known]
    if unknown:
        raise ConfigError(
            f"--only {unknown[0]!r} names no trial of the scenarios; valid: "
            + ", ".join(sorted(known))
        )
    idle = [name for name, labs in labels.items() if not set(only) & set(labs)]
    if idle:
        raise ConfigError(
            f"--only {', '.join(only)} selects no trial of scenario {idle[0]} (its trials: "
            f"{', '.join(labels[idle[0]])}); name the scenarios to run"
        )


def check_recording_file(path: str | Path) -> Path:
    """``path`` if it is a file, else InputError (snapshot.py's recording, before Rerun loads)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such recording file")
    return p


def check_new_folder(out_dir: str | Path) -> Path:
    """``out_dir`` if nothing is there yet, else InputError (snapshot.py's ``--out``)."""
    p = Path(out_dir)
    if p.exists():
        raise InputError(f"--out {p} already exists; choose a new folder")
    return p
