"""Recorder: drives a backend with a controller and writes MCAP logs."""

from __future__ import annotations

__all__: list[str] = []
