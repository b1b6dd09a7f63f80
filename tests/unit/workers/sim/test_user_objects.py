"""Users' own objects: directories of object files on ``PUSHLAB_OBJECT_PATH``, searched before the library."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from schemas.sim import SpawnRequest
from schemas.topics import SIM_SPAWN
from tests.unit.workers.sim.test_arm_motions import Ticks, _hand, _pose
from tests.unit.workers.sim.test_worker import client  # noqa: F401  (the fixture)
from workers.sim.objects import LIBRARY_DIR, OBJECT_PATH_VARIABLE, ObjectError, get_object, load_library

CRATE = """name: user_crate
description: a user's crate, not in the library
mass_kg: 0.4
color: [0.2, 0.6, 0.3]
parts:
  - shape: box
    size_m: [0.12, 0.08, 0.10]
    xyz_m: [0, 0, 0.05]
"""


@pytest.fixture
def user_objects(tmp_path, monkeypatch):
    folder = tmp_path / "my_objects"
    folder.mkdir()
    (folder / "user_crate.yaml").write_text(CRATE)
    monkeypatch.setenv(OBJECT_PATH_VARIABLE, str(folder))
    return folder


def test_an_object_on_the_path_joins_the_library(user_objects):
    library = load_library()
    assert get_object("user_crate", library).mass_kg == 0.4
    assert "food_box" in library  # the library is still searched after the path


def test_a_name_on_the_path_shadows_the_librarys_and_a_warning_says_which_file_wins(user_objects, caplog):
    (user_objects / "food_box.yaml").write_text(CRATE.replace("user_crate", "food_box").replace("0.4", "0.9"))
    with caplog.at_level(logging.WARNING, logger="pushlab.sim.objects"):
        library = load_library()
    assert library["food_box"].mass_kg == 0.9
    warning = next(r.getMessage() for r in caplog.records if "food_box" in r.getMessage())
    assert str(user_objects / "food_box.yaml") in warning and str(LIBRARY_DIR / "food_box.yaml") in warning


def test_a_broken_file_on_the_path_names_the_file_and_the_field(user_objects):
    (user_objects / "bad.yaml").write_text("name: bad\nmass_kg: 1\nparts: [{shape: box, size_m: [0.1, 0.1]}]\n")
    with pytest.raises(ObjectError, match=r"bad\.yaml.*parts\[0\]\.size_m"):
        load_library()


def test_a_missing_directory_on_the_path_is_refused(tmp_path, monkeypatch):
    monkeypatch.setenv(OBJECT_PATH_VARIABLE, str(tmp_path / "nowhere"))
    with pytest.raises(ObjectError, match="nowhere is not a directory"):
        load_library()


def test_an_object_from_the_path_spawns_and_is_pushed_in_the_simulator(user_objects, client):  # noqa: F811
    c = client(lockstep_timeout_s=5.0)
    ticks = Ticks(c)
    centre = np.array([0.72, -0.2, c.sim.world.config.table_height_m])
    object_id = c.bus.query(SIM_SPAWN, SpawnRequest(name="user_crate", x_m=centre[0], y_m=centre[1]),
                            timeout_s=10).object_ids[0]
    assert object_id.startswith("user_crate")
    start = centre - np.array([0.06 + 0.04, 0.0, 0.0])
    fingers = (0.0, 0.35, 0.0)
    ticks.until_arrived(**_pose(start + [0, 0, 0.12], fingers))
    ticks.until_arrived(**_pose(start + [0, 0, 0.05], fingers), speed_mps=0.05)
    before = c.truth[-1].objects[0].pose.position
    for _ in range(72):  # 12 cm of hand travel along +x, the first 4 cm to the crate
        ticks.send(v_x_mps=0.05, v_y_mps=0.0)
    ticks.until_arrived(**_pose(_hand(c.states["r"][-1]) + [0, 0, 0.1], fingers))
    after = c.truth[-1].objects[0].pose.position
    assert after.x - before.x > 0.05 and abs(after.y - before.y) < 0.02, (before, after)



def test_the_example_objects_in_datasets_load_from_the_path_with_their_origin_at_the_footprints_centre(monkeypatch):
    examples = Path(__file__).resolve().parents[4] / "datasets" / "objects"
    monkeypatch.setenv(OBJECT_PATH_VARIABLE, str(examples))
    library = load_library()
    names = sorted(path.stem for path in examples.glob("*.yaml"))
    assert "l_bracket" in names
    for name in names:
        assert not (LIBRARY_DIR / f"{name}.yaml").exists(), f"{name} is an example outside the library"
        lower, upper = get_object(name, library).extent_m
        assert np.allclose((lower[:2] + upper[:2]) / 2, 0.0, atol=1e-3) and abs(lower[2]) < 1e-3, (name, lower, upper)
