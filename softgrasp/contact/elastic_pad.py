"""A linear-elastic finite-element pad pressed against a rigid surface: the check of Winkler.

The Winkler foundation of :mod:`softgrasp.contact.patch` makes the pressure at each pad
point proportional to the interpenetration there, ``p = k max(0, depth - gap)``, each
point independent of its neighbours. A real pad is a continuum: a layer of thickness
``h``, Young's modulus ``E`` and Poisson's ratio ``nu``, bonded on its back face to the
rigid finger, whose points are coupled by shear and, for ``nu > 0``, by the volume it must
keep. This module solves that continuum and reports the same quantities as the Winkler
patch, so that the two can be compared on the same gap.

Model (SI units throughout):

* The pad occupies ``[-W/2, W/2] x [-H/2, H/2] x [0, h]`` in pad coordinates ``(x, y, z)``:
  ``x`` along the pad's width, ``y`` along its height, ``z`` along its normal, the back
  face ``z = 0`` bonded to the rigid backing (all displacements zero), the front face
  ``z = h`` facing the object, the four sides traction-free.
* The object is rigid and given by its gap ``gap(x, y) >= 0``: the distance along the pad
  normal from the undeformed front face to the object's surface (``+inf`` where the
  object is not in front of the pad). The backing is moved ``depth`` toward the object,
  so that the object reaches ``depth - gap`` into the undeformed pad.
* Contact is unilateral and frictionless (Signorini) at the nodes of the front face:
  a node in contact has its normal displacement prescribed by the object's surface and
  no tangential traction, a node out of contact is traction-free; no node may penetrate
  the object and no contact force may pull. The active set is found by iteration
  (:func:`solve_signorini`).
* Discretisation: 27-node (triquadratic Lagrange) hexahedra from scikit-fem on a tensor
  grid, uniform across the pad and graded through the thickness (finest at the front
  face). Quadratic elements keep the nearly incompressible layers (``nu`` to 0.49 tested)
  free of the volumetric locking of trilinear ones, and their lumped face weights are
  all positive, which node-wise contact needs. Pads and gaps symmetric about both pad
  axes are solved on a quarter with symmetry planes and mirrored.

The expensive part, the front face's normal compliance, depends on the pad alone
(:func:`pad_compliance`, computed once for ``E = 1`` Pa); pressing it against a surface
(:meth:`PadCompliance.press`) is a small dense problem, so one pad serves many surfaces.

The eccentricity is the project's (paper Eq. 13-14, :mod:`softgrasp.contact.patch`):
``e_n = int p |r - c| dA / int p dA`` about the centre of pressure ``c``, here with the
nodes' lumped areas as quadrature weights (:func:`pressure_eccentricity`).

scikit-fem is the optional extra ``fem`` (``pip install softgrasp[fem]``); it is imported
only when a pad is built.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from softgrasp.contact.pad import positive_finite_float
from softgrasp.contact.pad_fem import (
    assemble_stiffness,
    element_layers,
    front_compliance,
    lumped_weights,
    quadratic_nodes,
)

__all__ = [
    "DEFAULT_ELEMENT_SIZE",
    "SYMMETRIES",
    "ElasticPadContact",
    "PadCompliance",
    "constrained_modulus",
    "elastic_pad_contact",
    "pad_compliance",
    "pad_grid",
    "pressure_eccentricity",
    "signorini_nnls",
    "solve_signorini",
]

DEFAULT_ELEMENT_SIZE = 1.5e-3  # m across the pad: e_n within about 1 % (tests, study)
SYMMETRIES = ("auto", "quarter", "full")
MAX_FACE_NODES = 12_000  # the dense compliance is (nodes x nodes) doubles: about 1 GB here
MAX_ITERATIONS = 100
GapFunction = Callable[[np.ndarray, np.ndarray], ArrayLike]


def constrained_modulus(young: float, poisson: float) -> float:
    """``E (1 - nu) / ((1 + nu)(1 - 2 nu))``, Pa: the stress per unit strain of a layer
    compressed with no lateral strain, the Winkler stiffness times ``h`` of a thin layer
    far from its edges (it equals ``E`` for ``nu = 0``)."""
    young = positive_finite_float("young", young)
    poisson = _check_poisson(poisson)
    return young * (1.0 - poisson) / ((1.0 + poisson) * (1.0 - 2.0 * poisson))


@dataclass(frozen=True, eq=False)
class ElasticPadContact:
    """The elastic pad pressed against a surface: front-face fields on the full pad.

    Grids are the front face's nodes, ``x`` across the width and ``y`` along the height,
    both from the pad centre; arrays indexed ``[row, column] = [y, x]``.

    Attributes
    ----------
    x : (nx,) ndarray
        Node coordinates across the width, m.
    y : (ny,) ndarray
        Node coordinates along the height, m.
    weights : (ny, nx) ndarray
        Lumped area of each node (the integral of its shape function over the face), m^2.
    pressure : (ny, nx) ndarray
        Contact pressure, Pa (nodal contact force over lumped area); zero off contact.
    displacement : (ny, nx) ndarray
        Displacement of the front face into the pad (toward the backing), m.
    gap : (ny, nx) ndarray
        The gap at the nodes as given, m (``+inf`` where the object is not in front).
    interpenetration : (ny, nx) ndarray
        ``max(0, depth - gap)`` at the nodes, m: the Winkler model's field on these nodes.
    in_contact : (ny, nx) bool ndarray
        Nodes in the final active set (touching the object).
    force : float
        Total normal force, N.
    area : float
        Sum of the lumped areas of the nodes in contact, m^2 (resolves the patch's rim to
        about a node spacing).
    eccentricity : float
        ``e_n`` of the pressure about its centre, m.
    center_of_pressure : (2,) ndarray
        ``(x, y)`` of the centre of pressure, m.
    winkler_eccentricity : float
        ``e_n`` of the Winkler pressure (proportional to ``interpenetration``) on the same
        nodes and weights, m: the like-for-like reference.
    winkler_load : float
        ``int max(0, depth - gap) dA`` on the same nodes, m^3; the Winkler force is
        ``k`` times it.
    depth, thickness, young, poisson : float
        The press (m), the pad's thickness (m), Young's modulus (Pa), Poisson's ratio.
    iterations : int
        Active-set iterations used.
    converged : bool
        Whether the active set converged (no tensile force, no penetration).
    method : str
        ``"active-set"``, or ``"nnls"`` when the active set cycled and the same problem
        was finished by Lawson-Hanson non-negative least squares (also an active set).
    """

    x: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    weights: np.ndarray = field(repr=False)
    pressure: np.ndarray = field(repr=False)
    displacement: np.ndarray = field(repr=False)
    gap: np.ndarray = field(repr=False)
    interpenetration: np.ndarray = field(repr=False)
    in_contact: np.ndarray = field(repr=False)
    force: float
    area: float
    eccentricity: float
    center_of_pressure: np.ndarray
    winkler_eccentricity: float
    winkler_load: float
    depth: float
    thickness: float
    young: float
    poisson: float
    iterations: int
    converged: bool
    method: str


@dataclass(frozen=True, eq=False)
class PadCompliance:
    """The front face's normal compliance of a pad with ``E = 1`` Pa.

    Attributes
    ----------
    width, height, thickness : float
        Pad sides along x and y and its thickness, m.
    poisson : float
        Poisson's ratio.
    symmetry : {"quarter", "full"}
        ``"quarter"``: the model is ``x, y >= 0`` with symmetry planes (only gaps
        symmetric about both axes can be pressed); ``"full"``: the whole pad.
    element_size : float
        Element side across the pad as asked, m (the grid divides the sides evenly).
    x, y : ndarray
        Front-face node coordinates of the modelled part (nx,), (ny,), m.
    weights : (ny, nx) ndarray
        Lumped nodal areas of the modelled part, m^2.
    compliance : (ny * nx, ny * nx) ndarray
        ``w = compliance @ f``: inward normal displacements (m) of the front nodes under
        inward nodal forces ``f`` (N) for ``E = 1`` Pa (divide by ``E`` otherwise);
        nodes in row-major ``[y, x]`` order.
    layers : (n,) ndarray
        Element layer thicknesses from the front face to the back, m.
    dofs : int
        Unknowns of the finite-element model.
    """

    width: float
    height: float
    thickness: float
    poisson: float
    symmetry: str
    element_size: float
    x: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    weights: np.ndarray = field(repr=False)
    compliance: np.ndarray = field(repr=False)
    layers: np.ndarray = field(repr=False)
    dofs: int

    def full_grid(self) -> tuple[np.ndarray, np.ndarray]:
        """Front-face node coordinates ``(x, y)`` of the whole pad, (nx,), (ny,), m."""
        if self.symmetry == "full":
            return self.x, self.y
        return _mirror_axis(self.x), _mirror_axis(self.y)

    def press(self, gap: GapFunction, depth: float, young: float) -> ElasticPadContact:
        """Press the pad ``depth`` (m) toward a rigid object with the given gap.

        Parameters
        ----------
        gap : callable
            ``gap(x, y)`` for arrays of pad coordinates (m) of one shape: the distance
            (m, >= 0) along the pad normal from the undeformed front face to the object,
            ``+inf`` where the object is not in front of the pad.
        depth : float
            How far the backing moves toward the object, m.
        young : float
            Young's modulus, Pa.

        Raises
        ------
        ValueError
            For a non-positive depth or modulus, a gap that is NaN, negative, of the
            wrong shape, or (quarter model) not symmetric about both pad axes.
        """
        depth = positive_finite_float("depth", depth)
        young = positive_finite_float("young", young)
        x_full, y_full = self.full_grid()
        gaps = _gap_on_grid(gap, x_full, y_full)
        if self.symmetry == "quarter":
            _check_symmetric(gaps)
            gaps_model = gaps[len(y_full) // 2:, len(x_full) // 2:]
        else:
            gaps_model = gaps
        interpenetration = np.where(np.isfinite(gaps_model), depth - gaps_model, -depth)
        forces, iterations, converged, method = solve_signorini(
            self.compliance, interpenetration.ravel())
        forces = young * forces.reshape(self.weights.shape)  # the compliance is for 1 Pa
        displacement = (self.compliance @ forces.ravel()).reshape(forces.shape) / young
        return self._contact(forces, displacement, gaps, depth, young,
                             (iterations, converged, method))

    def _contact(self, forces, displacement, gaps, depth, young, solver) -> ElasticPadContact:
        pressure, in_contact, weights = forces / self.weights, forces > 0.0, self.weights
        if self.symmetry == "quarter":
            pressure, displacement = _mirror(pressure), _mirror(displacement)
            in_contact, weights = _mirror(in_contact), _mirror_weights(weights)
        x_full, y_full = self.full_grid()
        interpenetration = np.where(np.isfinite(gaps), np.maximum(depth - gaps, 0.0), 0.0)
        eccentricity, centre = pressure_eccentricity(x_full, y_full, weights, pressure)
        winkler_eccentricity, _ = pressure_eccentricity(x_full, y_full, weights,
                                                        interpenetration)
        return ElasticPadContact(
            x=x_full, y=y_full, weights=weights, pressure=pressure,
            displacement=displacement, gap=gaps, interpenetration=interpenetration,
            in_contact=in_contact, force=float(np.sum(pressure * weights)),
            area=float(np.sum(weights[in_contact])), eccentricity=eccentricity,
            center_of_pressure=centre, winkler_eccentricity=winkler_eccentricity,
            winkler_load=float(np.sum(interpenetration * weights)), depth=depth,
            thickness=self.thickness, young=young, poisson=self.poisson,
            iterations=solver[0], converged=solver[1], method=solver[2],
        )


def pad_compliance(width: float, height: float, thickness: float, poisson: float, *,
                   element_size: float = DEFAULT_ELEMENT_SIZE,
                   symmetry: str = "quarter") -> PadCompliance:
    """Build the pad's finite-element model and its front-face normal compliance.

    Parameters
    ----------
    width, height : float
        Pad sides along x and y, m.
    thickness : float
        Soft layer thickness ``h``, m.
    poisson : float
        Poisson's ratio, ``-1 < nu < 0.5`` (accuracy checked up to 0.49).
    element_size : float, default 1.5e-3
        Element side across the pad, m; the front element layer is as thick (at most half
        the thickness) and the layers grow by 1.5 toward the back.
    symmetry : {"quarter", "full"}, default "quarter"
        Model a quarter with symmetry planes (for gaps symmetric about both pad axes; a
        quarter of the cost) or the whole pad. A full model has exactly twice the
        quarter's elements per side, so both give the same answer on a symmetric gap.

    Returns
    -------
    PadCompliance

    Raises
    ------
    ValueError
        For non-positive sizes, a Poisson's ratio outside (-1, 0.5), an unknown
        symmetry, or an element size so small that the dense compliance would not fit.
    """
    width = positive_finite_float("width", width)
    height = positive_finite_float("height", height)
    thickness = positive_finite_float("thickness", thickness)
    poisson = _check_poisson(poisson)
    element_size = positive_finite_float("element_size", element_size)
    if symmetry not in ("quarter", "full"):
        raise ValueError(f"symmetry must be 'quarter' or 'full', got {symmetry!r}")
    per_x, per_y = _divisions(width, height, element_size)
    if symmetry == "quarter":
        xs, ys = np.linspace(0.0, width / 2, per_x + 1), np.linspace(0.0, height / 2, per_y + 1)
    else:
        xs = np.linspace(-width / 2, width / 2, 2 * per_x + 1)
        ys = np.linspace(-height / 2, height / 2, 2 * per_y + 1)
    layers = element_layers(thickness, element_size)
    zs = (thickness - np.concatenate([[0.0], np.cumsum(layers)]))[::-1]
    zs[0] = 0.0  # the back face, exactly, whatever the rounding of the sum
    stiffness, shape = assemble_stiffness(xs, ys, zs, poisson)
    compliance, dofs = front_compliance(stiffness, shape, symmetry == "quarter")
    weights = np.outer(lumped_weights(ys), lumped_weights(xs))
    return PadCompliance(width=width, height=height, thickness=thickness, poisson=poisson,
                         symmetry=symmetry, element_size=element_size,
                         x=quadratic_nodes(xs), y=quadratic_nodes(ys), weights=weights,
                         compliance=compliance, layers=layers, dofs=dofs)


def elastic_pad_contact(gap: GapFunction, width: float, height: float, thickness: float,
                        young: float, poisson: float, depth: float, *,
                        element_size: float = DEFAULT_ELEMENT_SIZE,
                        symmetry: str = "auto") -> ElasticPadContact:
    """Press an elastic pad ``depth`` into a rigid surface given by its gap (SI units).

    ``symmetry="auto"`` models a quarter when the gap is symmetric about both pad axes
    on the front-face nodes, else the whole pad. See :func:`pad_compliance` for the
    parameters and :meth:`PadCompliance.press` for ``gap`` and the errors.
    """
    if symmetry not in SYMMETRIES:
        raise ValueError(f"symmetry must be one of {SYMMETRIES}, got {symmetry!r}")
    if symmetry == "auto":
        probe = pad_grid(width, height, element_size)
        symmetry = "quarter" if _is_symmetric(_gap_on_grid(gap, *probe)) else "full"
    pad = pad_compliance(width, height, thickness, poisson, element_size=element_size,
                         symmetry=symmetry)
    return pad.press(gap, depth, young)


def pad_grid(width: float, height: float,
             element_size: float = DEFAULT_ELEMENT_SIZE) -> tuple[np.ndarray, np.ndarray]:
    """Front-face node coordinates ``(x, y)`` (m) of the whole pad for ``element_size``,
    the same for the quarter and the full model."""
    width = positive_finite_float("width", width)
    height = positive_finite_float("height", height)
    per_x, per_y = _divisions(width, height,
                              positive_finite_float("element_size", element_size))
    return (np.linspace(-width / 2, width / 2, 4 * per_x + 1),
            np.linspace(-height / 2, height / 2, 4 * per_y + 1))


def _divisions(width: float, height: float, element_size: float) -> tuple[int, int]:
    """Elements across half the width and half the height (the quarter model's), checked
    to give no more front-face nodes than the dense compliance can hold (full model)."""
    per_x = max(1, math.ceil(width / 2 / element_size - 1e-9))
    per_y = max(1, math.ceil(height / 2 / element_size - 1e-9))
    if (4 * per_x + 1) * (4 * per_y + 1) > MAX_FACE_NODES:
        raise ValueError(f"element_size={element_size!r} m gives {(4 * per_x + 1)} x "
                         f"{(4 * per_y + 1)} front-face nodes, more than {MAX_FACE_NODES}; "
                         f"use a larger element_size")
    return per_x, per_y


def pressure_eccentricity(x: np.ndarray, y: np.ndarray, weights: np.ndarray,
                          pressure: np.ndarray) -> tuple[float, np.ndarray]:
    """The eccentricity of a pressure field on a grid, as the Winkler patch defines it.

    ``e_n = sum w p |r - c| / sum w p`` with ``c = sum w p r / sum w p`` the centre of
    pressure: paper Eq. 13-14 as :mod:`softgrasp.contact.patch` integrates it (there with
    trapezoidal weights and ``p`` the interpenetration).

    Parameters
    ----------
    x : (nx,) ndarray
        Node coordinates across the grid's columns, m.
    y : (ny,) ndarray
        Node coordinates along its rows, m.
    weights : (ny, nx) ndarray
        Quadrature weight (area) of each node, m^2.
    pressure : (ny, nx) ndarray
        Pressure (any unit; only its shape matters) at the nodes.

    Returns
    -------
    (float, (2,) ndarray)
        ``e_n`` in m and the centre of pressure ``(x, y)`` in m; ``(0, (0, 0))`` when the
        pressure is zero everywhere.
    """
    load = weights * pressure
    total = float(np.sum(load))
    if total <= 0.0:
        return 0.0, np.zeros(2)
    grid_x, grid_y = np.meshgrid(x, y)
    centre = np.array([np.sum(load * grid_x), np.sum(load * grid_y)]) / total
    radius = np.hypot(grid_x - centre[0], grid_y - centre[1])
    return float(np.sum(load * radius) / total), centre


def solve_signorini(compliance: np.ndarray,
                    interpenetration: np.ndarray) -> tuple[np.ndarray, int, bool, str]:
    """Frictionless unilateral contact of nodes with the compliance ``compliance``.

    Finds nodal forces ``f >= 0`` with displacements ``w = compliance @ f`` such that
    ``w >= d`` (no node penetrates the object, ``d`` the interpenetration of the
    undeformed pad) and ``f_i (w_i - d_i) = 0`` (force only where touching). Starting from
    the Winkler set ``d > 0``, each iteration prescribes ``w = d`` on the active nodes
    (traction-free elsewhere), then releases the active nodes whose force pulls and adds
    the inactive ones that penetrate. Should the sets cycle, the same problem (a convex
    quadratic program) is finished by Lawson-Hanson NNLS.

    Parameters
    ----------
    compliance : (n, n) ndarray
        Symmetric positive definite, m/N.
    interpenetration : (n,) ndarray
        ``d``, m (negative: clear of the object).

    Returns
    -------
    (forces (n,) ndarray in N, iterations, converged, method)
    """
    d = np.asarray(interpenetration, dtype=float)
    forces = np.zeros_like(d)
    if not np.any(d > 0.0):
        return forces, 0, True, "active-set"
    scale_d = float(np.max(d))
    active, seen = d > 0.0, set()
    for iteration in range(1, MAX_ITERATIONS + 1):
        forces = np.zeros_like(d)
        chosen = np.flatnonzero(active)
        block = compliance[np.ix_(chosen, chosen)]
        forces[chosen] = scipy.linalg.cho_solve(scipy.linalg.cho_factor(block), d[chosen])
        displacement = compliance @ forces
        pulling = active & (forces < -1e-10 * np.max(np.abs(forces)))
        penetrating = ~active & (displacement < d - 1e-9 * scale_d)
        if not (pulling.any() or penetrating.any()):
            return forces, iteration, True, "active-set"
        seen.add(active.tobytes())
        active = (active & ~pulling) | penetrating
        if active.tobytes() in seen or not active.any():
            break
    finished = signorini_nnls(compliance, d)
    if finished is None:
        return forces, iteration, False, "nnls"
    return finished, iteration, True, "nnls"


def signorini_nnls(compliance: np.ndarray, interpenetration: np.ndarray) -> np.ndarray | None:
    """The problem of :func:`solve_signorini` by Lawson-Hanson NNLS: nodal forces (n,) in N,
    or None if NNLS ran out of iterations.

    ``min 1/2 f'Cf - d'f`` over ``f >= 0`` (whose optimality conditions are the contact
    conditions) is ``min |L'f - L^-1 d|^2`` with ``C = L L'``.
    """
    from scipy.optimize import nnls

    lower = np.linalg.cholesky(compliance)
    target = scipy.linalg.solve_triangular(lower, np.asarray(interpenetration, dtype=float),
                                           lower=True)
    try:
        forces, _ = nnls(lower.T, target, maxiter=50 * len(target))
    except RuntimeError:  # scipy's "too many iterations"
        return None
    return forces


def _check_poisson(poisson) -> float:
    try:
        value = float(poisson)
    except (TypeError, ValueError):
        raise ValueError(f"poisson must be a number in (-1, 0.5), got {poisson!r}") from None
    if not (-1.0 < value < 0.5):
        raise ValueError(f"poisson must be a number in (-1, 0.5), got {poisson!r}")
    return value


def _mirror_axis(half: np.ndarray) -> np.ndarray:
    return np.concatenate([-half[:0:-1], half])


def _mirror(quarter: np.ndarray) -> np.ndarray:
    """A quarter field on ``x, y >= 0`` mirrored onto the whole face."""
    upper = np.concatenate([quarter[:, :0:-1], quarter], axis=1)
    return np.concatenate([upper[:0:-1], upper], axis=0)


def _mirror_weights(quarter: np.ndarray) -> np.ndarray:
    """Mirrored lumped areas: the nodes on a symmetry line get both halves' shares."""
    full = _mirror(quarter)
    ny, nx = quarter.shape
    full[:, nx - 1] *= 2.0
    full[ny - 1, :] *= 2.0
    return full


def _gap_on_grid(gap: GapFunction, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    if not callable(gap):
        raise ValueError(f"gap must be a function gap(x, y) of pad coordinates in m, "
                         f"got {type(gap).__name__}")
    grid_x, grid_y = np.meshgrid(x, y)
    try:
        values = np.asarray(gap(grid_x, grid_y), dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"gap(x, y) must return numbers for arrays of pad coordinates: "
                         f"{error}") from None
    if values.shape != grid_x.shape:
        values = np.broadcast_to(values, grid_x.shape).copy() if values.size == 1 else values
    if values.shape != grid_x.shape:
        raise ValueError(f"gap(x, y) must return an array of the shape of x, "
                         f"{grid_x.shape}, got {values.shape}")
    if np.isnan(values).any():
        raise ValueError("gap(x, y) returned NaN; use +inf where the object is not in front "
                         "of the pad")
    if np.min(values) < -1e-12:
        raise ValueError(f"gap(x, y) must be >= 0 (the object in front of the pad face), "
                         f"got {np.min(values)!r} m")
    return np.maximum(values, 0.0)


def _is_symmetric(gaps: np.ndarray) -> bool:
    finite = np.isfinite(gaps)
    scale = float(np.max(np.abs(gaps[finite]), initial=0.0))

    def same(mirrored: np.ndarray) -> bool:
        if not np.array_equal(finite, np.isfinite(mirrored)):
            return False
        return bool(np.all(np.abs(gaps[finite] - mirrored[finite]) <= 1e-9 * scale + 1e-15))

    return same(gaps[:, ::-1]) and same(gaps[::-1, :])


def _check_symmetric(gaps: np.ndarray) -> None:
    if not _is_symmetric(gaps):
        raise ValueError("gap(x, y) is not symmetric about both pad axes, so the quarter "
                         "model does not apply; use symmetry='full'")
