"""Tests of asterisk_logs.geometry: the packaged model, SI conversion, validation errors."""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asterisk_logs.errors import AsteriskError, GeometryError
from asterisk_logs.geometry import (
    LOWER_LEGS,
    N_LEGS,
    UPPER_LEGS,
    RobotModel,
    default_model,
    load_model,
    model_from_toml,
)

# ------------------------------------------------------------------ the packaged model


def test_default_model_has_paper_values(model: RobotModel) -> None:
    assert model.mass_kg == pytest.approx(2.6)
    assert model.body_thickness_m == pytest.approx(0.078)
    assert model.ladder.rung_spacing_m == pytest.approx(0.3)
    assert model.ladder.rung_diameter_m == pytest.approx(0.0127)
    assert model.ladder.body_distance_m == pytest.approx(0.1)
    expected = [math.radians(a) for a in (0, 60, 120, 180, 240, 300)]
    assert model.mount_angles_rad == pytest.approx(expected)
    assert len(model.mount_angles_rad) == N_LEGS


def test_default_model_derived_values(model: RobotModel) -> None:
    reach = model.body_radius_m + model.coxa_m + model.femur_m + model.tibia_m
    assert model.reach_m == pytest.approx(reach)
    assert model.span_m == pytest.approx(2 * (reach + model.hook_extension_m))
    assert model.weight_n == pytest.approx(2.6 * 9.80665)
    assert model.body_mass_kg == pytest.approx(2.6 - 6 * sum(model.link_masses_kg))
    assert 0 < model.body_mass_kg < model.mass_kg
    assert sorted(UPPER_LEGS + LOWER_LEGS) == list(range(N_LEGS))


def test_default_model_is_cached_and_equals_fresh_load() -> None:
    assert default_model() is default_model()
    assert load_model() == default_model()


def test_every_entry_has_a_source(model: RobotModel, packaged_toml: str) -> None:
    doc = tomllib.loads(packaged_toml)
    keys = {f"{s}.{k}" for s, table in doc.items() if isinstance(table, dict) for k in table}
    assert set(model.sources) == keys
    for name, source in model.sources.items():
        assert isinstance(source, str)
        assert source.strip(), f"{name} has an empty source"
    assert "paper" in model.sources["body.mass"]


# ------------------------------------------------------------------ SI conversion


def _doc(text: str) -> dict:
    return copy.deepcopy(tomllib.loads(text))


def test_mm_and_deg_are_converted_to_si(packaged_toml: str) -> None:
    doc = _doc(packaged_toml)
    doc["leg"]["femur"] = {"value": 120.0, "unit": "mm", "source": "test"}
    doc["body"]["mass"] = {"value": 2600.0, "unit": "g", "source": "test"}
    doc["joints"]["maximum"] = {"value": [1.0, 2.0, 3.0], "unit": "rad", "source": "test"}
    doc["joints"]["minimum"] = {"value": [-45.0, -90.0, -135.0], "unit": "deg", "source": "t"}
    doc["servo"]["stall_torque"] = {"value": 37.0, "unit": "kgf*cm", "source": "test"}
    m = model_from_toml(doc)
    assert m.femur_m == pytest.approx(0.120)
    assert m.mass_kg == pytest.approx(2.6)
    assert m.joint_max_rad == pytest.approx((1.0, 2.0, 3.0))
    assert m.joint_min_rad == pytest.approx((-math.pi / 4, -math.pi / 2, -3 * math.pi / 4))
    assert m.stall_torque_nm == pytest.approx(37.0 * 9.80665 * 0.01)


@settings(max_examples=50, deadline=None)
@given(
    femur_mm=st.floats(min_value=1.0, max_value=1000.0),
    angle_deg=st.floats(min_value=-360.0, max_value=360.0),
)
def test_si_conversion_property(packaged_toml: str, femur_mm: float, angle_deg: float) -> None:
    doc = tomllib.loads(packaged_toml)
    doc["leg"]["femur"] = {"value": femur_mm, "unit": "mm", "source": "h"}
    angles = [angle_deg + 60.0 * i for i in range(N_LEGS)]
    doc["body"]["mount_angles"] = {"value": angles, "unit": "deg", "source": "h"}
    in_mm = model_from_toml(doc)
    doc["leg"]["femur"] = {"value": femur_mm / 1000.0, "unit": "m", "source": "h"}
    in_m = model_from_toml(doc)
    assert in_mm.femur_m == pytest.approx(femur_mm / 1000.0, rel=1e-12)
    assert in_mm.femur_m == pytest.approx(in_m.femur_m, rel=1e-12)
    assert in_mm.mount_angles_rad == pytest.approx([a * math.pi / 180 for a in angles], rel=1e-12)


# ------------------------------------------------------------------ file errors


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "geometry.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _sub(pattern: str, repl: str, text: str) -> str:
    new, n = re.subn(pattern, repl, text, count=1, flags=re.MULTILINE)
    assert n == 1, f"pattern {pattern!r} not found in the packaged TOML"
    return new


