"""The finite-element elastic pad (softgrasp.contact.elastic_pad) against exact limits.

(a) a flat press of a thin layer: exactly ``E d / h`` for ``nu = 0``, the constrained
    modulus ``E (1 - nu) / ((1 + nu)(1 - 2 nu))`` in the interior for ``nu > 0``;
(b) the Winkler limit: ``h -> 0`` with ``nu = 0`` gives the Winkler e_n of
    softgrasp.contact on the same gap;
(c) mesh convergence: halving the elements changes e_n by less than 1 %;
and the pieces: the element matrices against scikit-fem's own elasticity form, the
quarter model against the full one, the contact conditions, the e_n definition against
the Winkler code's, and the study script's quick run. Coarse meshes: seconds each.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("skfem", reason="the elastic pad needs the 'fem' extra (scikit-fem)")

from softgrasp.contact import Pad, contact_patch  # noqa: E402
from softgrasp.contact.elastic_pad import (  # noqa: E402
    constrained_modulus,
    elastic_pad_contact,
    pad_compliance,
    pressure_eccentricity,
    signorini_nnls,
    solve_signorini,
)
from softgrasp.contact.pad_fem import element_layers, element_matrices  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
WIDTH, HEIGHT = 0.022, 0.038  # m, the default pad
DEPTH = 0.002  # m
YOUNG = 1.0e6  # Pa
RADIUS = 0.020  # m, the sphere


def sphere_gap(x, y):
    inside = RADIUS**2 - x**2 - y**2
    return np.where(inside > 0, RADIUS - np.sqrt(np.clip(inside, 0, None)), np.inf)


def flat_gap(x, y):
    return np.zeros_like(x)


SPHERE = [1 / RADIUS**2] * 3 + [0, 0, 0, 0, 0, -2 / RADIUS, 0]  # touching z = 0 at 0
PAD = Pad(center=[0, 0, 0], normal=[0, 0, 1], width_axis=[1, 0, 0], width=WIDTH,
          height=HEIGHT)


# --- (a) flat press ----------------------------------------------------------------------
@pytest.mark.parametrize("thickness", [0.5e-3, 6e-3])
def test_a_flat_press_without_poisson_effect_is_exactly_winkler(thickness):
    contact = elastic_pad_contact(flat_gap, WIDTH, HEIGHT, thickness, YOUNG, 0.0, 1e-4,
                                  element_size=5.5e-3)
    assert contact.in_contact.all()
    np.testing.assert_allclose(contact.pressure, YOUNG * 1e-4 / thickness, rtol=1e-9)
    assert contact.force == pytest.approx(YOUNG * 1e-4 / thickness * WIDTH * HEIGHT,
                                          rel=1e-9)
    assert contact.eccentricity == pytest.approx(contact.winkler_eccentricity, rel=1e-9)


@pytest.mark.parametrize("poisson", [0.3, 0.45])
def test_a_thin_layer_interior_follows_the_constrained_modulus_not_young(poisson):
    thickness, depth = 0.1e-3, 1e-5
    contact = elastic_pad_contact(flat_gap, WIDTH, HEIGHT, thickness, YOUNG, poisson, depth,
                                  element_size=2e-3)
    centre = contact.pressure[len(contact.y) // 2, len(contact.x) // 2]
    constrained = constrained_modulus(YOUNG, poisson) * depth / thickness
    assert centre == pytest.approx(constrained, rel=2e-3)
    assert centre > 1.3 * YOUNG * depth / thickness  # which modulus: not E, by over 30 %
    # The free sides bulge: the rim carries less than the interior.
    assert contact.pressure[0, len(contact.x) // 2] < 0.99 * centre


# --- (b) the Winkler limit -------------------------------------------------------------------
def test_b_a_thin_pad_without_poisson_effect_gives_the_winkler_en():
    winkler = contact_patch(SPHERE, PAD, DEPTH)
    errors = []
    for thickness in (4e-3, 0.1e-3):
        contact = elastic_pad_contact(sphere_gap, WIDTH, HEIGHT, thickness, YOUNG, 0.0, DEPTH,
                                      element_size=1.5e-3)
        errors.append(abs(contact.eccentricity / contact.winkler_eccentricity - 1))
    assert errors[0] > 0.01 > 1e-3 > errors[1]  # the shear coupling fades with h
    # Against softgrasp.contact's own Winkler patch (exact quadric, its own quadrature).
    assert contact.eccentricity == pytest.approx(winkler.eccentricity, rel=5e-3)
    # And the force against k = E / h on the Winkler load.
    assert contact.force == pytest.approx(
        YOUNG / 0.1e-3 * winkler.load_per_stiffness, rel=5e-3)


def test_b_a_thick_pad_departs_from_winkler():
    """The check can fail: a thick pad's shear coupling narrows the patch (Hertz-like)."""
    contact = elastic_pad_contact(sphere_gap, WIDTH, HEIGHT, 16e-3, YOUNG, 0.0, DEPTH,
                                  element_size=3e-3)
    assert contact.eccentricity / contact.winkler_eccentricity < 0.9
    assert contact.area < 0.8 * np.sum(contact.weights[contact.interpenetration > 0])


