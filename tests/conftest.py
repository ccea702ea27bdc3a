"""Shared fixtures. Real data is found via $UAV_TRACKER_DATA or ../shared/data next to the repo."""

from __future__ import annotations

from pathlib import Path

import pytest
from data_kit import data_root


def _sequence(rel: str) -> Path:
    path = data_root() / rel
    if not (path / "gt.txt").is_file():
        pytest.skip(f"real data not present: {path}")
    return path


@pytest.fixture(scope="session")
def pets_s2l2_dir() -> Path:
    return _sequence("PETS2009/S2L2")


@pytest.fixture(scope="session")
def tud_dir() -> Path:
    return _sequence("MOT15/TUD-Stadtmitte")


@pytest.fixture(scope="session")
def uav123_person11_dir() -> Path:
    return _sequence("UAV123/person11")


@pytest.fixture(scope="session")
def uav123_group1_1_dir() -> Path:
    return _sequence("UAV123/group1_1")
