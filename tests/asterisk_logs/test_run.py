"""The run description: validated, serialised and hashed the same way every time, written to a
log and read back from it."""

from __future__ import annotations

from pathlib import Path

import pytest

from asterisk_logs.errors import ParameterError
from asterisk_logs.log.load import open_log
from asterisk_logs.run import RUN_SPEC_RECORD, RunSpec
from recorder.backends import check_options, record
from tests.golden import DATA


def test_the_json_round_trip_is_exact_and_the_hash_stable() -> None:
    spec = RunSpec.from_settings(
        ["K1z=0.3", "swing_speed=0.1"], scenario="climb", rungs=2, seed=4, servo="realistic"
    )
    assert dict(spec.overrides) == {"K1z": "0.3"}
    assert dict(spec.gait_overrides) == {"swing_speed": "0.1"}
    again = RunSpec.from_json(spec.to_json())
    assert again == spec
    assert again.content_hash() == spec.content_hash()
    # The order overrides are given in is not part of the run.
    swapped = RunSpec(overrides=(("r", "0.02"), ("K1z", "0.3")))
    assert swapped.content_hash() == RunSpec(overrides={"K1z": "0.3", "r": "0.02"}).content_hash()
    # Pinned: the default run's hash changes only when the description's form does.
    assert RunSpec().to_json() == (
        '{"backend":"sim","backend_options":{},"controller":"proposed","duration_s":null,'
        '"gait_overrides":{},"geometry":null,"overrides":{},"rung_spacing_m":null,"rungs":null,'
        '"scenario":"paper-lift","seed":null,"servo":"ideal","version":1}'
    )


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"scenario": "fly"}, "unknown scenario"),
        ({"servo": "magic"}, "servo model"),
        ({"rungs": 2}, "--rungs 2 with --scenario paper-lift"),
        ({"rung_spacing_m": 0.05}, "rung spacing"),
        ({"duration_s": -1.0}, "--duration"),
        ({"duration_s": float("inf")}, "--duration"),
        ({"duration_s": "long"}, "give a number for duration_s"),
        ({"seed": 0}, "give a whole seed >= 1"),
        ({"seed": 1.5}, "give a whole number for seed"),
        ({"scenario": "climb", "rungs": 0}, "give a whole rungs >= 1"),
        ({"backend": "dynamixel", "seed": 3}, "a seed perturbs the simulated world"),
        ({"gait_overrides": {"swing_speed": "1"}}, "apply to --scenario climb only"),
    ],
)
def test_a_bad_description_is_refused(fields: dict[str, object], message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        RunSpec(**fields)  # type: ignore[arg-type]


def test_backend_options_are_checked_against_the_table() -> None:
    check_options(RunSpec(backend="dynamixel", backend_options={"port": "/dev/ttyUSB0"}))
    with pytest.raises(ParameterError, match="--port with --backend sim"):
        check_options(RunSpec(backend_options={"port": "/dev/ttyUSB0"}))
    with pytest.raises(ParameterError, match="unknown backend"):
        check_options(RunSpec(backend="ros"))
    with pytest.raises(ParameterError, match="--realistic with --backend dynamixel"):
        check_options(RunSpec(backend="dynamixel", servo="realistic"))


def test_a_log_keeps_its_description(tmp_path: Path) -> None:
    spec = RunSpec.from_settings(["K1z=0.2"], scenario="hold", duration_s=0.2)
    result = record(spec, tmp_path / "run.mcap")
    log = open_log(result.path)
    assert log.metadata[RUN_SPEC_RECORD]["sha256"] == spec.content_hash()
    assert RunSpec.from_log(log.metadata) == spec
    assert log.metadata["controller"]["ref"] == "proposed"


def test_an_older_log_gives_its_description_from_its_records() -> None:
    spec = RunSpec.from_log(open_log(DATA / "climb-1.mcap").metadata)
    assert (spec.scenario, spec.rungs, spec.controller, spec.servo) == (
        "climb",
        1,
        "proposed",
        "ideal",
    )
    assert spec.rung_spacing_m == 0.3
    assert spec.overrides == ()  # recorded with the defaults


def test_equal_runs_hash_equal_whatever_the_numbers_form() -> None:
    assert RunSpec(scenario="hold", duration_s=5).content_hash() == (
        RunSpec(scenario="hold", duration_s=5.0).content_hash()
    )
    climb = RunSpec(scenario="climb", rungs="3", seed=2.0)  # type: ignore[arg-type]
    assert (climb.rungs, climb.seed) == (3, 2)
    assert climb.content_hash() == RunSpec(scenario="climb", rungs=3, seed=2).content_hash()


def test_an_older_log_gives_its_overrides_and_refuses_an_unknown_scenario(tmp_path: Path) -> None:
    log = open_log(
        record(
            RunSpec.from_settings(["K1z=0.2"], scenario="hold", duration_s=0.2),
            tmp_path / "run.mcap",
        ).path
    )
    older = {k: v for k, v in log.metadata.items() if k != RUN_SPEC_RECORD}
    assert RunSpec.from_log(older).overrides == (("K1z", "0.2"),)
    with pytest.raises(ParameterError, match="unknown scenario"):
        RunSpec.from_log({**older, "run": {**older["run"], "scenario": "fly"}})


def test_a_replayed_log_does_not_carry_its_sources_description(tmp_path: Path) -> None:
    from asterisk_logs.cli import main  # noqa: PLC0415

    source = record(RunSpec(scenario="hold", duration_s=0.2), tmp_path / "run.mcap").path
    assert RUN_SPEC_RECORD in open_log(source).metadata
    out = tmp_path / "replayed.mcap"
    assert main(["replay", str(source), "--set", "K1z=0.3", "--out", str(out)]) == 0
    meta = open_log(out).metadata
    assert RUN_SPEC_RECORD not in meta and meta["replay"]["source_sha256"]
