"""Every Python example of docs/architecture.md runs as written (each in a fresh process, in
an empty folder)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
EXAMPLES = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


def test_the_page_has_an_example_per_extension_point() -> None:
    text = "\n".join(EXAMPLES)
    for needle in ("REGISTRY[", "BACKENDS[", "float64_channel(", "VIEWS.append("):
        assert needle in text, needle


@pytest.mark.parametrize("code", EXAMPLES, ids=[f"example{i}" for i in range(len(EXAMPLES))])
def test_example_runs(code: str, tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-3000:]


def _anchors(page: Path) -> set[str]:
    """GitHub's anchors of a page's headings."""
    heads = re.findall(r"^#+ (.+)$", page.read_text(), flags=re.M)
    return {re.sub(r"[^\w\- ]", "", h).strip().lower().replace(" ", "-") for h in heads}


def test_every_parameter_source_that_names_a_section_finds_it() -> None:
    from asterisk_logs.controllers import REGISTRY, make_controller  # noqa: PLC0415
    from asterisk_logs.gait.params import GaitParams  # noqa: PLC0415
    from asterisk_logs.geometry import default_model  # noqa: PLC0415

    model = default_model()
    described = {name: make_controller(name, model).params.describe() for name in REGISTRY}
    described["gait"] = GaitParams().describe()
    for name, params in described.items():
        for p in params:
            source = str(p["source"])
            assert len(source) <= 80 and "\n" not in source, (name, p["name"])
            for page, anchor in re.findall(r"(docs/[\w-]+\.md)#([\w-]+)", source):
                assert anchor in _anchors(ROOT / page), (p["name"], source)
