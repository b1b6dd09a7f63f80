"""Shared fixtures. Tests with real processes use loopback only, free ports, and wait on events, not sleeps."""

from __future__ import annotations

import pytest

from tests.support.processes import RouterProcess


@pytest.fixture
def router():
    """A ``pushlab router`` process on a free loopback port (its endpoint is ``router.endpoint``)."""
    process = RouterProcess()
    yield process
    process.close()
