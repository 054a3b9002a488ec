"""The MCAP log, in one package: the format (``schema``), the codecs (``cdr``, ``encode``), the
writer (``writer``, ``mcap_chunks``), the reader and loader (``scan``, ``walk``, ``load``), and
the tools over a file (``summary``, ``export``, ``recover``)."""

from __future__ import annotations
