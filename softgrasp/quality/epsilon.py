"""Ferrari–Canny epsilon on the exact soft cones, with a certificate ``lower <= eps <= upper``.

The grasp wrench space ``W`` (torques divided by ``torque_scale``) is built from each contact's
unit-normal-force set ``E_i = {c_i + B_i v : ||v|| <= 1}`` (see ``contact.unit_wrench_sets``):

- ``norm="L1"`` (total normal force <= 1): ``W = conv(0, E_1, ..., E_k)``, support function
  ``h(u) = max(0, max_i h_i(u))``;
- ``norm="Linf"`` (each normal force <= 1): ``W = E'_1 + ... + E'_k`` with
  ``E'_i = conv(0, E_i)``, support function ``h(u) = sum_i max(0, h_i(u))``;

where ``h_i(u) = c_i·u + ||B_iᵀu||``. The radius of the largest origin-centred ball in ``W``
is ``eps = min_{||u|| = 1} h(u)`` (zero unless the grasp is force closure).

Bounds (derivations in ``docs/quality.md``):

- upper: ``h(u)`` of any unit direction ``u`` bounds ``eps`` from above. Directions come
  from a seeded sample and a local descent whose every step is one SOCP,
  ``min h(u) s.t. d·u = 1`` (its minimiser ``u`` gives ``h(u/||u||) <= h(d)``).
- lower: every support point of ``W`` lies in ``W``, so the polytope ``P`` they span is
  inside ``W`` and its inradius (when the origin is interior) is at most ``eps``. ``P`` is
  refined where it is weakest: the support points in the normals of the facets nearer than
  ``upper / (1 + tol)`` are added (each such normal is also an upper-bound candidate), until
  ``upper / lower - 1 <= tol``. Two ways to get the facets:

  * ``method="facet_pairs"`` (two soft contacts, either norm; the default there): ``P`` is
    ``conv(P_1, P_2)`` (L1) or ``conv(0, P_1) + conv(0, P_2)`` (Linf) with ``P_i``
    inscribed in ``E_i``, and its facets are enumerated in closed form from the facets and
    edges of two 3-D hulls (``two_finger``), no 6-D hull. It is warm-started: after one
    coarse round the local minima of ``h`` are found by Newton's method and ``P`` is
    refined around their support points at once (``two_finger_warm``);
  * ``method="facet_pairs_cold"``: the same certificate refined from a fixed lattice by
    Kelley's cuts alone, with an SOCP descent at the end (the method before the warm
    start, kept for comparison);
  * ``method="qhull"`` (any grasp): qhull on the 6-D support points, the smallest facet
    offset it reports.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import cast

import clarabel
import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import ConvexHull, QhullError

from softgrasp.quality._conic import (
    ReusableSolver,
    SparsePattern,
    cvxpy_status_name,
    validate_backend,
)
from softgrasp.quality.conditioning import WrenchFrame
from softgrasp.quality.contact import (
    Contact,
    _finite_scalar,
    unit_wrench_sets,
    validate_center,
    validate_contacts,
    validate_torque_scale,
)
from softgrasp.quality.descent import descend, polish
from softgrasp.quality.two_finger import TwoContactGeometry, two_finger_bounds
from softgrasp.quality.two_finger_fast import Refinement, lattice
from softgrasp.quality.two_finger_warm import local_minima, patched_refinement
from softgrasp.quality.wrench_space import WrenchSpace

NORMS = ("L1", "Linf")
METHODS = ("auto", "facet_pairs", "facet_pairs_cold", "qhull")
_RANK_TOLERANCE = 1e-9
_CLOSURE_TOLERANCE = 1e-9
_SAMPLE_SEED = 20240607
_SAMPLE_SIZE = 256
_FACETS_PER_ROUND = 24
_STENCIL_SPREADS = (0.2,)
_INITIAL_SAMPLES = 0
_LATTICE_POINTS = 12  # the first round's points per pad
_BASE_POINTS = 12  # the coarse lattice under the patches from the second round on


@dataclass(frozen=True)
class EpsilonResult:
    """Outcome of :func:`wrench_ball`.

    Attributes
    ----------
    value : float
        The epsilon quality (N, torques divided by ``torque_scale``): ``upper``, the support
        value of an actual direction, descended to a local minimum of ``h`` (not always the
        global one), so ``eps <= value <= (1 + tol) eps`` when ``status == "optimal"`` and
        no closer than that is promised; 0 when the grasp is not force closure.
    lower, upper : float
        Certified bounds, ``lower <= eps <= upper`` and ``upper / lower - 1 <= tol`` when
        ``status == "optimal"``. Not force closure: ``lower = 0`` and ``upper`` is the
        support value of ``direction``, zero up to the closure test's tolerance.
    status : str
        ``"optimal"``, ``"not_force_closure"``, ``"max_iterations"`` (the refinement
        budget ran out; the bounds are still valid but wider than asked) or
        ``"solver_error: ..."`` (the force-closure SOCP failed; ``value`` is NaN).
    direction : ndarray, shape (6,)
        A unit wrench direction ``u`` with ``h(u) = upper`` (the weakest direction), in the
        requested frame (torques about ``center`` divided by ``torque_scale``). Not force
        closure: a wrench no contact can push along (``h_i(u) <= 0`` for every contact),
        from the closure program's multipliers or, when the contacts' wrenches span fewer
        than six dimensions, orthogonal to all of them. ``"solver_error: ..."``: the best
        sampled direction, ``upper`` its (valid but loose) support value.
    hull_vertices : int
        Vertices of the final inner polytope whose inradius is ``lower`` (for
        ``"facet_pairs"``: of its two 3-D hulls, one per contact).
    conic_solves : int
        Second-order cone programs solved (closure test and descent steps; the warm
        ``"facet_pairs"`` path often needs none: an inscribed ball proves closure and
        Newton's method polishes the value).
    method : str
        The lower-bound certificate that ran: ``"facet_pairs"``, ``"facet_pairs_cold"`` or
        ``"qhull"``.
    """

    value: float
    lower: float
    upper: float
    status: str
    direction: np.ndarray
    hull_vertices: int
    conic_solves: int
    method: str = "qhull"


# ---------------------------------------------------------------------------------------------
# Conic subproblems, each stated once for Clarabel's direct API and once in cvxpy.
# ---------------------------------------------------------------------------------------------


@lru_cache(maxsize=64)
def _closure_program(k: int):
    """max s  s.t.  sum_i M_i z_i = 0, sum λ = 1, (λ_i - s, y_i) in SOC(4). x = [z (4k), s]."""
    n = 4 * k + 1
    m = 7 + 4 * k
    mask = np.zeros((m, n), dtype=bool)
    mask[:6, : 4 * k] = True
    mask[6, 0 : 4 * k : 4] = True
    for i in range(k):
        mask[7 + 4 * i : 11 + 4 * i, 4 * i : 4 * i + 4] = np.eye(4, dtype=bool)
        mask[7 + 4 * i, -1] = True
    q = np.zeros(n)
    q[-1] = -1.0
    cones = [clarabel.ZeroConeT(7)] + [clarabel.SecondOrderConeT(4) for _ in range(k)]
    return ReusableSolver(q, SparsePattern(mask), cones)


def _closure_margin(space: WrenchSpace, backend: str) -> tuple[float, np.ndarray | None]:
    """Largest ``s`` with an equilibrium whose every force is ``s`` inside its cone, and the
    multiplier ``u`` (6,) of the equilibrium rows (None where the solver gives none).

    The dual program is ``min t s.t. h_i(u) <= t, k t - Σ c_i·u = 1``, so at ``s* = t* <= 0``
    the multiplier is a wrench direction along which no contact can push, ``h_i(u) <= 0``
    (for an infeasible program, Clarabel's certificate in its place does the same).
    """
    k = space.k
    if backend == "cvxpy":
        import cvxpy as cp

        z = cp.Variable((k, 4))
        s = cp.Variable()
        # sum() of expressions is typed ``Any | int``; the comparison is a constraint.
        balance = cast("cp.constraints.Constraint",
                       sum(space.M[i] @ z[i] for i in range(k)) == 0)
        constraints = [balance, cp.sum(z[:, 0]) == 1]
        constraints += [cp.SOC(z[i, 0] - s, z[i, 1:]) for i in range(k)]
        problem = cp.Problem(cp.Maximize(s), constraints)
        try:
            problem.solve(solver=cp.CLARABEL)
        except cp.error.SolverError:
            return np.nan, None
        status = cvxpy_status_name(problem.status)
        dual = None if balance.dual_value is None else np.asarray(balance.dual_value, float)
        if status == "optimal":
            return float(s.value), dual  # type: ignore[arg-type]  # cvxpy: set when optimal
        return (0.0 if status == "infeasible" else np.nan), dual
    solver = _closure_program(k)
    A = np.zeros((7 + 4 * k, 4 * k + 1))
    b = np.zeros(7 + 4 * k)
    A[:6, : 4 * k] = space.M.transpose(1, 0, 2).reshape(6, 4 * k)
    A[6, 0 : 4 * k : 4] = 1.0
    b[6] = 1.0
    for i in range(k):
        A[7 + 4 * i : 11 + 4 * i, 4 * i : 4 * i + 4] = -np.eye(4)
        A[7 + 4 * i, -1] = 1.0
    status, x, z = solver.solve(A, b)
    dual = None if z is None else z[:6].copy()
    if status == "optimal":
        return float(x[-1]), dual
    return (0.0 if status == "infeasible" else np.nan), dual


# ---------------------------------------------------------------------------------------------
# Inner polytope refinement.
# ---------------------------------------------------------------------------------------------


def _nearest_points(space: WrenchSpace, u: np.ndarray, slack: float = 1e-6) -> list:
    """Points of ``W`` on the face exposed by ``u`` closest to the origin (witness seeds).

    At a minimiser ``u*`` of ``h`` on the sphere, ``eps·u*`` is a convex combination of the
    support points of the pieces active there; this returns that combination for the pieces
    within ``slack`` of the maximum, found by a few projected-gradient steps on the simplex.
    """
    values, _ = space.pieces(u[None])
    values = values[0]
    points = space.support_point(u[None])
    if space.norm != "L1" or values.max() <= 0:
        return [points[0]]
    _, BtU = space.pieces(u[None])
    lengths = np.linalg.norm(BtU[0], axis=1, keepdims=True)
    V = np.divide(BtU[0], lengths, out=np.zeros_like(BtU[0]), where=lengths > 0)
    pieces = space.c + np.einsum("kjm,km->kj", space.B, V)
    active = pieces[values >= values.max() - slack * max(1.0, abs(values.max()))]
    weights = np.full(len(active), 1.0 / len(active))
    requested = active if space.frame is None else space.frame.points(active)
    gram = requested @ requested.T
    step = 1.0 / max(float(np.linalg.norm(gram, 2)), 1e-300)
    for _ in range(200):
        weights = _project_simplex(weights - step * (gram @ weights))
    return [points[0], weights @ active]


def _project_simplex(v: np.ndarray) -> np.ndarray:
    ordered = np.sort(v)[::-1]
    cumulative = np.cumsum(ordered) - 1.0
    index = np.arange(1, len(v) + 1)
    rho = np.nonzero(ordered - cumulative / index > 0)[0][-1]
    return np.maximum(v - cumulative[rho] / (rho + 1.0), 0.0)


@lru_cache(maxsize=4)
def _sample_directions(count: int) -> np.ndarray:
    """Seeded directions, the same on every call (cached, read-only)."""
    rng = np.random.default_rng(_SAMPLE_SEED)
    U = rng.standard_normal((count, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    samples = np.concatenate([np.eye(6), -np.eye(6), U])
    samples.setflags(write=False)
    return samples


def wrench_ball(contacts: Sequence[Contact], center: ArrayLike, torque_scale: float,
                norm: str = "L1", tol: float = 1e-2, backend: str = "clarabel",
                max_iterations: int = 60, method: str = "auto") -> EpsilonResult:
    """Ferrari–Canny epsilon of a grasp on the exact friction cones, with certified bounds.

    Parameters
    ----------
    contacts : sequence of Contact, length k
    center : array_like, shape (3,)
        Point (metres) about which torques are taken, usually the centre of mass. It may be
        far from the contacts (1 km from a 60 mm grasp is tested): such frames are solved
        in coordinates at the contacts' centroid and mapped back exactly (``conditioning``).
    torque_scale : float
        Length (metres) dividing the torques so that forces and torques compare.
    norm : {"L1", "Linf"}
        ``"L1"``: total normal force <= 1 (hull of the union); ``"Linf"``: each normal force
        <= 1 (Minkowski sum).
    tol : float
        Relative gap asked of the certificate, ``upper / lower - 1 <= tol``.
    backend : {"clarabel", "cvxpy"}
        Who solves the conic subproblems; the bounds are verified in numpy either way.
    max_iterations : int
        Budget of refinement rounds; when exhausted ``status == "max_iterations"`` (the
        bounds are still valid, only wider than asked).
    method : {"auto", "facet_pairs", "facet_pairs_cold", "qhull"}
        How the lower bound is certified. ``"facet_pairs"``: the inscribed polytope of two
        soft contacts, its facets enumerated in closed form from two 3-D hulls (exactly
        two soft contacts with ``mu, en > 0``, either norm; see ``two_finger``), refined
        around the local minima of ``h`` found by Newton's method (``two_finger_warm``).
        ``"facet_pairs_cold"``: the same certificate refined from a fixed lattice (the
        earlier method, about 3× slower at tol 1e-2 and 5× at 1e-3; for comparisons).
        ``"qhull"``: the 6-D qhull refinement that works for any grasp. ``"auto"`` takes
        ``"facet_pairs"`` where it applies, else ``"qhull"``; a two-contact geometry too
        degenerate for the closed form (rank of the wrench maps) also falls back to
        ``"qhull"``.
        ``EpsilonResult.method`` says which one ran.

    Returns
    -------
    EpsilonResult
        ``value`` (N, with torques divided by ``torque_scale``), ``lower``, ``upper``,
        ``status``, the weakest ``direction`` and work counters.
    """
    contacts, center, torque_scale, tol = _checked_arguments(
        contacts, center, torque_scale, norm, tol, backend, max_iterations, method)
    # A far centre or an odd torque scale is solved in well-scaled coordinates and mapped
    # back exactly (``conditioning``); ordinary frames are used as given.
    frame = WrenchFrame.for_contacts(contacts, center, torque_scale)
    c, B = unit_wrench_sets(contacts, frame.center, frame.torque_scale)
    space = WrenchSpace(c, B, norm, frame)
    result = _solve(space, tol, backend, max_iterations, method)
    if frame.identity:
        return result
    return replace(result, direction=frame.requested(result.direction))


def _solve(space: WrenchSpace, tol, backend, max_iterations, method) -> EpsilonResult:
    """:func:`wrench_ball` in the frame of ``space``; ``direction`` is left in that frame."""
    c, B, norm = space.c, space.B, space.norm
    if method in ("auto", "facet_pairs") and space.k == 2:
        geometry = TwoContactGeometry.build(c, B, norm, space.frame)
        if geometry is not None:
            return _solve_warm(space, geometry, tol, backend, max_iterations)
    pairs = (method != "qhull" and space.k == 2
             and TwoContactGeometry.applicable(c, B, norm))
    chosen = "facet_pairs_cold" if pairs else "qhull"

    samples, values = _samples(space)
    best = int(np.argmin(values))
    u_best, upper = samples[best], float(values[best])
    not_closed = _unless_force_closure(space, backend, u_best, upper, chosen)
    if not_closed is not None:
        return not_closed
    solves = 1
    if pairs:
        bounds = two_finger_bounds(TwoContactGeometry(c, B, space.frame), space.value, upper,
                                   u_best, tol, max_iterations, norm)
        # The best candidate is certified within tol of eps; the descent can only lower it,
        # into a local minimum of h that need not be the global one: value is as close to
        # eps as tol certifies, no closer (docs/quality.md, "What value guarantees").
        u_best, upper, used = descend(space, bounds.direction, bounds.upper, backend)
        solves += used
        if bounds.reliable:
            lower = min(max(bounds.lower, 0.0), upper)
            status = "optimal" if upper <= lower * (1.0 + tol) else "max_iterations"
            return EpsilonResult(upper, lower, upper, status, u_best, bounds.vertices, solves,
                                 chosen)
    else:
        order = np.argsort(values)
        for start in order[:2]:
            u, value, used = descend(space, samples[start], float(values[start]), backend)
            solves += used
            if value < upper:
                u_best, upper = u, value
    # Also where the closed form gave up (qhull error on a 3-D hull or failed self-check).
    return _qhull_result(space, u_best, upper, tol, backend, max_iterations, solves)


def _samples(space: WrenchSpace) -> tuple[np.ndarray, np.ndarray]:
    samples = _sample_directions(_SAMPLE_SIZE)
    return samples, space.value(samples)


def _solve_warm(space: WrenchSpace, geometry: TwoContactGeometry, tol, backend,
                max_iterations) -> EpsilonResult:
    """``method="facet_pairs"``: one round of the facet-pair certificate on a coarse
    lattice, Newton from its weakest normal, then the refinement from points patched
    around the local minima found (``two_finger_warm``).

    When the first round certifies a positive lower bound, the inscribed ball proves force
    closure and neither the closure SOCP nor the sample directions are needed; otherwise
    that test runs as on the cold path (which reports a grasp that is not closed with the
    sample minimum as ``upper``).
    """
    first, hull = lattice(_LATTICE_POINTS)
    bounds = Refinement(geometry, space.value, space.norm, tol, (first, first), (hull, hull))
    more = bounds.step(refine=False)
    solves = 0
    if not (bounds.reliable and bounds.lower > 0.0):
        samples, values = _samples(space)
        best = int(np.argmin(values))
        not_closed = _unless_force_closure(space, backend, samples[best], float(values[best]),
                                           "facet_pairs")
        if not_closed is not None:
            return not_closed
        solves += 1
        if not (bounds.reliable and np.isfinite(bounds.upper)):
            return _qhull_result(space, samples[best], float(values[best]), tol, backend,
                                 max_iterations, solves)
    lower, exact, budget = bounds.lower, np.inf, max_iterations - 1
    minima = local_minima(space, bounds.normals) if more and budget > 0 else []
    points = (lattice(_BASE_POINTS)[0],) * 2
    # Where Newton declines from the first round's normals (one pad without friction at
    # the minimum, a circle of minima, a far centre, or a first round still far off),
    # Kelley's refinement goes on as on the cold path, and Newton is retried each round.
    while not minima and more and budget > 0 and bounds.refine():
        more, budget = bounds.step(refine=False), budget - 1
        minima = local_minima(space, bounds.normals) if more and budget > 0 else []
        points = (bounds.points[0], bounds.points[1])
    if minima:
        exact, lower = minima[0][1], max(lower, bounds.lower)
        # The points hold the first round's lattice, so an interior origin stays so.
        bounds = patched_refinement(space, geometry, minima, tol, budget, points,
                                    bounds.interior and _BASE_POINTS == _LATTICE_POINTS)
    if not bounds.reliable:  # a qhull error on a 3-D hull or the self-check failed
        return _qhull_result(space, bounds.direction, bounds.upper, tol, backend,
                             max_iterations, solves)
    u_best, upper = bounds.direction, bounds.upper
    if upper < exact:  # not a verified minimum (a facet normal): polish it into one
        u_best, upper, used = polish(space, u_best, upper, backend)
        solves += used
    lower = min(max(lower, bounds.lower, 0.0), upper)
    status = "optimal" if upper <= lower * (1.0 + tol) else "max_iterations"
    return EpsilonResult(upper, lower, upper, status, u_best, bounds.vertices, solves,
                         "facet_pairs")


def _qhull_result(space, u_best, upper, tol, backend, max_iterations,
                  solves) -> EpsilonResult:
    lower, upper, u_best, status, hull_size, used = _qhull_bounds(
        space, u_best, upper, tol, backend, max_iterations, _sample_directions(_SAMPLE_SIZE))
    return EpsilonResult(upper, lower, upper, status, u_best, hull_size, solves + used, "qhull")


def _checked_arguments(contacts, center, torque_scale, norm, tol, backend, max_iterations,
                       method):
    contacts = validate_contacts(contacts)
    center = validate_center(center)
    torque_scale = validate_torque_scale(torque_scale)
    if norm not in NORMS:
        raise ValueError(f"norm must be one of {NORMS}, got {norm!r}")
    tol = _finite_scalar(tol, "tol", minimum=0.0, strict=True)
    validate_backend(backend)
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)) \
            or max_iterations < 1:
        raise ValueError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if method in ("facet_pairs", "facet_pairs_cold") and (
            len(contacts) != 2 or any(contact.cone_dimension != 4 for contact in contacts)):
        raise ValueError(
            f"method={method!r} needs exactly two soft contacts with mu > 0 and en > 0, "
            f"got {[(c.model, c.mu, c.en) for c in contacts]!r}")
    return contacts, center, torque_scale, tol


def _unless_force_closure(space, backend, u_best, upper, chosen) -> EpsilonResult | None:
    """The result of a grasp that is not force closure (or whose closure test failed),
    or None when it is.

    Not force closure means ``eps = 0``: some unit ``u`` has ``h_i(u) <= 0`` for every
    contact, a wrench that no contact force can push along. That ``u`` is reported as
    ``direction`` and its support value (zero up to the closure test's tolerance) as
    ``upper``; the smallest sampled value, which used to stand there, bounded nothing
    useful (0.26 on a random pair whose epsilon is 0).
    """
    generators = space.M.transpose(1, 0, 2).reshape(6, -1)
    singular = np.linalg.svd(generators, compute_uv=False)
    margin, dual = _closure_margin(space, backend)
    if not np.isfinite(margin):
        return EpsilonResult(np.nan, 0.0, upper, "solver_error: closure test", u_best, 0,
                             1, chosen)
    full_rank = singular[-1] > _RANK_TOLERANCE * singular[0]
    if full_rank and margin > _CLOSURE_TOLERANCE:
        return None
    if not full_rank:  # orthogonal to every generator: h_i = 0 for all contacts
        candidates = [np.linalg.svd(generators)[0][:, -1]]
    elif dual is not None and np.linalg.norm(dual) > 0:
        unit = dual / np.linalg.norm(dual)
        candidates = [unit, -unit]  # the sign convention does not matter
    else:
        candidates = []
    # One direction at a time, as before: a batched evaluation rounds the ~1e-16 support
    # values of the rank-deficient case differently, and the golden plans pin them.
    for candidate in candidates:
        value = float(space.value(candidate[None])[0])
        if value < upper:
            u_best, upper = candidate, value
    return EpsilonResult(0.0, 0.0, upper, "not_force_closure", u_best, 0, 1, chosen)


def _qhull_bounds(space, u_best, upper, tol, backend, max_iterations, samples):
    """Refine a 6-D inner polytope by qhull until ``upper / lower - 1 <= tol``."""
    solves = 0
    points = _initial_points(space, u_best, samples[:_INITIAL_SAMPLES])
    lower, status, hull_size = -np.inf, "max_iterations", 0
    for _ in range(max_iterations):
        hull, points = _hull(points)
        if hull is None:
            # Too few or degenerate points so far: widen the set with more support points.
            points = np.concatenate([points, space.support_point(samples[len(points) % 200:][:24])])
            continue
        points = points[hull.vertices]
        hull_size = len(points)
        offsets = space.facet_offsets(hull.equations, points)
        lower = max(lower, float(offsets.min()))
        if lower > 0 and upper <= lower * (1.0 + tol):
            status = "optimal"
            break
        threshold = upper / (1.0 + tol)
        weak = np.flatnonzero(offsets < threshold)
        weak = weak[np.argsort(offsets[weak])][:_FACETS_PER_ROUND]
        normals = hull.equations[weak, :6]
        values = space.value(normals)
        i = int(np.argmin(values))
        if values[i] < upper:
            u, value, used = descend(space, normals[i], float(values[i]), backend)
            solves += used
            u_best, upper = u, value
            points = np.concatenate([points, _nearest_points(space, u_best)])
        cutting = values > offsets[weak] + 1e-12 * upper
        if not np.any(cutting):
            break
        points = np.concatenate([points, space.support_point(normals[cutting])])
    lower = min(max(lower, 0.0), upper)
    return lower, upper, u_best, status, hull_size, solves


def _hull(points: np.ndarray) -> tuple[ConvexHull | None, np.ndarray]:
    """qhull of ``points``, retried without repeated points when it fails.

    A support point can be added twice; exact repeats made qhull's facet merging fail in
    every later round (three hard pads, centre 1 m away), and adding more points did not
    help. Dropping points keeps the polytope inside ``W``.
    """
    try:
        return ConvexHull(points), points
    except QhullError:
        pass
    gaps = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    repeated = np.triu(gaps <= 1e-12 * np.abs(points).max(), 1).any(axis=0)
    if not repeated.any():
        return None, points
    points = points[~repeated]
    try:
        return ConvexHull(points), points
    except QhullError:
        return None, points


def _initial_points(space: WrenchSpace, u_best: np.ndarray, directions: np.ndarray):
    """Support points of ``W``: around the weakest direction, along the axes, at samples."""
    tangent = np.linalg.svd(u_best[None])[2][1:]  # (5, 6) orthonormal, orthogonal to u_best
    rows = []
    for spread in _STENCIL_SPREADS:
        rows += [u_best + spread * t for t in tangent] + [u_best - spread * t for t in tangent]
    stencil = np.array(rows)
    stencil /= np.linalg.norm(stencil, axis=1, keepdims=True)
    probes = np.concatenate([stencil, np.eye(6), -np.eye(6), directions])
    seeds = [space.support_point(probes)] + [np.array(_nearest_points(space, u_best))]
    if space.norm == "L1":
        seeds.append(np.zeros((1, 6)))
    return np.concatenate(seeds)
