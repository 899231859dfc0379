"""Tests for softgrasp.objects: the built-in duck, bottles and pybullet's duck (all in mm)."""

import hashlib
import importlib.util
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from softgrasp import objects

GENERATED = ["duck", "seasoning_bottle", "sake_bottle", "snack_bottle", "pet_bottle"]

# Documented bounding boxes in mm: (x_min, x_max), (y_min, y_max), (z_min, z_max).
EXPECTED_BOUNDS = {
    "duck": ((-45.0, 54.0), (-32.0, 32.0), (0.0, 82.0)),
    "seasoning_bottle": ((-33.0, 33.0), (-33.0, 33.0), (0.0, 132.0)),
    "sake_bottle": ((-45.0, 45.0), (-45.0, 45.0), (0.0, 170.0)),
    "snack_bottle": ((-38.5, 38.5), (-38.5, 38.5), (0.0, 172.0)),
    "pet_bottle": ((-32.5, 32.5), (-32.5, 32.5), (0.0, 205.0)),
}


@pytest.fixture(scope="module")
def default_meshes():
    return {name: objects.builtin_object(name) for name in GENERATED}


def _fingerprint(mesh):
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(mesh.vertices).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces).tobytes())
    digest.update(json.dumps(mesh.metadata, sort_keys=True).encode())
    return digest.hexdigest()


# ---------------------------------------------------------------- shells and dimensions


@pytest.mark.parametrize("name", GENERATED)
def test_generated_objects_are_closed_outward_shells(default_meshes, name):
    mesh = default_meshes[name]
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.volume > 0  # with consistent winding: normals point out
    assert mesh.body_count == 1
    assert len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=2)) * 2 == len(
        mesh.edges_sorted
    )  # every edge has exactly two faces: a 2-manifold, not just closed
    assert np.all(mesh.area_faces > 0)


@pytest.mark.parametrize("name", GENERATED)
def test_bounding_box_in_millimetres(default_meshes, name):
    mesh = default_meshes[name]
    assert mesh.metadata["units"] == "mm"
    assert mesh.metadata["name"] == name
    expected = np.array(EXPECTED_BOUNDS[name]).T  # (2, 3): min row, max row
    size = expected[1] - expected[0]
    # Polygonal approximation only shrinks the box, by well under 1 % at 8000 faces.
    assert np.all(mesh.bounds[0] >= expected[0] - 1e-9)
    assert np.all(mesh.bounds[1] <= expected[1] + 1e-9)
    np.testing.assert_allclose(mesh.bounds, expected, atol=0.01 * size.max())
    if name != "duck":  # flat base and top: the height is exact
        assert mesh.bounds[0, 2] == 0.0 and mesh.bounds[1, 2] == expected[1, 2]
        np.testing.assert_allclose(mesh.centroid[:2], 0.0, atol=1e-9)  # on the z axis


def test_duck_volume_matches_monte_carlo_union_of_its_ellipsoids():
    mesh = objects.duck(faces=20000)
    pieces = mesh.metadata["primitives"]
    rng = np.random.default_rng(7)
    low, high = mesh.bounds
    points = rng.uniform(low, high, size=(400_000, 3))
    inside_any = np.zeros(len(points), dtype=bool)
    for piece in pieces:
        inside_any |= objects._quadric_values(piece["coefficients"], points) < 0
    monte_carlo = inside_any.mean() * np.prod(high - low)
    # Independent of the mesh: 400k samples give ~0.3 % standard error here.
    assert mesh.volume == pytest.approx(monte_carlo, rel=0.015)
    body = next(p for p in pieces if p["name"] == "body")
    assert mesh.volume > 4.0 / 3.0 * math.pi * np.prod(body["semi_axes"])


def test_snack_can_volume_matches_cylinders():
    mesh = objects.snack_bottle(faces=20000)
    exact = math.pi * 37.5**2 * 160.0 + math.pi * 38.5**2 * 12.0
    assert mesh.volume == pytest.approx(exact, rel=0.003)  # inscribed polygon: slightly less
    assert mesh.volume < exact


# ---------------------------------------------------------------- ground-truth quadrics


def test_duck_body_vertices_lie_exactly_on_the_documented_ellipsoid():
    mesh = objects.duck()
    labels = np.asarray(mesh.metadata["face_primitive"])
    names = [p["name"] for p in mesh.metadata["primitives"]]
    body_vertices = mesh.vertices[np.unique(mesh.faces[labels == names.index("body")])]

    # The equations written out from the docstring, independent of the metadata.
    def body(p):
        return ((p - [0.0, 0.0, 28.0]) / [45.0, 32.0, 28.0]) ** 2 @ np.ones(3) - 1.0

    def head(p):
        return ((p - [24.0, 0.0, 62.0]) / [22.0, 19.0, 20.0]) ** 2 @ np.ones(3) - 1.0

    def beak(p):
        return ((p - [44.0, 0.0, 58.0]) / [10.0, 8.0, 3.5]) ** 2 @ np.ones(3) - 1.0

    away = (head(body_vertices) > 0.1) & (beak(body_vertices) > 0.1)
    assert away.mean() > 0.8
    residual = np.abs(body(body_vertices[away]))
    assert residual.max() < 1e-9  # float32 rounding (trimesh's manifold engine) gives ~1e-7
    # The seam vertices are on the chords of the cut, so the check above is not vacuous.
    assert np.abs(body(body_vertices)).max() > 1e-6


