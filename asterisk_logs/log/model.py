"""The robot and ladder a log was recorded with."""

from __future__ import annotations

import dataclasses
import math

from asterisk_logs.geometry import RobotModel, model_from_text
from asterisk_logs.log.load import Log
from asterisk_logs.log.scan import LogFormatError

__all__ = ["recorded_model"]


def recorded_model(log: Log) -> RobotModel:
    """The log's ``geometry.toml`` attachment with the ladder its run used.

    The attachment is the geometry file; a run may change the ladder (``--l``: the rung
    spacing), and the ``robot_geometry`` metadata record holds the values it ran with. Raises
    :class:`~asterisk_logs.log.errors.MissingAttachmentError` (a KeyError) without the
    attachment, :class:`LogFormatError` for an attachment that is not UTF-8 or a ladder value
    that is not a positive number.
    """
    attached = log.attachment("geometry.toml")
    try:
        text = attached.decode()
    except UnicodeDecodeError as err:
        raise LogFormatError(
            f"{log.path}: the geometry.toml attachment is not UTF-8 text (byte {err.start})",
            "record the log again, or give the geometry file with --geometry",
        ) from err
    model = model_from_text(text, f"{log.path}:geometry.toml")
    meta = log.metadata.get("robot_geometry", {})
    changes: dict[str, float] = {}
    for f in dataclasses.fields(model.ladder):
        raw = meta.get(f"ladder.{f.name}")
        if raw is None:
            continue
        try:
            value = float(raw)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise LogFormatError(
                f"{log.path}: robot_geometry ladder.{f.name} = {raw!r} is not a positive number",
                "record the log again (the metadata record was damaged)",
            )
        changes[f.name] = value
    return model.with_ladder(**changes) if changes else model
