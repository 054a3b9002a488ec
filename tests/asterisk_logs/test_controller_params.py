"""Controller parameters by name (overrides, units, sources) and the registry of controllers."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from asterisk_logs.controllers import (
    ForceDistributionController,
    ProposedParams,
    ThreeLegController,
    make_controller,
    parse_overrides,
    resolve,
)
from asterisk_logs.errors import ParameterError, RegistryError
from tests.asterisk_logs.controller_cases import MODEL, NAMES, Q0


# ------------------------------------------------------------ parameters, registry
def test_overrides_by_name_and_errors() -> None:
    ctl = make_controller("proposed", MODEL, parse_overrides(["K1z=0.2", "r=0.03"]))
    assert isinstance(ctl.params, ProposedParams)
    assert ctl.params.K1z == 0.2 and ctl.params.r == 0.03 and ctl.params.K1x == 0.1
    with pytest.raises(ParameterError, match="unknown parameter 'K9'"):
        make_controller("proposed", MODEL, {"K9": 1})
    with pytest.raises(ParameterError, match="not a number"):
        make_controller("previous", MODEL, {"K3": "fast"})
    with pytest.raises(ParameterError, match="NAME=VALUE"):
        parse_overrides(["K1z"])
    with pytest.raises(ParameterError, match="b1"):
        ProposedParams(b1=0.1, b2=0.2)


def test_every_parameter_has_unit_and_source() -> None:
    for name in NAMES:
        for p in make_controller(name, MODEL).params.describe():
            assert p["unit"] and p["source"], p


def test_registry_resolves_user_classes(tmp_path: Path) -> None:
    assert resolve("proposed") is ForceDistributionController
    assert resolve("asterisk_logs.controllers.previous:ThreeLegController") is ThreeLegController
    user = tmp_path / "my_ctl.py"
    user.write_text(
        textwrap.dedent("""
        import numpy as np
        from asterisk_logs.controllers import ForceDistributionController

        class Stiff(ForceDistributionController):
            name = "stiff"

            def force_margin(self, s_z, e_x):
                return s_z * 1.0
    """)
    )
    cls = resolve(f"{user}:Stiff")
    ctl = make_controller(f"{user}:Stiff", MODEL, {"K1z": 0.3})
    assert type(ctl).__name__ == "Stiff" and issubclass(cls, ForceDistributionController)
    ctl.reset(Q0)
    ctl.step(Q0, 0.0)
    np.testing.assert_array_equal(ctl.state.f_m, ctl.state.s_z)


@pytest.mark.parametrize(
    "ref",
    [
        "nosuch",
        "bad::x",
        "os.path:",
        "no_such_module_xyz:Cls",
        "asterisk_logs.geometry:Nope",
        "asterisk_logs.geometry:RobotModel",
        "/nonexistent/file.py:Cls",
        "a-b:Cls",
    ],
)
def test_registry_rejects_bad_references(ref: str) -> None:
    with pytest.raises(RegistryError):
        make_controller(ref, MODEL)
