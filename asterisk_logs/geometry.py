"""Robot and ladder geometry: a frozen, validated model loaded from one TOML file.

Every value in the file is a table ``{value = ..., unit = "...", source = "..."}``; the loader
converts it to SI and refuses missing, negative or malformed entries with a message naming the
field and the fix.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from asterisk_logs.errors import GeometryError
from asterisk_logs.units import GRAVITY_M_S2, UNIT_TO_SI

__all__ = [
    "GEOMETRY_SCHEMA",
    "LOWER_LEGS",
    "N_JOINTS",
    "N_LEGS",
    "UPPER_LEGS",
    "Ladder",
    "RobotModel",
    "default_model",
    "load_model",
    "model_from_text",
    "model_from_toml",
]

N_LEGS = 6
N_JOINTS = 3
#: Legs on the upper rung (mid upper, upper left, upper right) and on the lower rung (paper Fig. 2).
UPPER_LEGS = (0, 1, 5)
LOWER_LEGS = (2, 3, 4)
#: Major version of the geometry file layout this code reads.
GEOMETRY_SCHEMA = 1


@dataclass(frozen=True)
class Ladder:
    """A vertical ladder of round rungs in front of the robot (paper III-A, III-D.1)."""

    rung_spacing_m: float
    rung_diameter_m: float
    body_distance_m: float

    def __post_init__(self) -> None:
        _positive("ladder.rung_spacing", self.rung_spacing_m)
        _positive("ladder.rung_diameter", self.rung_diameter_m)
        _positive("ladder.body_distance", self.body_distance_m)


@dataclass(frozen=True)
class RobotModel:
    """Dimensions, mass, joint ranges and ladder posture of ASTERISK, in SI units."""

    body_radius_m: float
    body_thickness_m: float
    mass_kg: float
    mount_angles_rad: tuple[float, ...]
    coxa_m: float
    femur_m: float
    tibia_m: float
    hook_extension_m: float
    link_masses_kg: tuple[float, ...]
    hook_sides: tuple[int, ...]
    elbow: int
    joint_min_rad: tuple[float, ...]
    joint_max_rad: tuple[float, ...]
    ladder_q1_rad: tuple[float, ...]
    ladder: Ladder
    upper_rung_end_height_m: float
    stall_torque_nm: float
    sources: Mapping[str, str] = dataclasses.field(
        default_factory=dict, compare=False, hash=False, repr=False
    )

    def __post_init__(self) -> None:
        for name in ("body_radius_m", "body_thickness_m", "mass_kg", "coxa_m"):
            _nonnegative(_field(name), getattr(self, name))
        for name in ("femur_m", "tibia_m", "stall_torque_nm", "mass_kg"):
            _positive(_field(name), getattr(self, name))
        _nonnegative("leg.hook_extension", self.hook_extension_m)
        _length("body.mount_angles", self.mount_angles_rad, N_LEGS)
        _length("leg.link_masses", self.link_masses_kg, N_JOINTS)
        for m in self.link_masses_kg:
            _nonnegative("leg.link_masses", m)
        if N_LEGS * sum(self.link_masses_kg) >= self.mass_kg:
            raise GeometryError(
                f"six legs of leg.link_masses {list(self.link_masses_kg)} kg weigh "
                f"{N_LEGS * sum(self.link_masses_kg):.2f} kg, not less than body.mass",
                "make the link masses smaller than body.mass / 6 in all",
            )
        _length("leg.hook_sides", self.hook_sides, N_LEGS)
        _length("joints.minimum", self.joint_min_rad, N_JOINTS)
        _length("joints.maximum", self.joint_max_rad, N_JOINTS)
        _length("joints.ladder_q1", self.ladder_q1_rad, N_LEGS)
        if any(s not in (-1, 1) for s in self.hook_sides):
            raise GeometryError(
                f"leg.hook_sides is {list(self.hook_sides)}",
                "give six values, each +1 or -1",
            )
        if self.elbow not in (-1, 1):
            raise GeometryError(f"leg.elbow is {self.elbow}", "set it to +1 or -1")
        for k, (lo, hi) in enumerate(zip(self.joint_min_rad, self.joint_max_rad, strict=True)):
            if not lo < hi:
                raise GeometryError(
                    f"joint J{k + 1} range is [{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg",
                    "make joints.minimum smaller than joints.maximum",
                )
        if abs(self.upper_rung_end_height_m) > self.reach_m:
            raise GeometryError(
                f"gait.upper_rung_end_height is {self.upper_rung_end_height_m * 1e3:.1f} mm",
                f"keep it within the leg reach of {self.reach_m * 1e3:.0f} mm",
            )

    @property
    def reach_m(self) -> float:
        """Distance from the body centre to the hook with the leg stretched radially [m]."""
        return self.body_radius_m + self.coxa_m + self.femur_m + self.tibia_m

    @property
    def span_m(self) -> float:
        """Tip-to-tip length with two opposite legs stretched (paper II: 880 mm) [m]."""
        return 2.0 * (self.reach_m + self.hook_extension_m)

    @property
    def body_mass_kg(self) -> float:
        """Mass of the body without the legs [kg] (total minus six legs' link masses)."""
        return self.mass_kg - N_LEGS * sum(self.link_masses_kg)

    @property
    def weight_n(self) -> float:
        """Weight Mg [N]."""
        return self.mass_kg * GRAVITY_M_S2

    def replace(self, **changes: Any) -> RobotModel:
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_ladder(self, **changes: float) -> RobotModel:
        """Return a copy with a changed ladder (``rung_spacing_m=0.25``...)."""
        return dataclasses.replace(self, ladder=dataclasses.replace(self.ladder, **changes))


# field name -> (TOML section, key, expected shape: None for a scalar, n for a list)
_SPEC: dict[str, tuple[str, str, int | None]] = {
    "body_radius_m": ("body", "radius", None),
    "body_thickness_m": ("body", "thickness", None),
    "mass_kg": ("body", "mass", None),
    "mount_angles_rad": ("body", "mount_angles", N_LEGS),
    "coxa_m": ("leg", "coxa", None),
    "femur_m": ("leg", "femur", None),
    "tibia_m": ("leg", "tibia", None),
    "hook_extension_m": ("leg", "hook_extension", None),
    "link_masses_kg": ("leg", "link_masses", N_JOINTS),
    "hook_sides": ("leg", "hook_sides", N_LEGS),
    "elbow": ("leg", "elbow", None),
    "joint_min_rad": ("joints", "minimum", N_JOINTS),
    "joint_max_rad": ("joints", "maximum", N_JOINTS),
    "ladder_q1_rad": ("joints", "ladder_q1", N_LEGS),
    "upper_rung_end_height_m": ("gait", "upper_rung_end_height", None),
    "stall_torque_nm": ("servo", "stall_torque", None),
}
_LADDER_SPEC: dict[str, str] = {
    "rung_spacing_m": "rung_spacing",
    "rung_diameter_m": "rung_diameter",
    "body_distance_m": "body_distance",
}
_INTEGER_FIELDS = {"hook_sides", "elbow"}


def _field(name: str) -> str:
    section, key, _ = _SPEC[name]
    return f"{section}.{key}"


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise GeometryError(f"{name} is {value!r}", "give a positive, finite value")


def _nonnegative(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise GeometryError(f"{name} is {value!r}", "give a value >= 0")


def _length(name: str, values: tuple[Any, ...], n: int) -> None:
    if len(values) != n:
        raise GeometryError(f"{name} has {len(values)} values", f"give exactly {n}")


def _entry(doc: Mapping[str, Any], section: str, key: str, shape: int | None, where: str) -> Any:
    name = f"{section}.{key}"
    table = doc.get(section)
    if not isinstance(table, Mapping) or key not in table:
        raise GeometryError(
            f"{where}: {name} is missing",
            f'add {key} = {{ value = ..., unit = "...", source = "..." }} under [{section}]',
        )
    item = table[key]
    if not isinstance(item, Mapping) or "value" not in item or "unit" not in item:
        raise GeometryError(
            f"{where}: {name} is {item!r}",
            'write it as { value = ..., unit = "...", source = "..." }',
        )
    unit = item["unit"]
    if unit not in UNIT_TO_SI:
        raise GeometryError(
            f"{where}: {name} has unknown unit {unit!r}",
            f"use one of {', '.join(sorted(UNIT_TO_SI))}",
        )
    scale = UNIT_TO_SI[unit]
    raw = item["value"]
    values = raw if isinstance(raw, list) else [raw]
    if shape is None and isinstance(raw, list):
        raise GeometryError(f"{where}: {name} is a list", "give a single number")
    if shape is not None and (not isinstance(raw, list) or len(raw) != shape):
        raise GeometryError(f"{where}: {name} is {raw!r}", f"give a list of {shape} numbers")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise GeometryError(f"{where}: {name} contains {v!r}", "use finite numbers only")
    converted = [v * scale for v in values]
    return tuple(converted) if shape is not None else converted[0]


def model_from_toml(doc: Mapping[str, Any], where: str = "geometry") -> RobotModel:
    """Build a validated RobotModel from a parsed geometry document."""
    schema = doc.get("schema")
    if schema != GEOMETRY_SCHEMA:
        raise GeometryError(
            f"{where}: schema is {schema!r}, this version reads schema {GEOMETRY_SCHEMA}",
            f"set schema = {GEOMETRY_SCHEMA} and compare the layout with the packaged file",
        )
    values: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for name, (section, key, shape) in _SPEC.items():
        value = _entry(doc, section, key, shape, where)
        if name in _INTEGER_FIELDS:
            value = tuple(int(v) for v in value) if shape else int(value)
        values[name] = value
        sources[f"{section}.{key}"] = str(doc[section][key].get("source", ""))
    ladder_kwargs = {}
    for name, key in _LADDER_SPEC.items():
        ladder_kwargs[name] = _entry(doc, "ladder", key, None, where)
        sources[f"ladder.{key}"] = str(doc["ladder"][key].get("source", ""))
    return RobotModel(ladder=Ladder(**ladder_kwargs), sources=sources, **values)


def load_model(path: str | Path | None = None) -> RobotModel:
    """Load the geometry file at ``path``, or the packaged calibrated default."""
    if path is None:
        text = resources.files("asterisk_logs").joinpath("data/asterisk.toml").read_text("utf-8")
        where = "asterisk_logs/data/asterisk.toml"
    else:
        p = Path(path)
        where = str(p)
        try:
            text = p.read_text("utf-8")
        except OSError as err:
            raise GeometryError(
                f"cannot read geometry file {where}: {err.strerror}", "check the path"
            ) from err
    return model_from_text(text, where)


def model_from_text(text: str, where: str = "geometry") -> RobotModel:
    """Parse geometry TOML text (a file, or a log's ``geometry.toml`` attachment)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise GeometryError(f"{where} is not valid TOML ({err})", "fix the syntax") from err
    return model_from_toml(doc, where)


@functools.cache
def default_model() -> RobotModel:
    """Return the packaged, calibrated geometry (parsed once)."""
    return load_model()
