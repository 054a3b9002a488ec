"""Recorder: drives a backend with a controller and writes MCAP logs (issue 4; thin until then)."""

from __future__ import annotations

__all__: list[str] = []