def test_modified_copy_loads_when_valid(tmp_path: Path, packaged_toml: str) -> None:
    # The control case for the error tests below: an unmodified copy loads.
    path = _write(tmp_path, packaged_toml)
    assert load_model(path) == default_model()
    faster = _sub(r"^femur = \{ value = [0-9.]+", "femur = { value = 100.0", packaged_toml)
    assert load_model(_write(tmp_path, faster)).femur_m == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("pattern", "repl", "field"),
    [
        pytest.param(r"^femur = .*\n", "", "leg.femur", id="missing-femur"),
        pytest.param(
            r"^femur = \{ value = [0-9.]+", "femur = { value = -113.2", "leg.femur", id="negative"
        ),
        pytest.param(
            r'^(femur = \{ value = [0-9.]+, unit = )"mm"', r'\1"furlong"', "leg.femur", id="unit"
        ),
        pytest.param(
            r"^(mount_angles = \{ value = )\[0\.0, ",
            r"\1[",
            "body.mount_angles",
            id="wrong-length",
        ),
        pytest.param(
            r"^(femur = \{ value = )[0-9.]+", r"\1[1.0, 2.0]", "leg.femur", id="list-for-scalar"
        ),
        pytest.param(r"^(femur = \{ value = )[0-9.]+", r'\1"long"', "leg.femur", id="not-a-number"),
        pytest.param(r"^rung_spacing = .*\n", "", "ladder.rung_spacing", id="missing-ladder"),
        pytest.param(
            r"^(rung_spacing = \{ value = )[0-9.]+", r"\g<1>0.0", "ladder.rung_spacing", id="zero"
        ),
        pytest.param(r"^schema = 1", "schema = 2", "schema", id="schema"),
        pytest.param(r"^schema = 1\n", "", "schema", id="no-schema"),
        pytest.param(r"^(elbow = \{ value = )1", r"\g<1>0", "leg.elbow", id="elbow"),
        pytest.param(
            r"^(hook_sides = \{ value = )\[-1,", r"\1[2,", "leg.hook_sides", id="hook-sides"
        ),
    ],
)
def test_bad_file_raises_geometry_error_naming_the_field(
    tmp_path: Path, packaged_toml: str, pattern: str, repl: str, field: str
) -> None:
    path = _write(tmp_path, _sub(pattern, repl, packaged_toml))
    with pytest.raises(GeometryError) as info:
        load_model(path)
    assert field in str(info.value)
    assert info.value.fix, "every GeometryError carries a fix hint"


def test_bad_toml_syntax_raises_geometry_error(tmp_path: Path, packaged_toml: str) -> None:
    path = _write(tmp_path, _sub(r"^femur = \{", "femur = {{", packaged_toml))
    with pytest.raises(GeometryError) as info:
        load_model(path)
    message = str(info.value)
    assert "TOML" in message
    assert str(path) in message


def test_missing_file_raises_geometry_error(tmp_path: Path) -> None:
    missing = tmp_path / "nope" / "asterisk.toml"
    with pytest.raises(GeometryError) as info:
        load_model(missing)
    assert str(missing) in str(info.value)


def test_geometry_error_is_an_asterisk_error() -> None:
    assert issubclass(GeometryError, AsteriskError)
    assert not issubclass(GeometryError, OSError)


# ------------------------------------------------------------------ replace / frozen


@pytest.mark.parametrize(
    "changes",
    [
        {"femur_m": -1.0},
        {"tibia_m": 0.0},
        {"mass_kg": float("nan")},
        {"coxa_m": -0.01},
        {"hook_sides": (1, 1, 1)},
        {"joint_min_rad": (1.0, 0.0, 0.0), "joint_max_rad": (0.0, 1.0, 1.0)},
        {"upper_rung_end_height_m": 10.0},
        {"link_masses_kg": (0.1, -0.01, 0.0)},
        {"link_masses_kg": (0.2, 0.2, 0.1)},  # six legs heavier than the robot
        {"link_masses_kg": (0.1, 0.1)},
    ],
)
def test_replace_validates(model: RobotModel, changes: dict) -> None:
    with pytest.raises(GeometryError):
        model.replace(**changes)


def test_replace_returns_changed_copy(model: RobotModel) -> None:
    other = model.replace(femur_m=0.2)
    assert other.femur_m == 0.2
    assert model.femur_m != 0.2
    assert other != model
    assert model.with_ladder(rung_spacing_m=0.25).ladder.rung_spacing_m == 0.25
    with pytest.raises(GeometryError, match=r"ladder\.rung_spacing"):
        model.with_ladder(rung_spacing_m=-0.25)


def test_model_is_frozen(model: RobotModel) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.femur_m = 1.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.ladder.rung_spacing_m = 1.0  # type: ignore[misc]
    assert model.femur_m != 1.0
