"""Key-expression matching follows Zenoh's rules for * and **."""

import pytest

from bus.keys import key_matches


@pytest.mark.parametrize("expr, key, expected", [
    ("pushlab/**", "pushlab/c/sim/clock", True),
    ("pushlab/**", "pushlab", True),
    ("pushlab/*/sim/clock", "pushlab/c1/sim/clock", True),
    ("pushlab/*/sim/clock", "pushlab/c1/x/sim/clock", False),
    ("pushlab/*/sensors/**", "pushlab/c1/sensors/camera/color", True),
    ("pushlab/c1/sim/clock", "pushlab/c1/sim/clock", True),
    ("pushlab/c1/sim/clock", "pushlab/c2/sim/clock", False),
    ("pushlab/**/color", "pushlab/c1/sensors/camera/color", True),
    ("pushlab/**", "pushlab/@admin/x", False),
    ("other/**", "pushlab/c/sim/clock", False),
])
def test_matching(expr, key, expected):
    assert key_matches(expr, key) is expected
