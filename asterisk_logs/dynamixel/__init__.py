"""The Dynamixel DX-117 side: control table and conversions; the backend."""

from __future__ import annotations
