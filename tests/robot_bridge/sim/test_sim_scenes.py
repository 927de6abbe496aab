"""Scene files: schema validation and building every shipped scene."""

from __future__ import annotations

import json

import pytest

from artprof_bridge.sim import SCENES_DIR, SceneError, World, load_scene

SCENES = [
    "scene1",
    "scene2",
    "scene3",
    "scene4",
    "experiment1",
    "lower_drawer",
    "apple_moved",
    "two_apples",
    "tidy_drawer",
    "cupboard",
    "plate_moved",
    "apple_relocated",
    "plate_removed",
    "plate_gone",
    "drawer_closed",
]


@pytest.mark.parametrize("name", SCENES)
def test_scene_file_loads_and_builds(name: str) -> None:
    scene = load_scene(name)
    assert scene["name"] == name
    assert scene["robot"]["arm_reach"] > 0
    with World.from_scene(name) as world:
        for body in scene["bodies"]:
            assert body["id"] in world.entities
            pos, _ = world.pose(body["id"])
            assert pos.shape == (3,)
        state = world.robot_state()
        assert state["holds"] is None
        assert state["arm_reach"] == scene["robot"]["arm_reach"]


def test_fig14a_scenes_map_the_furniture() -> None:
    scene = load_scene("scene1")
    mapped = {b["id"] for b in scene["bodies"] if b["mapped"]}
    mapped |= {lk["id"] for b in scene["bodies"] for lk in b["links"] if lk.get("mapped")}
    assert {"table_1", "table_2", "box_1", "cabinet_1", "drawer_1", "plate_1"} <= mapped
    assert "apple_1" not in mapped
    classes = {b["id"]: b["class"] for b in scene["bodies"]}
    assert classes["apple_1"] == "Apple" and classes["box_1"] == "Box"


def test_scene2_declares_the_slip_fault() -> None:
    faults = load_scene("scene2")["faults"]
    assert faults == [
        {"action": "pick", "kind": "slip", "object": "apple_1", "occurrence": 1, "at_fraction": 0.5}
    ]


def test_experiment1_has_the_six_table4_objects() -> None:
    scene = load_scene("experiment1")
    classes = {b["class"] for b in scene["bodies"]}
    assert {"Orange", "Cup", "Football", "Apple", "WaterBottle", "Watermelon"} <= classes
    labels = {b["label"] for b in scene["bodies"]}
    assert "water bottle" in labels


def test_scene_files_are_plain_json() -> None:
    for name in SCENES:
        json.loads((SCENES_DIR / f"{name}.json").read_text())


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda s: s["bodies"][0].pop("id"), "needs a string 'id'"),
        (lambda s: s["bodies"].append(dict(s["bodies"][0])), "duplicate id"),
        (lambda s: s["bodies"][0]["parts"][0].update(shape="cone"), "shape"),
        (lambda s: s.update(faults=[{"action": "pick", "kind": "explode"}]), "only 'slip'"),
        (lambda s: s["robot"].update(arm_reach=-1), "arm_reach"),
    ],
)
def test_schema_errors_name_the_field(mutate, message: str) -> None:
    raw = json.loads((SCENES_DIR / "scene1.json").read_text())
    mutate(raw)
    with pytest.raises(SceneError, match=message):
        load_scene(raw)


def test_unknown_scene_name() -> None:
    with pytest.raises(SceneError, match="no scene file"):
        load_scene("no_such_scene")
