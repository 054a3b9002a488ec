"""The campaign's local cluster: started in the background, its workers warmed before their
first task, its dashboard served on 127.0.0.1 and its address told to the progress."""

from __future__ import annotations

import socket
import sys
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import pytest

from asterisk_logs.campaign import CampaignError, CampaignSpec, Progress, run_campaign
from asterisk_logs.campaign.cluster import TASK_MODULES, ClusterStart, dashboard_link


def _imported(names: tuple[str, ...]) -> list[str]:
    return [n for n in names if n in sys.modules]


def _other_address() -> str | None:
    """This machine's address on its network (None when it has only loopback)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # no packet is sent: this picks the outgoing address
            address = str(s.getsockname()[0])
        except OSError:
            return None
    return None if address.startswith("127.") else address


def test_a_local_worker_is_warm_and_its_dashboard_answers_on_loopback_only() -> None:
    start = ClusterStart(1, None, True, "10s")
    try:
        client = start.client()
        # Before any task: the worker process imported what a task needs when it started.
        (imported,) = client.run(_imported, TASK_MODULES).values()
        assert imported == list(TASK_MODULES)
        link = dashboard_link(client, local=True)
        assert link is not None and link.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(link, timeout=30) as page:
            assert page.status == 200 and b"Dask" in page.read()
        where = _other_address()
        if where is not None:
            port = urlsplit(link).port
            with pytest.raises(OSError), socket.create_connection((where, port), timeout=2):
                pass
    finally:
        start.close()
    with pytest.raises(urllib.error.URLError):
        urllib.request.urlopen(link, timeout=5)


def test_the_progress_is_told_the_dashboard_and_a_bad_run_stops_the_start(
    tmp_path: Path,
) -> None:
    class Tell(Progress):
        link: Any = "not told"

        def start(self, total: int, skipped: int, dashboard: str | None) -> None:
            Tell.link = dashboard
            with urllib.request.urlopen(str(dashboard), timeout=30) as page:
                assert page.status == 200

    spec = CampaignSpec.from_dict({"base": {"scenario": "hold", "duration": 0.1}})
    run_campaign(spec, tmp_path / "camp", workers=1, processes=False, progress=Tell())
    assert str(Tell.link).startswith("http://127.0.0.1:") and str(Tell.link).endswith("/status")
    # The first run is valid, so the cluster starts; the second is refused, nothing written.
    bad = CampaignSpec.from_dict({"base": {"scenario": "hold"}, "grid": {"K1z": [0.1, 9]}})
    with pytest.raises(CampaignError, match="K1z"):
        run_campaign(bad, tmp_path / "bad", workers=1, processes=False)
    assert not (tmp_path / "bad").exists()