def test_duck_head_vertices_lie_on_their_ellipsoid_and_records_match_docs():
    mesh = objects.duck(faces=20000)
    records = {p["name"]: p for p in mesh.metadata["primitives"]}
    assert set(records) == {"body", "head", "beak"}
    assert all(p["type"] == "ellipsoid" for p in records.values())
    np.testing.assert_allclose(records["body"]["semi_axes"], [28.0, 32.0, 45.0])
    np.testing.assert_allclose(records["body"]["center"], [0.0, 0.0, 28.0])
    np.testing.assert_allclose(np.abs(records["body"]["axes"]), [[0, 0, 1], [0, 1, 0], [1, 0, 0]])
    np.testing.assert_allclose(records["head"]["semi_axes"], [19.0, 20.0, 22.0])
    np.testing.assert_allclose(records["head"]["center"], [24.0, 0.0, 62.0])

    labels = np.asarray(mesh.metadata["face_primitive"])
    head_vertices = mesh.vertices[np.unique(mesh.faces[labels == 1])]
    others = [records["body"]["coefficients"], records["beak"]["coefficients"]]
    away = np.all([objects._quadric_values(c, head_vertices) > 0.1 for c in others], axis=0)
    assert away.sum() > 1000
    values = objects._quadric_values(records["head"]["coefficients"], head_vertices[away])
    assert np.abs(values).max() < 1e-9


@pytest.mark.parametrize("name", GENERATED[1:])
def test_bottle_pieces_are_exact_quadrics(default_meshes, name):
    mesh = default_meshes[name]
    labels = np.asarray(mesh.metadata["face_primitive"])
    records = mesh.metadata["primitives"]
    assert len(labels) == len(mesh.faces)
    assert set(labels.tolist()) == set(range(len(records)))  # every piece has faces
    types = {p["type"] for p in records}
    assert "elliptic_cylinder" in types or name == "sake_bottle"
    if name in ("seasoning_bottle", "sake_bottle"):  # the paper grasps their big ellipsoid
        bodies = [p for p in records if p["type"] == "ellipsoid"]
        biggest = max(bodies, key=lambda p: np.prod(p["semi_axes"]))
        assert biggest["name"] == "body"
    for index, record in enumerate(records):
        vertices = mesh.vertices[np.unique(mesh.faces[labels == index])]
        # Planes give a distance in mm, curved pieces a relative value; both ~1e-15 here.
        values = objects._quadric_values(record["coefficients"], vertices)
        assert np.abs(values).max() < 1e-9, record["name"]
        if "z_range" in record:
            z0, z1 = record["z_range"]
            assert vertices[:, 2].min() >= z0 - 1e-9 and vertices[:, 2].max() <= z1 + 1e-9


@pytest.mark.parametrize("name", GENERATED)
def test_primitive_records_follow_conventions_and_point_outward(default_meshes, name):
    mesh = default_meshes[name]
    labels = np.asarray(mesh.metadata["face_primitive"])
    json.dumps(mesh.metadata)  # plain lists and floats only
    for index, record in enumerate(mesh.metadata["primitives"]):
        faces = labels == index
        if record["type"] == "plane":
            normal = np.asarray(record["normal"])
            np.testing.assert_allclose(mesh.face_normals[faces] @ normal, 1.0, atol=1e-9)
            continue
        axes = np.asarray(record["axes"])
        np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(axes) == pytest.approx(1.0)
        semi = record["semi_axes"]
        if record["type"] == "ellipsoid":
            assert semi == sorted(semi)
        elif record["type"] == "elliptic_cylinder":
            assert semi[2] is None and semi[0] <= semi[1]
        # The quadric's gradient at the face centroids points along the outward normal.
        coefficients = np.asarray(record["coefficients"])
        block = np.array(
            [
                [coefficients[0], coefficients[3] / 2, coefficients[5] / 2],
                [coefficients[3] / 2, coefficients[1], coefficients[4] / 2],
                [coefficients[5] / 2, coefficients[4] / 2, coefficients[2]],
            ]
        )
        centroids = mesh.triangles_center[faces]
        gradient = 2.0 * centroids @ block + coefficients[6:9]
        assert np.all(np.einsum("ij,ij->i", gradient, mesh.face_normals[faces]) > 0)


