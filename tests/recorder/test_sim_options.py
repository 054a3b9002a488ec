"""The sim backend's options: servo compliance and the hook's play, validated before a run."""

from __future__ import annotations

import pytest

from asterisk_logs.backend import Compliance
from asterisk_logs.errors import ParameterError
from asterisk_logs.log.load import open_log
from asterisk_logs.run import RunSpec
from recorder.backends import check_options, record, sim_settings
from sim.servo import ServoModel


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"compliance_slope": "0"}, "compliance slope 0"),
        ({"compliance_margin": "1.5"}, "whole servo counts"),
        ({"compliance_punch": "2000"}, "punch 2000"),
        ({"hook_gap_m": "x"}, "hook_gap_m"),
        ({"hook_gap_m": "0.5"}, "hook gap 0.5 m"),
    ],
)
def test_bad_sim_options_are_refused_by_name(options: dict[str, str], match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        check_options(RunSpec(backend_options=options))


def test_sim_options_set_the_servo_spring_and_the_hook_and_go_into_the_log(tmp_path) -> None:
    spec = RunSpec(
        duration_s=0.1, backend_options={"compliance_slope": "64", "hook_gap_m": "0.004"}
    )
    compliance, hook = sim_settings(spec)
    assert compliance is not None and (compliance.margin, compliance.slope) == (1, 64)
    assert hook is not None and hook.gap_m == 0.004
    assert sim_settings(RunSpec()) == (None, None)  # no options: the defaults, untouched
    record(spec, tmp_path / "run.mcap")
    log = open_log(tmp_path / "run.mcap")
    assert log.metadata["sim"]["compliance"] == "1,64,32"
    assert log.metadata["sim"]["hook_gap_m"] == "0.004"
    assert RunSpec.from_log(log.metadata) == spec  # a resim runs with the same options


def test_a_softer_slope_halves_the_ideal_spring() -> None:
    assert ServoModel(3.7, Compliance(slope=64)).kp == pytest.approx(ServoModel(3.7).kp / 2)
