"""Fixtures of the link tests: a free-running SITL of either flavour on 127.0.0.1, and the controller's fakes.

The controller tests' fakes (``tests/controller/ctl_fakes.py``) are checked here too, so that folder
is put on ``sys.path`` the way pytest's rootdir import mode does for the folder of a test module.
"""

from __future__ import annotations

import socket
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from sitl.vehicle import SitlConfig, SitlVehicle

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "controller"))

from link_peers import FlatScene


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def free_running_sitl() -> Iterator[Callable[[str], int]]:
    """``start(flavour) -> port``: a SITL sending to ``udpout:127.0.0.1:port``; stopped at the end."""
    started: list[SitlVehicle] = []

    def start(flavour: str) -> int:
        port = free_udp_port()
        cfg = SitlConfig(mavlink_url=f"udpout:127.0.0.1:{port}", flavour=flavour, lockstep=False)
        sitl = SitlVehicle(FlatScene(), cfg)
        sitl.start()
        started.append(sitl)
        return port

    yield start
    for sitl in started:
        sitl.stop()
