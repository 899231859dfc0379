"""Sweep configs: the TOML form, parameters by dotted name, grid points, and bad input."""

from __future__ import annotations

import dataclasses
import textwrap

import pytest

from softgrasp.gripper import Gripper
from softgrasp.planner import PlanSettings
from softgrasp.segmentation import DecompositionSettings
from softgrasp.sweep import PARAMETERS, ConfigError, expand_points, load_config
from softgrasp.sweep.config import PLANNER_FIELDS
from softgrasp.sweep.point import candidate_row, stage_inputs

from .conftest import ellipsoid_mesh


@pytest.fixture
def part(tmp_path):
    path = tmp_path / "meshes" / "part.stl"
    path.parent.mkdir()
    ellipsoid_mesh((30.0, 22.0, 16.0), subdivisions=2).export(path)
    return path


def write(tmp_path, body: str, name="sweep.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


def test_the_documented_form_gives_the_grid_in_order(tmp_path, part):
    path = write(tmp_path, """
        objects = ["duck", "meshes/part.stl"]
        units = "mm"
        [fixed]
        "gripper.press_depth" = 1.5
        "planner.density" = 500
        [grid]
        "gripper.mu" = [0.3, 0.6, 0.9]
        "decomposition.threshold" = [0.01, 0.02]
        """)
    config = load_config(path)
    assert [o.name for o in config.objects] == ["duck", "meshes/part.stl"]
    assert config.objects[1].path == str(part)
    assert config.n_points == 2 * 3 * 2
    assert config.varied == ("decomposition.threshold", "gripper.mu")
    tasks = expand_points(config)
    assert len(tasks) == 12 and len({t.point_id for t in tasks}) == 12
    # Objects outermost, then the grid in the order given with the last key fastest.
    first = [(t.object.name, t.values["gripper.mu"], t.values["decomposition.threshold"])
             for t in tasks[:3]]
    assert first == [("duck", 0.3, 0.01), ("duck", 0.3, 0.02), ("duck", 0.6, 0.01)]
    assert all(t.values["gripper.press_depth"] == 1.5 for t in tasks)
    assert all(t.values["planner.density"] == 500.0 for t in tasks)
    # The unset parameters carry their defaults in the config's units.
    assert tasks[0].values["gripper.pad_width"] == 22.0
    assert tasks[0].values["planner.gravity"] == (0.0, 0.0, -1.0)


def test_stage_inputs_convert_config_units_to_si(tmp_path):
    config = load_config(write(tmp_path, """
        objects = ["duck"]
        units = "mm"
        [fixed]
        "gripper.pad_width" = 30
        "gripper.mu" = 0.7
        "planner.seam_tolerance" = 0.5
        "contact.resolution" = 24
        "decomposition.threshold" = 0.04
        "object.noise" = 0.1
        """))
    values = expand_points(config)[0].values
    gripper, settings, params, objects = stage_inputs(values, 1e-3)
    assert gripper.pad_width == pytest.approx(0.030) and gripper.mu == 0.7
    assert gripper.pad_height == pytest.approx(0.038)  # untouched default
    assert settings.seam_tolerance == pytest.approx(5e-4) and settings.resolution == 24
    assert isinstance(settings.resolution, int)
    assert params.threshold == pytest.approx(0.04e-6)  # mm² in the config, m² for the stage
    assert objects.noise == pytest.approx(1e-4) and objects.faces is None


def test_every_stage_field_is_a_parameter():
    """A field added to a stage's dataclass must be classified here (unit, kind)."""
    names = set(PARAMETERS)
    assert {f"gripper.{f.name}" for f in dataclasses.fields(Gripper)} <= names
    assert {f"decomposition.{f.name}" for f in dataclasses.fields(DecompositionSettings)} <= names
    assert set(PLANNER_FIELDS) == {f.name for f in dataclasses.fields(PlanSettings)}
    assert set(PLANNER_FIELDS.values()) <= names


def test_point_keys_depend_on_every_input_and_only_on_inputs(tmp_path, part):
    base = """
        objects = ["meshes/part.stl"]
        units = "mm"
        [grid]
        "gripper.mu" = [0.4, 0.5]
        """
    keys = [t.point_id for t in expand_points(load_config(write(tmp_path, base)))]
    assert keys == [t.point_id for t in expand_points(load_config(write(tmp_path, base)))]
    # Naming a default explicitly is the same point.
    explicit = base + '[fixed]\n"gripper.press_depth" = 2.0\n'
    assert [t.point_id for t in expand_points(load_config(write(tmp_path, explicit)))] == keys
    changed = base + '[fixed]\n"gripper.press_depth" = 2.5\n'
    other = [t.point_id for t in expand_points(load_config(write(tmp_path, changed)))]
    assert not set(other) & set(keys)
    seeded = "seed = 3\n" + base
    assert not set(t.point_id for t in expand_points(load_config(write(tmp_path, seeded)))) \
        & set(keys)
    # The file's content is part of the key, not only its name.
    ellipsoid_mesh((31.0, 22.0, 16.0), subdivisions=2).export(part)
    assert not set(t.point_id for t in expand_points(load_config(write(tmp_path, base)))) \
        & set(keys)


def test_globs_and_explicit_points(tmp_path, part):
    ellipsoid_mesh((20.0, 15.0, 12.0), subdivisions=2).export(part.parent / "other.stl")
    (part.parent / "notes.txt").write_text("not a mesh")
    config = load_config(write(tmp_path, """
        objects = ["meshes/*.stl"]
        units = "mm"
        [[points]]
        "gripper.pad_width" = 20
        "gripper.pad_height" = 30
        [[points]]
        "gripper.pad_width" = 26
        "gripper.pad_height" = 40
        [grid]
        "gripper.mu" = [0.3, 0.6]
        """))
    assert [o.name for o in config.objects] == ["meshes/other.stl", "meshes/part.stl"]
    tasks = expand_points(config)
    assert len(tasks) == 2 * 2 * 2
    pads = {(t.values["gripper.pad_width"], t.values["gripper.pad_height"]) for t in tasks}
    assert pads == {(20.0, 30.0), (26.0, 40.0)}


def test_base_gripper_file(tmp_path):
    (tmp_path / "g.toml").write_text(textwrap.dedent("""
        units = "mm"
        max_opening = 100
        pad_width = 22
        pad_height = 38
        pad_thickness = 6
        finger_thickness = 8
        finger_length = 80
        palm_width = 130
        palm_depth = 40
        palm_height = 40
        """))
    config = load_config(write(tmp_path, """
        objects = ["duck"]
        units = "mm"
        gripper = "g.toml"
        [grid]
        "gripper.mu" = [0.3, 0.6]
        """))
    values = expand_points(config)[0].values
    assert values["gripper.max_opening"] == 100.0 and values["gripper.finger_length"] == 80.0


BAD = [
    ('objects = ["duck"]\n[grid]\n"gripper.muu" = [0.3]\n', "'gripper.muu'",
     "did you mean 'gripper.mu'"),
    ('objects = ["duck"]\n[grid]\n"planner.resolution" = [16]\n', "'planner.resolution'",
     "contact.resolution"),
    ('objects = ["duck"]\n[grid]\n"gripper.mu" = []\n', "'gripper.mu'", "empty"),
    ('objects = ["duck"]\n[grid]\n"gripper.mu" = ["high"]\n', "'gripper.mu'", "'high'"),
    ('objects = ["duck"]\n[grid]\n"gripper.mu" = 0.5\n', "'gripper.mu'", "[fixed]"),
    ('objects = ["duck"]\n[fixed]\n"gripper.mu" = [0.5]\n', "'gripper.mu'", "number"),
    ('objects = ["duck"]\n[fixed]\n"gripper.mu" = -0.1\n', "'gripper.mu'", "-0.1"),
    ('objects = ["duck"]\n[fixed]\n"contact.resolution" = 16.5\n', "'contact.resolution'",
     "integer"),
    ('objects = ["duck"]\n[fixed]\n"planner.gravity" = [0, 0, -2]\n', "'planner.gravity'",
     "unit vector"),
    ('objects = ["duck"]\n[grid]\ngripper.mu = [0.5]\n', "'gripper'", "quote dotted names"),
    ('objects = ["duck"]\nunits = "mm"\n[grid]\n"gripper.press_depth" = [2, 7]\n',
     '{"gripper.press_depth": 7.0}', "pad_thickness"),
    ('objects = ["duck"]\n[fixed]\n"gripper.mu" = 0.5\n[grid]\n"gripper.mu" = [0.4, 0.6]\n',
     "'gripper.mu'", "more than once"),
    ('objects = ["duck", "missing/part.stl"]\n', "'missing/part.stl'", "existing file"),
    ('objects = ["nowhere/*.stl"]\n', "'nowhere/*.stl'", "matches no"),
    ('objects = ["dcuk"]\n', "'dcuk'", "did you mean 'duck'"),
    ('objects = []\n', "'objects'", "non-empty"),
    ('units = "mm"\n', "'objects'", "missing"),
    ('objects = ["duck"]\nunits = "inch"\n', "'units'", "'inch'"),
    ('objects = ["duck"]\nseeds = 1\n', "'seeds'", "did you mean 'seed'"),
    ('objects = ["duck"]\nseed = -1\n', "'seed'", "-1"),
    ('objects = ["duck"]\ngripper = "none.toml"\n', "'gripper'", "none.toml"),
    ('objects = ["duck"]\n[[points]]\n"gripper.mu" = 0.3\n[[points]]\n"gripper.pad_width" = 20\n',
     "[[points]]", "same parameters"),
    ('objects = ["duck"]\n[fixed]\n"object.faces" = 100\n', "'object.faces'", "500"),
    ('objects = ["duck"\n', "sweep.toml", "TOML"),
]


@pytest.mark.parametrize(("body", "names", "says"), BAD)
def test_config_mistakes_name_the_key_and_value(tmp_path, body, names, says):
    with pytest.raises(ConfigError) as info:
        load_config(write(tmp_path, body))
    message = str(info.value)
    assert "sweep.toml" in message and names in message and says in message


def test_faces_apply_to_generated_objects_only(tmp_path, part):
    body = 'objects = ["meshes/part.stl"]\n[fixed]\n"object.faces" = 2000\n'
    with pytest.raises(ConfigError, match="'meshes/part.stl'"):
        load_config(write(tmp_path, body))


def test_a_missing_config_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "absent.toml")


