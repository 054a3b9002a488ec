"""The MCAP log: format (schema), fixed-layout CDR codecs, and the pandas loader."""

from __future__ import annotations
