"""The gripper dataclass, its TOML files and its bodies in a grasp pose."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.gripper import (
    DEFAULT_GRIPPER,
    Gripper,
    GripperError,
    gripper_boxes,
    load_gripper,
)

FULL_MM = """\
max_opening = 85
pad_width = 22
pad_height = 38
pad_thickness = 6
finger_thickness = 8
finger_length = 60
palm_width = 120
palm_depth = 40
palm_height = 40
"""


def write(tmp_path, text, name="gripper.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_default_resembles_an_85_mm_gripper_with_the_papers_press_depth():
    g = DEFAULT_GRIPPER
    assert g.max_opening == pytest.approx(0.085)
    assert g.press_depth == pytest.approx(0.002)
    assert g.mu == pytest.approx(0.5)
    assert g.pad_thickness > g.press_depth


def test_toml_in_the_plans_units_is_converted_to_metres(tmp_path):
    g = load_gripper(write(tmp_path, FULL_MM), units="mm")
    assert g.max_opening == pytest.approx(0.085)
    assert g.pad_height == pytest.approx(0.038)
    assert g.press_depth == pytest.approx(0.002)  # optional field, default
    assert g.mu == pytest.approx(0.5)
    d = g.to_dict(0.001)
    assert d["max_opening"] == pytest.approx(85.0)
    assert d["mu"] == pytest.approx(0.5)  # no unit: not scaled


def test_units_key_in_the_file_overrides_the_plans_units(tmp_path):
    text = 'units = "mm"\n' + FULL_MM + "press_depth = 3\nmu = 0.8\n"
    g = load_gripper(write(tmp_path, text), units="m")
    assert g.max_opening == pytest.approx(0.085)
    assert g.press_depth == pytest.approx(0.003)
    assert g.mu == pytest.approx(0.8)


@pytest.mark.parametrize("field", ["max_opening", "pad_width", "finger_length", "palm_depth"])
def test_missing_field_is_named(tmp_path, field):
    text = "\n".join(line for line in FULL_MM.splitlines() if not line.startswith(field))
    with pytest.raises(GripperError, match=f"missing gripper field '{field}'"):
        load_gripper(write(tmp_path, text), units="mm")


@pytest.mark.parametrize("field", ["pad_height", "mu", "press_depth"])
def test_negative_field_is_named(tmp_path, field):
    text = FULL_MM + f"{field} = -1\n" if field not in FULL_MM else FULL_MM.replace(
        f"{field} = 38", f"{field} = -1")
    with pytest.raises(GripperError, match=f"'{field}'.*negative"):
        load_gripper(write(tmp_path, text), units="mm")


def test_unknown_non_numeric_and_malformed_files(tmp_path):
    with pytest.raises(GripperError, match="unknown gripper field 'pad_widht'"):
        load_gripper(write(tmp_path, FULL_MM + "pad_widht = 3\n"), units="mm")
    with pytest.raises(GripperError, match="'mu'.*number"):
        load_gripper(write(tmp_path, FULL_MM + 'mu = "high"\n'), units="mm")
    with pytest.raises(GripperError, match="not a valid TOML"):
        load_gripper(write(tmp_path, "max_opening = = 3\n"), units="mm")
    with pytest.raises(GripperError, match="no such gripper file"):
        load_gripper(tmp_path / "absent.toml")
    with pytest.raises(GripperError, match="'units'"):
        load_gripper(write(tmp_path, 'units = "inch"\n' + FULL_MM))


def test_inconsistent_geometry_is_rejected_with_the_field_named(tmp_path):
    with pytest.raises(GripperError, match="'pad_thickness'.*press_depth"):
        Gripper(pad_thickness=0.001)
    with pytest.raises(GripperError, match="'palm_width'"):
        load_gripper(write(tmp_path, FULL_MM.replace("palm_width = 120", "palm_width = 90")),
                     units="mm")
    with pytest.raises(GripperError, match="'pad_width'.*positive"):
        Gripper(pad_width=0.0)
    with pytest.raises(ValueError, match="'max_opening'"):
        Gripper(max_opening=float("nan"))


def _box_span(extents, transform, direction):
    """Min and max of a box's corners along a direction."""
    corners = np.array([[x, y, z] for x in (-.5, .5) for y in (-.5, .5) for z in (-.5, .5)])
    world = (corners * extents) @ transform[:3, :3].T + transform[:3, 3]
    values = world @ direction
    return values.min(), values.max()


def test_boxes_put_pads_on_their_faces_and_the_palm_behind_the_fingers():
    g = DEFAULT_GRIPPER
    approach, closing = np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])
    position = np.array([0.1, 0.2, 0.3])
    faces = np.array([0.02, -0.025])
    boxes = {name: (e, t) for name, e, t in gripper_boxes(g, position, approach, closing,
                                                         faces)}
    assert list(boxes) == ["pad1", "pad2", "finger1", "finger2", "palm"]
    low, high = _box_span(*boxes["pad1"], closing)
    assert low == pytest.approx(position @ closing + 0.02)
    assert high == pytest.approx(position @ closing + 0.02 + g.pad_thickness)
    low, high = _box_span(*boxes["pad2"], closing)
    assert high == pytest.approx(position @ closing - 0.025)
    # Fingertip pad_height/2 ahead of the pad centre; palm right behind the finger roots.
    tip = _box_span(*boxes["finger1"], approach)[1]
    assert tip == pytest.approx(position @ approach + g.pad_height / 2)
    root = _box_span(*boxes["finger1"], approach)[0]
    palm_low, palm_high = _box_span(*boxes["palm"], approach)
    assert palm_high == pytest.approx(root)
    assert palm_high - palm_low == pytest.approx(g.palm_height)
    # Every box frame is a proper rotation.
    for _extents, transform in boxes.values():
        assert np.linalg.det(transform[:3, :3]) == pytest.approx(1.0)
