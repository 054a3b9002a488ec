"""Replay: re-runs logged experiments through (modified) controllers, and views."""

from __future__ import annotations

__all__: list[str] = []