# --- (c) mesh convergence --------------------------------------------------------------------
@pytest.mark.parametrize(("thickness", "poisson"), [(3e-3, 0.3), (1e-3, 0.49)])
def test_c_halving_the_elements_changes_en_by_less_than_one_percent(thickness, poisson):
    values = [elastic_pad_contact(sphere_gap, WIDTH, HEIGHT, thickness, YOUNG, poisson,
                                  DEPTH, element_size=size).eccentricity
              for size in (3e-3, 1.5e-3)]
    assert abs(values[1] / values[0] - 1) < 0.01


# --- the pieces ---------------------------------------------------------------------------------
def test_element_matrices_equal_scikit_fems_elasticity_form():
    from skfem import Basis, ElementHex2, ElementVector, MeshHex, asm
    from skfem.models.elasticity import linear_elasticity

    sides, lam, mu = (1.0e-3, 2.5e-3, 0.4e-3), 1.7, 0.6
    mesh = MeshHex.init_tensor(*(np.array([0.0, s]) for s in sides))
    basis = Basis(mesh, ElementVector(ElementHex2()), intorder=4)
    reference = asm(linear_elasticity(lam, mu), basis).toarray()
    order = np.empty(81, dtype=int)
    for local in range(81):
        dof = basis.element_dofs[local, 0]
        value = np.abs(np.asarray(basis.basis[local][0])).reshape(3, -1).sum(axis=1)
        i, j, k = np.rint(2 * basis.doflocs[:, dof] / np.array(sides)).astype(int)
        order[3 * ((k * 3 + j) * 3 + i) + int(np.argmax(value))] = dof
    volumetric, deviatoric = element_matrices(*sides)
    np.testing.assert_allclose(lam * volumetric + mu * deviatoric,
                               reference[np.ix_(order, order)], atol=1e-12 * abs(reference).max())


def test_layers_add_up_and_grow_toward_the_back():
    layers = element_layers(16e-3, 1.5e-3)
    assert layers.sum() == pytest.approx(16e-3)
    assert np.all(np.diff(layers) > 0) and layers[0] <= 1.5e-3
    assert len(element_layers(0.25e-3, 1.5e-3)) == 2


def test_the_quarter_model_equals_the_full_one():
    def gap(x, y):
        return 0.5 * (x**2 / 0.03 + y**2 / 0.05)

    quarter = elastic_pad_contact(gap, WIDTH, HEIGHT, 3e-3, YOUNG, 0.4, DEPTH,
                                  element_size=5.5e-3, symmetry="quarter")
    full = elastic_pad_contact(gap, WIDTH, HEIGHT, 3e-3, YOUNG, 0.4, DEPTH,
                               element_size=5.5e-3, symmetry="full")
    np.testing.assert_allclose(quarter.pressure, full.pressure, rtol=1e-7,
                               atol=1e-9 * full.pressure.max())
    np.testing.assert_allclose(quarter.weights, full.weights, rtol=1e-12)
    assert quarter.eccentricity == pytest.approx(full.eccentricity, rel=1e-9)
    # An off-centre gap is not symmetric: "auto" models the whole pad and sees the shift.
    shifted = elastic_pad_contact(lambda x, y: gap(x - 0.003, y), WIDTH, HEIGHT, 3e-3, YOUNG,
                                  0.4, DEPTH, element_size=5.5e-3)
    assert shifted.center_of_pressure[0] > 0.001


