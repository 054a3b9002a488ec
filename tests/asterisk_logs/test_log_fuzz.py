"""Fuzz: damaged and hostile logs through info, export, recover (and replay, view).

Invariants: never a traceback, a hang or more than 1 GiB; ``info`` exits 0 only for intact
bytes (every byte of a log is under a CRC); ``recover`` writes nothing or a file its own
``info`` reads (exit 0 or 3), holding at least every message of the base's chunks that survived
intact.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import resource
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from asterisk_logs.cli import main
from asterisk_logs.controllers import make_controller
from asterisk_logs.geometry import default_model
from asterisk_logs.log.read import scan
from asterisk_logs.log.writer import LogWriter
from asterisk_logs.scenarios import hold
from recorder.simulated import record_sim
from tests.asterisk_logs.log_mutants import Case, crafted, mutants, records

#: Seconds one case may take through every tool (a hang is far beyond it).
CASE_S = 20.0
GIB = 2**30


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """A short recorded hold rewritten in 16 KiB chunks: many chunks to damage."""
    d = tmp_path_factory.mktemp("fuzz")
    model = default_model()
    rec = record_sim(model, make_controller("proposed", model), "proposed", hold(0.6), d / "r.mcap")
    s = scan(rec.path)
    out = d / "base.mcap"
    with LogWriter(out, topics=()) as w:
        w._mcap._chunk_size = 16384
        ids = w.copy_channels(list(s.channels.values()))
        for name, meta in s.metadata.items():
            w.add_metadata(name, meta)
        for a in s.attachments:
            w.add_attachment(a.name, a.media_type, bytes(a.data), a.log_time)
        rows = sorted(
            (t, k, i) for k, ch in enumerate(s.channels.values()) for i, t in enumerate(ch.times)
        )
        payloads = [s.payloads(ch) for ch in s.channels.values()]
        for t, k, i in rows:
            w.write_channel(ids[k], t, bytes(payloads[k][i]))
    return out.read_bytes()


def _run(argv: list[str]) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    with (
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
        warnings.catch_warnings(),
    ):
        warnings.simplefilter("ignore")
        code = main(argv)
    text = err.getvalue()
    assert "Traceback" not in text, (argv, text)
    return code, text


def _check(case: Case, d: Path, export: bool = True) -> None:
    t0 = time.monotonic()
    path = d / "case.mcap"
    path.write_bytes(case.data)
    code, err = _run(["info", str(path)])
    assert code in (0, 2, 3), (case.name, code, err)
    assert (code == 0) == case.intact, (case.name, code, err)
    if export:
        out = d / "tables"
        code, err = _run(["export", str(path), "--format", "csv", "--out", str(out), "--force"])
        assert code in (0, 2), (case.name, code, err)
        assert (code == 0) == case.intact, (case.name, code, err)
    fixed = d / "fixed.mcap"
    fixed.unlink(missing_ok=True)
    code, err = _run(["recover", str(path), "--out", str(fixed)])
    assert code in (0, 2, 3), (case.name, code, err)
    if code == 2:
        assert not fixed.exists(), case.name
        assert case.intact_messages == 0, (case.name, err)
    else:
        back, err = _run(["info", str(fixed)])
        assert back in (0, 3), (case.name, back, err)
        kept = scan(fixed).message_count
        assert kept >= case.intact_messages, (case.name, kept, case.intact_messages)
    assert time.monotonic() - t0 < CASE_S, case.name


def _peak_rss() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def test_a_sample_of_mutants(base: bytes, tmp_path: Path) -> None:
    cases = list(mutants(base, 40, seed=16))
    assert any(c.intact_messages for c in cases)
    for case in cases:
        _check(case, tmp_path)
    assert _peak_rss() < GIB


@pytest.mark.slow
def test_a_thousand_mutants(base: bytes, tmp_path: Path) -> None:
    for k, case in enumerate(mutants(base, 1000, seed=1016)):
        _check(case, tmp_path, export=k % 4 == 0)
    assert _peak_rss() < GIB


def test_crafted_hostile_logs(tmp_path: Path) -> None:
    """Valid files with hostile content: clean exits, recover keeps every message."""
    for name, path in crafted(tmp_path):
        code, err = _run(["info", str(path)])
        assert code in (0, 2, 3), (name, code, err)
        code, err = _run(["export", str(path), "--out", str(tmp_path / "t"), "--force"])
        assert code in (0, 2), (name, code, err)
        fixed = tmp_path / "fixed.mcap"
        fixed.unlink(missing_ok=True)
        code, err = _run(["recover", str(path), "--out", str(fixed)])
        assert code in (0, 2, 3), (name, code, err)
        if code != 2:
            back, err = _run(["info", str(fixed)])
            assert back in (0, 3), (name, back, err)
            source = scan(path)
            assert scan(fixed).message_count == source.message_count, name


def test_replay_and_view_on_a_sample(base: bytes, tmp_path: Path) -> None:
    """Damaged logs are refused by replay and view with a clean error."""
    cases = [c for c in mutants(base, 8, seed=61) if not c.intact]
    crafted_paths = [p for _, p in crafted(tmp_path)][:8]
    for k, case in enumerate(cases):
        path = tmp_path / f"m{k}.mcap"
        path.write_bytes(case.data)
        crafted_paths.append(path)
    for path in crafted_paths:
        for argv in (["replay", str(path)], ["view", str(path), "--save", str(tmp_path / "v.rrd")]):
            code, err = _run(argv)
            assert code == 2 and err.startswith("error: "), (argv, code, err)


def test_the_command_line_on_hostile_logs(base: bytes, tmp_path: Path) -> None:
    """Subprocesses: no signal, no hang, no traceback."""
    paths = [p for _, p in crafted(tmp_path)][:2]
    for k, case in enumerate(mutants(base, 2, seed=5)):
        paths.append(tmp_path / f"m{k}.mcap")
        paths[-1].write_bytes(case.data)
    for path in paths:
        for verb in ("info", "recover"):
            extra = ["--out", str(tmp_path / "f.mcap"), "--force"] if verb == "recover" else []
            proc = subprocess.run(
                [sys.executable, "-m", "asterisk_logs", verb, str(path), *extra],
                capture_output=True,
                text=True,
                timeout=120,
                check=False,
            )
            assert proc.returncode in (0, 2, 3), (path, proc.returncode, proc.stderr)
            assert "Traceback" not in proc.stderr, proc.stderr


def test_a_chunk_hidden_by_a_damaged_index_before_it_is_kept(base: bytes, tmp_path: Path) -> None:
    """A byte lost inside the message index before a chunk: the index still reads, but its
    length now ends inside the chunk, and what is read there fails (with some chunks'
    lengths, as a known record). The chunk that the index's span hid is found again."""
    recs = records(base)
    pairs = [
        (a, b)
        for a, b in itertools.pairwise(recs)
        if a.opcode == 0x07 and b.opcode == 0x06 and b.messages
    ]
    assert len(pairs) >= 4
    path = tmp_path / "x.mcap"
    for index, chunk in pairs:
        for at in range(15, index.end - index.start, 8):
            data = base[: index.start + at] + base[index.start + at + 1 :]
            path.write_bytes(data)
            intact = sum(r.messages for r in recs if r.messages and base[r.start : r.end] in data)
            assert base[chunk.start : chunk.end] in data
            assert scan(path).message_count >= intact, (index.start, at)
