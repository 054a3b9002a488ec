"""Controllers by name: ``proposed``, ``previous``, or a user class as ``pkg.mod:Class`` or
``path/file.py:Class`` (looked up in a table, never chosen by if/elif).

A ``module:Class`` reference imports (runs) that code, so only a reference the user gave is
resolved that way. A reference read from a log is data: ``builtin_only=True`` resolves it in
:data:`REGISTRY` alone and refuses anything else (:class:`NotBuiltinError`) without importing.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from asterisk_logs.controllers.base import Controller, ControllerParams
from asterisk_logs.controllers.previous import TextReadingController, ThreeLegController
from asterisk_logs.controllers.proposed import ForceDistributionController
from asterisk_logs.errors import RegistryError
from asterisk_logs.geometry import RobotModel

__all__ = ["REGISTRY", "NotBuiltinError", "make_controller", "params_type_of", "resolve"]

REGISTRY: dict[str, type[Any]] = {
    ForceDistributionController.name: ForceDistributionController,
    ThreeLegController.name: ThreeLegController,
    TextReadingController.name: TextReadingController,
}
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_HINT = "use proposed, previous, previous-text, package.module:Class or path/to/file.py:Class"


class NotBuiltinError(RegistryError):
    """A reference that must name a built-in controller (one read from a log) names another."""

    def __init__(self, reference: str, fix: str = "") -> None:
        self.reference = reference
        super().__init__(
            f"controller {reference!r} is not built in ({', '.join(REGISTRY)})",
            fix or "give the controller's code yourself as path/to/file.py:Class",
        )


def _load_file(path_text: str) -> Any:
    path = Path(path_text)
    if not path.is_file():
        raise RegistryError(f"controller file {path_text} does not exist", "check the path")
    name = f"asterisk_user_{abs(hash(path.resolve()))}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise RegistryError(f"cannot import {path_text}", "give a Python source file (.py)")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as err:
        raise RegistryError(
            f"importing {path_text} failed: {err!r}", "fix the error in that file"
        ) from err
    return module


def resolve(reference: str, *, builtin_only: bool = False) -> type[Any]:
    """Return the controller class for a registry name or a ``module:Class`` reference.

    ``builtin_only``: the reference does not come from the user (a log's metadata): only a
    :data:`REGISTRY` name resolves; anything else raises :class:`NotBuiltinError` and nothing is
    imported or executed.
    """
    if reference in REGISTRY:
        return REGISTRY[reference]
    if builtin_only:
        raise NotBuiltinError(reference)
    target, sep, cls_name = reference.rpartition(":")
    if not sep or not target or not _IDENT.match(cls_name):
        raise RegistryError(f"unknown controller {reference!r}", _HINT)
    if target.endswith(".py") or "/" in target or "\\" in target:
        module = _load_file(target)
    else:
        if not all(_IDENT.match(part) for part in target.split(".")):
            raise RegistryError(f"{target!r} is not a module name", _HINT)
        try:
            module = importlib.import_module(target)
        except ImportError as err:
            raise RegistryError(
                f"cannot import module {target!r} ({err})",
                "install it, or give path/to/file.py:Class instead",
            ) from err
    cls = getattr(module, cls_name, None)
    if not isinstance(cls, type):
        raise RegistryError(f"{target} has no class {cls_name!r}", "check the class name")
    missing = [m for m in ("step", "reset", "state", "params") if not hasattr(cls, m)]
    if missing:
        raise RegistryError(
            f"{reference} is not a controller (missing {', '.join(missing)})",
            "subclass ForceDistributionController or implement the Controller protocol",
        )
    return cls


def make_controller(
    reference: str,
    model: RobotModel,
    overrides: Mapping[str, float | str] | None = None,
    *,
    builtin_only: bool = False,
) -> Controller:
    """Build a controller by name with parameters overridden by name (``{"K1z": 0.2}``).

    ``builtin_only``: see :func:`resolve` (for a reference read from a log).
    """
    cls = resolve(reference, builtin_only=builtin_only)
    params = params_type_of(cls, reference)().with_overrides(overrides or {})
    controller: Controller = cls(model, params)
    return controller


def params_type_of(cls: type[Any], reference: str) -> type[ControllerParams]:
    """The parameters dataclass a controller class declares (``params_type``); a user's class
    without one is refused with the fix."""
    params_type = getattr(cls, "params_type", None)  # a user's class: checked, not trusted
    if not (isinstance(params_type, type) and issubclass(params_type, ControllerParams)):
        raise RegistryError(
            f"{reference} has no params_type (a ControllerParams dataclass)",
            "set params_type = YourParams on the class",
        )
    return params_type
