"""Every benchmark area names functions that exist (a typo would only show when someone runs that area)."""

from __future__ import annotations

import importlib

import pytest

from workers.bench import BENCHMARKS


@pytest.mark.parametrize("area", sorted(BENCHMARKS))
def test_every_area_names_functions_that_exist(area):
    for target in BENCHMARKS[area]:
        module, function = target.split(":")
        assert callable(getattr(importlib.import_module(module), function)), target
