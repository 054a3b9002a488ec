"""Simulation backends: MuJoCo model of ASTERISK on the ladder (issue 3) and the bus emulator."""

from __future__ import annotations

__all__: list[str] = []
