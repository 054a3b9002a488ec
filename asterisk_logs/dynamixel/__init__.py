"""The Dynamixel DX-117 side: control table and conversions, the backend, the bus emulator."""

from __future__ import annotations
