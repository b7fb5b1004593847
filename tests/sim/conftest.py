"""Shared fixtures for the simulator tests: one PyBullet DIRECT client per test."""

from __future__ import annotations

import pytest

from sim._pybullet import pb


@pytest.fixture
def client():
    """A fresh DIRECT-mode PyBullet client, disconnected after the test."""
    cid = pb.connect(pb.DIRECT)
    yield cid
    pb.disconnect(cid)
