"""Simulation backends: MuJoCo model of ASTERISK on the ladder, and the bus emulator."""

from __future__ import annotations

__all__: list[str] = []
