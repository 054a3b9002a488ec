"""The Dynamixel DX-117 side: control table and conversions; the backend (issue 6)."""

from __future__ import annotations