def test_the_contact_conditions_hold_on_every_node():
    pad = pad_compliance(WIDTH, HEIGHT, 12e-3, 0.45, element_size=3e-3)
    contact = pad.press(sphere_gap, DEPTH, YOUNG)
    assert contact.converged and contact.iterations > 1  # the Winkler set was not the answer
    touching = contact.in_contact
    assert np.all(contact.pressure >= 0.0)
    # No node penetrates; the touching ones sit on the surface; beyond the patch the
    # surface bulges out (nu > 0), never into the object.
    signed = DEPTH - contact.gap
    assert np.all(contact.displacement >= signed - 1e-9 * DEPTH)
    np.testing.assert_allclose(contact.displacement[touching], signed[touching],
                               atol=1e-9 * DEPTH)
    assert contact.displacement.min() < 0


def test_the_active_set_solves_the_same_problem_as_nnls():
    rng = np.random.default_rng(7)
    basis = rng.normal(size=(60, 60))
    compliance = basis @ basis.T / 60 + 0.05 * np.eye(60)
    d = rng.normal(size=60) - 0.3
    forces, _, converged, method = solve_signorini(compliance, d)
    assert converged
    reference = signorini_nnls(compliance, d)
    assert reference is not None
    np.testing.assert_allclose(forces, reference, atol=1e-9 * np.abs(reference).max())
    w = compliance @ forces
    assert np.all(forces >= 0) and np.all(w >= d - 1e-9)
    assert abs(forces @ (w - d)) < 1e-9 * np.abs(forces).sum()


def test_en_is_the_winkler_codes_definition():
    """On the Winkler code's own grid, weights and interpenetration, the same e_n."""
    patch = contact_patch(SPHERE, PAD, DEPTH, resolution=64, refine=False)

    def trapezoid(nodes):
        weights = np.full(len(nodes), nodes[1] - nodes[0])
        weights[[0, -1]] /= 2
        return weights

    weights = np.outer(trapezoid(patch.grid_y), trapezoid(patch.grid_x))
    en, centre = pressure_eccentricity(patch.grid_x, patch.grid_y, weights,
                                       patch.interpenetration)
    assert en == pytest.approx(patch.eccentricity, rel=1e-12)
    np.testing.assert_allclose(centre, patch.center_of_pressure_pad, atol=1e-15)


@pytest.mark.parametrize(("change", "message"), [
    (dict(thickness=-1e-3), "thickness"),
    (dict(poisson=0.5), "poisson"),
    (dict(young=0.0), "young"),
    (dict(depth=math.nan), "depth"),
    (dict(gap=lambda x, y: np.full_like(x, np.nan)), "NaN"),
    (dict(gap=lambda x, y: x), ">= 0"),
    (dict(gap=lambda x, y: np.zeros(3)), "shape"),
    (dict(gap="sphere"), "function"),
    (dict(symmetry="half"), "symmetry"),
    (dict(gap=lambda x, y: np.abs(x - 0.002), symmetry="quarter"), "symmetric"),
    (dict(element_size=1e-5), "element_size"),
])
def test_bad_input_names_the_value(change, message):
    arguments = dict(gap=flat_gap, width=WIDTH, height=HEIGHT, thickness=2e-3, young=YOUNG,
                     poisson=0.3, depth=DEPTH, element_size=5.5e-3)
    arguments.update(change)
    with pytest.raises(ValueError, match=message):
        elastic_pad_contact(**arguments)


# --- the study script ------------------------------------------------------------------------
def test_the_study_quick_run(tmp_path):
    script = ROOT / "experiments" / "fem_pad_study.py"
    done = subprocess.run([sys.executable, str(script), "--quick", "--out", str(tmp_path)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    names = {p.name for p in tmp_path.iterdir()}
    assert names == {"fem_pad_study.csv", "fem_pad_study_limits.csv",
                     "fem_pad_study_convergence.csv", "fem_pad_study_map.png",
                     "fem_pad_study_profiles.png"}
    rows = list(csv.DictReader((tmp_path / "fem_pad_study.csv").open()))
    assert len(rows) == 2 * 2 * 2  # surfaces x thicknesses x Poisson's ratios
    flat = [r for r in rows if r["surface"] == "flat face"]
    for row in flat:  # nu = 0 on a flat face is Winkler at any thickness; nu > 0 is not
        assert (abs(float(row["ratio"]) - 1) < 1e-6) == (float(row["nu"]) == 0.0)
    for row in rows:
        assert abs(float(row["quadrature_control"]) - 1) < 0.02  # same Winkler, two codes
        assert row["converged"] == "True"
