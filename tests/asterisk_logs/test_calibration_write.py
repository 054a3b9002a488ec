"""`asterisk calibrate --write` writes a geometry file that loads back with the fitted values."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pytest

from asterisk_logs import default_model, load_model
from asterisk_logs.cli.calibrate import write_fitted
from asterisk_logs.errors import GeometryError


def test_written_geometry_loads_with_new_values(tmp_path: Path) -> None:
    src = resources.files("asterisk_logs").joinpath("data/asterisk.toml").read_text("utf-8")
    fitted = default_model().replace(femur_m=0.1111, upper_rung_end_height_m=-0.0123)
    out = tmp_path / "refit.toml"
    write_fitted(fitted, src, out)
    back = load_model(out)
    assert back.femur_m == pytest.approx(0.1111, abs=1e-9)
    assert back.upper_rung_end_height_m == pytest.approx(-0.0123, abs=1e-9)
    assert back.tibia_m == pytest.approx(default_model().tibia_m)


def test_write_refuses_a_file_without_the_entries(tmp_path: Path) -> None:
    with pytest.raises(GeometryError, match=r"body\.radius"):
        write_fitted(default_model(), "schema = 1\n", tmp_path / "x.toml")
