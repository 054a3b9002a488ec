"""Replay: re-runs logged experiments through (modified) controllers, and views (issue 5)."""

from __future__ import annotations

__all__: list[str] = []