def test_candidate_rows_have_one_schema_and_the_plan_json_names(tmp_path):
    from softgrasp.plan_json import candidate_to_dict
    from softgrasp.planner import plan

    path = tmp_path / "ell.stl"
    ellipsoid_mesh((30.0, 22.0, 50.0), subdivisions=2).export(path)
    result = plan(str(path), units="mm")
    statuses = {c.status for c in result.candidates}
    assert "ok" in statuses and len(statuses) > 1, "needs evaluated and rejected candidates"
    rows = [candidate_row(c, result.surface.scale) for c in result.candidates]
    assert len({tuple(r) for r in rows}) == 1, "every candidate gives the same columns"
    best = candidate_to_dict(result.ranked[0], result)
    row = candidate_row(result.ranked[0], result.surface.scale)
    for key, value in best["quality"].items():  # quality values under their JSON names
        if isinstance(value, list):
            assert [row[f"{key}.{i}"] for i in range(len(value))] == value
        else:
            assert row[key] == value
    assert row["contacts.1.en"] == best["contacts"][1]["en"]
    assert row["contacts.0.quadric.model"] == best["contacts"][0]["quadric"]["model"]
    assert [row[f"position.{i}"] for i in range(3)] == best["position"]
    assert row["status"] == "ok" and row["rank"] == 1


