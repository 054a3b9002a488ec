"""The registry's two paths: any reference for the user, built-in names only for a log's."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from asterisk_logs.controllers import (
    REGISTRY,
    ForceDistributionController,
    NotBuiltinError,
    make_controller,
    resolve,
)
from asterisk_logs.errors import AsteriskError, RegistryError
from asterisk_logs.geometry import default_model


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_builtin_names_resolve_on_both_paths(name: str) -> None:
    assert resolve(name, builtin_only=True) is resolve(name) is REGISTRY[name]
    assert type(make_controller(name, default_model(), builtin_only=True)) is REGISTRY[name]


@pytest.mark.parametrize("kind", ["file", "module"])
def test_builtin_only_imports_nothing(
    kind: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    marker = tmp_path / "marker"
    name = f"asterisk_registry_probe_{kind}"
    code = tmp_path / f"{name}.py"
    code.write_text(
        "from pathlib import Path\n"
        "from asterisk_logs.controllers import ForceDistributionController\n"
        f"Path({str(marker)!r}).write_text('ran')\n"
        "class C(ForceDistributionController):\n"
        "    pass\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    ref = f"{code}:C" if kind == "file" else f"{name}:C"
    with pytest.raises(NotBuiltinError, match="not built in") as info:
        make_controller(ref, default_model(), builtin_only=True)
    assert isinstance(info.value, RegistryError) and isinstance(info.value, AsteriskError)
    assert info.value.reference == ref
    assert not marker.exists() and name not in sys.modules
    # The user's own reference, on the default path, does run it.
    assert issubclass(resolve(ref), ForceDistributionController)
    assert marker.read_text() == "ran"


@pytest.mark.parametrize("ref", ["", "nosuch", "os:system", "/tmp/x.py:X"])
def test_builtin_only_refuses_every_other_reference(ref: str) -> None:
    with pytest.raises(NotBuiltinError):
        resolve(ref, builtin_only=True)