def test_coefficients_follow_eq1_monomial_order():
    # A record built from a rotated, off-centre ellipsoid evaluates like its own equation.
    angle = 0.7
    axes = np.array(
        [
            [math.cos(angle), math.sin(angle), 0.0],
            [-math.sin(angle), math.cos(angle), 0.0],
            [0, 0, 1],
        ]
    )
    center = np.array([10.0, -20.0, 30.0])
    semi = (5.0, 3.0, 4.0)
    record = objects._ellipsoid_record("e", center, axes, semi)
    points = np.random.default_rng(0).normal(size=(50, 3)) * 10.0
    direct = ((((points - center) @ axes.T) / semi) ** 2).sum(axis=1) - 1.0
    np.testing.assert_allclose(objects._quadric_values(record["coefficients"], points), direct)
    np.testing.assert_allclose(record["semi_axes"], [3.0, 4.0, 5.0])


# ---------------------------------------------------------------- resolution and determinism


@pytest.mark.parametrize("target", [5000, 20000, 80000])
def test_duck_face_count_follows_target(target):
    assert len(objects.duck(faces=target).faces) == pytest.approx(target, rel=0.08)


@pytest.mark.parametrize("name", GENERATED[1:])
@pytest.mark.parametrize("target", [2000, 20000])
def test_bottle_face_count_follows_target(name, target):
    mesh = objects.builtin_object(name, faces=target)
    assert len(mesh.faces) == pytest.approx(target, rel=0.08)
    assert mesh.is_watertight and mesh.is_winding_consistent


@pytest.mark.parametrize("name", GENERATED)
def test_same_arguments_give_bit_identical_meshes(name):
    assert _fingerprint(objects.builtin_object(name, faces=3000)) == _fingerprint(
        objects.builtin_object(name, faces=3000)
    )


def test_duck_is_bit_identical_in_a_fresh_process():
    script = (
        "import hashlib, json, numpy as np\n"
        "from softgrasp import objects\n"
        "m = objects.duck(faces=6000)\n"
        "d = hashlib.sha256()\n"
        "d.update(np.ascontiguousarray(m.vertices).tobytes())\n"
        "d.update(np.ascontiguousarray(m.faces).tobytes())\n"
        "d.update(json.dumps(m.metadata, sort_keys=True).encode())\n"
        "print(d.hexdigest())\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=120
    )
    assert result.stdout.strip() == _fingerprint(objects.duck(faces=6000))


# ---------------------------------------------------------------- pybullet's duck


def test_pybullet_duck_is_closed_after_merging_and_about_8_cm():
    pybullet_data = pytest.importorskip("pybullet_data", reason="pybullet is not installed")
    raw = trimesh.load(f"{pybullet_data.getDataPath()}/duck.obj", force="mesh", process=False)
    assert not raw.is_watertight  # split at texture seams: the merge is what closes it

    mesh = objects.pybullet_duck()
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert mesh.metadata["units"] == "mm" and mesh.metadata["name"] == "pybullet_duck"
    # Same geometry as the file, scaled by the URDF's 0.05 m per unit.
    np.testing.assert_allclose(mesh.area, raw.area * 50.0**2, rtol=1e-12)
    assert 75.0 < mesh.extents.max() < 90.0
    np.testing.assert_allclose(mesh.extents, [82.74, 57.63, 77.02], atol=0.05)  # z up

    y_up = objects.pybullet_duck(z_up=False)
    np.testing.assert_allclose(y_up.extents, [82.74, 77.02, 57.63], atol=0.05)
    np.testing.assert_allclose(y_up.volume, mesh.volume, rtol=1e-12)
    assert "pybullet_duck" in objects.builtin_names()
    assert _fingerprint(objects.builtin_object("pybullet_duck")) == _fingerprint(mesh)


def test_pybullet_duck_without_pybullet_says_how_to_install(monkeypatch):
    monkeypatch.setattr(objects.ducks, "_pybullet_data_available", lambda: False)
    with pytest.raises(ValueError, match="pip install pybullet") as caught:
        objects.pybullet_duck()
    assert isinstance(caught.value, ModuleNotFoundError)


# ---------------------------------------------------------------- registry and errors


def test_registry_lists_generated_objects_and_pybullet_duck_when_available():
    names = objects.builtin_names()
    assert names[: len(GENERATED)] == tuple(GENERATED)
    has_pybullet = importlib.util.find_spec("pybullet_data") is not None
    assert ("pybullet_duck" in names) == has_pybullet
    assert tuple(objects.BUILTIN_OBJECTS) == names


def test_unknown_name_raises_value_error_naming_it_and_the_valid_ones():
    with pytest.raises(ValueError, match="'teapot'") as caught:
        objects.builtin_object("teapot")
    for name in GENERATED:
        assert name in str(caught.value)


@pytest.mark.parametrize("faces", [0, 499, 2_000_001, 2.5, True, "8000", None])
def test_bad_face_counts_raise_value_error_naming_faces(faces):
    with pytest.raises(ValueError, match="faces"):
        objects.duck(faces=faces)
    with pytest.raises(ValueError, match="faces"):
        objects.pet_bottle(faces=faces)


def test_pybullet_duck_rejects_a_face_count():
    if "pybullet_duck" not in objects.builtin_names():
        pytest.skip("pybullet is not installed")
    with pytest.raises(ValueError, match="faces"):
        objects.builtin_object("pybullet_duck", faces=5000)