def test_mass_parameters_reach_the_planner_in_si(tmp_path):
    config = load_config(write(tmp_path, """
        objects = ["duck"]
        units = "mm"
        [fixed]
        "planner.mass" = 0.25
        "planner.center_of_mass" = [1, 2, 3]
        [grid]
        "planner.bodies" = ["main", "all"]
        """))
    tasks = expand_points(config)
    assert [t.values["planner.bodies"] for t in tasks] == ["main", "all"]
    _, settings, _, _ = stage_inputs(tasks[1].values, 1e-3)
    assert settings.mass == pytest.approx(0.25) and settings.bodies == "all"
    assert settings.center_of_mass == pytest.approx([0.001, 0.002, 0.003])
    assert expand_points(load_config(write(tmp_path, 'objects = ["duck"]\n')))[0].values[
        "planner.center_of_mass"] is None


@pytest.mark.parametrize("line, message", [
    ('"planner.bodies" = "largest"', "must be one of ['main', 'all']"),
    ('"planner.center_of_mass" = [1, 2]', "three finite numbers"),
    ('"planner.mass" = 0', "must be a finite number > 0"),
])
def test_bad_mass_parameters_name_the_field(tmp_path, line, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_config(write(tmp_path, f'objects = ["duck"]\n[fixed]\n{line}\n'))
