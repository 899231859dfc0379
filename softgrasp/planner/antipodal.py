"""An antipodal grasp baseline (Dex-Net / GPD style) evaluated through the planner's stages.

Instead of postures on fitted quadric regions, the baseline samples the mesh:

1. :func:`antipodal_pairs`: ``samples`` surface points, area-weighted and seeded; from
   each a ray into the object along its inward face normal; the first face it meets is
   the opposite point. A pair is kept when the two points are at most the gripper's
   opening apart and the line between them lies inside both friction cones (half-angle
   ``atan(mu)`` about each inward normal).
2. :func:`antipodal_postures`: per pair, ``approaches`` approach directions evenly spaced
   about the closing line, the grasp centre at the pair's midpoint.
3. :func:`plan_antipodal`: the postures lifted clear of the support
   (:func:`~softgrasp.planner.support.lift_postures`) and evaluated by the planner's own
   stages (:func:`~softgrasp.planner.stages.evaluate`: the pads' Winkler patches on the
   mesh, ``too_wide``, the collision rule, the soft-contact quality), so the candidates
   are the planner's :class:`~softgrasp.planner.results.Candidate` objects; the ``ok``
   ones are ranked by the baseline's metric, the hard point-contact epsilon of the SAMPLED
   points and their inward normals in the wrenches' span
   (:func:`softgrasp.quality.point_contact_epsilon`), ties in generation order.

Everything is in SI units (m); normals are unit vectors. The result depends on the mesh's
pose only through the sampling: the same seed draws the same faces and barycentric
coordinates on a rigidly moved copy, whose pairs and postures are the moved ones (the
reference direction of the approaches is taken from the object, not from world axes).
The mesh's faces must be wound outward (as :func:`softgrasp.surface.load_surface` repairs
them).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import trimesh

from .._validation import nonnegative_finite_float, positive_finite_float
from ..gripper import Gripper
from ..postures import ANTIPODAL, Posture
from ..quality import point_contact_epsilon
from ..surface import ObjectProperties, Surface, object_radius
from .results import STATUSES
from .score import _compared
from .settings import PlanSettings
from .stages import Evaluation, evaluate, rank
from .support import lift_postures

__all__ = ["CHUNK_PAIRS", "START_OFFSET", "AntipodalPairs", "AntipodalPlan", "antipodal_pairs",
           "antipodal_postures", "first_hits", "plan_antipodal", "sample_surface"]

START_OFFSET = 1e-7
"""How far inside the surface a ray starts, as a fraction of the object's radius (the
largest distance from its vertices' mean to a vertex): the sampled face itself is skipped
too, so this only keeps the start off the neighbouring faces."""
CHUNK_PAIRS = 400_000
"""Ray-triangle pairs tested at once (memory: about 100 bytes each)."""
_BARYCENTRIC = 1e-12  # a ray this close (in barycentric units) to a triangle's edge hits it
_REFERENCE_FLOOR = 1e-6  # of the object's radius: a reference this short is no direction


@dataclass(frozen=True, eq=False)
class AntipodalPairs:
    """Sampled antipodal point pairs (SI units), in sampling order.

    Attributes
    ----------
    points : (n, 2, 3) ndarray
        The sampled point, then the opposite point the ray met, m.
    normals : (n, 2, 3) ndarray
        Their outward unit face normals.
    faces : (n, 2) ndarray of int
        Their faces in the mesh.
    references : (n, 3) ndarray
        Each pair's first approach direction: a unit vector orthogonal to the closing
        line, toward the mesh's surface centroid from the pair's midpoint (the palm comes
        from outside); when the line passes within ``1e-6`` of the object's radius of
        the centroid, along the sampled face's first edge (from its vertex 0 to 1).
        Both turn with the object.
    samples : int
        Points sampled (kept or not).
    """

    points: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    references: np.ndarray
    samples: int = 0

    def __len__(self) -> int:
        return len(self.points)

    @property
    def inward(self) -> np.ndarray:
        """(n, 2, 3) the normals pointing into the object (the fingers' pushes)."""
        return -self.normals

    @property
    def widths(self) -> np.ndarray:
        """(n,) distance between the two points, m."""
        return np.linalg.norm(self.points[:, 0] - self.points[:, 1], axis=1)

    @property
    def centers(self) -> np.ndarray:
        """(n, 3) midpoints, m."""
        return 0.5 * (self.points[:, 0] + self.points[:, 1])

    @property
    def closing(self) -> np.ndarray:
        """(n, 3) unit vectors from the second point to the first (finger 1's side)."""
        return (self.points[:, 0] - self.points[:, 1]) / self.widths[:, None]


@dataclass(frozen=True, eq=False)
class AntipodalPlan:
    """Result of :func:`plan_antipodal`.

    Attributes
    ----------
    candidates : list of Candidate
        Every posture's candidate in generation order (pair by pair, approaches
        innermost), with the planner's status, reason and quality; ``rank`` set on the
        ``ok`` ones.
    ranked : list of Candidate
        The ``ok`` candidates, largest point-contact epsilon first (ties: generation
        order).
    pairs : AntipodalPairs
        The sampled pairs; candidate ``i`` comes from pair ``i // approaches``.
    point_epsilon : (n_candidates,) ndarray
        The ranking metric per candidate (:func:`softgrasp.quality.point_contact_epsilon`
        of its pair, dimensionless; 0 for a pair that is no force closure with the
        linearized cones); NaN where the candidate is not ``ok``.
    timings : dict
        Seconds per stage: ``pairs``, ``postures``, ``patches``, ``collision``,
        ``quality``, ``point_epsilon``, ``total``.
    message : str
        A summary; says so when no antipodal pair was found.
    """

    candidates: list
    ranked: list
    pairs: AntipodalPairs
    point_epsilon: np.ndarray
    timings: dict = field(default_factory=dict)
    message: str = ""


def _edges(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    v0 = triangles[:, 0]
    return v0, triangles[:, 1] - v0, triangles[:, 2] - v0


def _face_normals(e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """(m, 3) unit normals of the winding (zero for a degenerate face)."""
    cross = np.cross(e1, e2)
    length = np.linalg.norm(cross, axis=1)
    return np.divide(cross, length[:, None], out=np.zeros_like(cross),
                     where=length[:, None] > 0)


def sample_surface(triangles: np.ndarray, samples: int,
                   seed: int | np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted uniform points on triangles.

    Parameters
    ----------
    triangles : (m, 3, 3) ndarray
        Corners, m.
    samples : int
    seed : int or numpy.random.Generator
        For :func:`numpy.random.default_rng`: the face of each sample (one uniform draw
        against the cumulative areas), then its barycentric coordinates (two draws,
        folded into the triangle), so a rigidly moved copy gets the same faces and
        coordinates.

    Returns
    -------
    faces : (samples,) ndarray of int
    points : (samples, 3) ndarray
        m.
    """
    rng = np.random.default_rng(seed)
    v0, e1, e2 = _edges(triangles)
    cumulative = np.cumsum(0.5 * np.linalg.norm(np.cross(e1, e2), axis=1))
    faces = np.searchsorted(cumulative, rng.random(samples) * cumulative[-1], side="right")
    faces = np.minimum(faces, len(triangles) - 1)
    r = rng.random((samples, 2))
    fold = r.sum(axis=1) > 1.0
    r[fold] = 1.0 - r[fold]
    points = v0[faces] + r[:, :1] * e1[faces] + r[:, 1:] * e2[faces]
    return faces, points


def first_hits(triangles: np.ndarray, origins: np.ndarray, directions: np.ndarray,
               skip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first triangle each ray meets (Moller-Trumbore, vectorized in chunks).

    Parameters
    ----------
    triangles : (m, 3, 3) ndarray
        Corners, m.
    origins : (k, 3) ndarray
        m.
    directions : (k, 3) ndarray
        Unit vectors.
    skip : (k,) ndarray of int
        A face each ray ignores (its own; -1 for none).

    Returns
    -------
    distance : (k,) ndarray
        Along the ray to the first hit beyond the origin, m; inf where none.
    face : (k,) ndarray of int
        The face hit (the lowest index among equally near ones); -1 where none.
    """
    v0, e1, e2 = _edges(triangles)
    count = len(origins)
    distance = np.full(count, np.inf)
    face = np.full(count, -1, dtype=np.int64)
    step = max(1, CHUNK_PAIRS // max(len(triangles), 1))
    for start in range(0, count, step):
        chunk = slice(start, start + step)
        d = directions[chunk, None, :]
        p = np.cross(d, e2)  # (c, m, 3)
        det = np.einsum("cmj,mj->cm", p, e1)
        s = origins[chunk, None, :] - v0
        q = np.cross(s, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inverse = 1.0 / det
            u = np.einsum("cmj,cmj->cm", s, p) * inverse
            v = np.einsum("cmj,cmj->cm", np.broadcast_to(d, q.shape), q) * inverse
            t = np.einsum("cmj,mj->cm", q, e2) * inverse
            hit = ((det != 0.0) & (u >= -_BARYCENTRIC) & (v >= -_BARYCENTRIC)
                   & (u + v <= 1.0 + _BARYCENTRIC) & (t > 0.0))
        hit[np.arange(len(hit)), skip[chunk]] &= skip[chunk] < 0
        t = np.where(hit, t, np.inf)
        nearest = np.argmin(t, axis=1)
        best = t[np.arange(len(t)), nearest]
        found = np.isfinite(best)
        distance[chunk] = best
        face[chunk] = np.where(found, nearest, -1)
    return distance, face


def _references(points: np.ndarray, closing: np.ndarray, first_edges: np.ndarray,
                centroid: np.ndarray, radius: float) -> np.ndarray:
    """(n, 3) each pair's first approach direction (see :class:`AntipodalPairs`)."""
    def across(vectors: np.ndarray) -> np.ndarray:
        return vectors - np.sum(vectors * closing, axis=1)[:, None] * closing

    toward = across(centroid - 0.5 * (points[:, 0] + points[:, 1]))
    edge = across(first_edges)
    length = np.linalg.norm(toward, axis=1)
    chosen = np.where((length > _REFERENCE_FLOOR * radius)[:, None], toward, edge)
    return chosen / np.linalg.norm(chosen, axis=1)[:, None]


def _validated_pairs_input(mesh, mu, max_opening, samples, seed) -> tuple:
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"mesh: must be a trimesh.Trimesh with faces, got {mesh!r:.80}")
    mu = nonnegative_finite_float("mu", mu)
    max_opening = positive_finite_float("max_opening", max_opening)
    for name, value, low in (("samples", samples, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise ValueError(f"{name}: must be an integer >= {low}, got {value!r}")
    return mu, max_opening, int(samples), int(seed)


def antipodal_pairs(mesh: trimesh.Trimesh, mu: float, max_opening: float,
                    samples: int = 200, seed: int = 0) -> AntipodalPairs:
    """Antipodal point pairs sampled on a mesh (see the module docstring).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Faces wound outward; vertices in m.
    mu : float
        Friction coefficient (>= 0): the cones' half-angle is ``atan(mu)``.
    max_opening : float
        Largest distance between the two points, m.
    samples : int
        Surface points sampled (:func:`sample_surface`).
    seed : int
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    AntipodalPairs
        The pairs kept, in sampling order: the ray met a face (an open mesh may let it
        out), the points are more than twice the start offset and at most
        ``max_opening`` apart, and the line between them makes an angle of at most
        ``atan(mu)`` (to 1e-12 in its cosine) with both inward normals. Possibly empty.
    """
    mu, max_opening, samples, seed = _validated_pairs_input(mesh, mu, max_opening, samples,
                                                            seed)
    triangles = np.asarray(mesh.triangles, dtype=float)
    v0, e1, e2 = _edges(triangles)
    normals = _face_normals(e1, e2)
    faces, points = sample_surface(triangles, samples, seed)
    _, radius = object_radius(np.asarray(mesh.vertices, dtype=float))
    offset = START_OFFSET * radius
    inward = -normals[faces]
    distance, hit = first_hits(triangles, points + offset * inward, inward, faces)
    found = hit >= 0
    width = np.where(found, distance + offset, np.inf)
    opposite = points + np.where(found, width, 0.0)[:, None] * inward
    line = np.divide(opposite - points, width[:, None], out=np.zeros_like(points),
                     where=found[:, None])
    limit = 1.0 / np.sqrt(1.0 + mu * mu) - 1e-12
    keep = (found & (width > 2.0 * offset) & (width <= max_opening)
            & (np.sum(line * inward, axis=1) >= limit)
            & (np.sum(line * normals[np.maximum(hit, 0)], axis=1) >= limit))
    pair_points = np.stack([points[keep], opposite[keep]], axis=1)
    pair_faces = np.stack([faces[keep], hit[keep]], axis=1)
    closing = -line[keep]
    area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
    centroid = (area @ (v0 + (e1 + e2) / 3.0)) / area.sum()
    references = _references(pair_points, closing, e1[faces[keep]], centroid, radius)
    return AntipodalPairs(pair_points, normals[pair_faces], pair_faces.astype(np.int64),
                          references, samples)


def antipodal_postures(pairs: AntipodalPairs, approaches: int = 8) -> list[Posture]:
    """Grasp postures on antipodal pairs.

    Parameters
    ----------
    pairs : AntipodalPairs
    approaches : int
        Approach directions per pair (>= 1), at angles ``2 pi k / approaches`` about the
        closing line from the pair's reference direction (:class:`AntipodalPairs`); for
        an even count the second half is exactly the first half reversed, so the two
        postures of each opposite pair share their pads
        (:attr:`softgrasp.postures.Posture.geometry_key`).

    Returns
    -------
    list of Posture
        Pair by pair, approaches innermost: centre at the pair's midpoint (m),
        ``closing`` from the second point to the first (finger 1 on the first point),
        ``surface = "antipodal"``, ``segment_id = -1``, ``approach_axis = closing_axis =
        -1``, ``height = 0``, ``half_width`` half the points' distance (m) and zero
        curvatures.
    """
    if isinstance(approaches, bool) or not isinstance(approaches, int | np.integer) or (
            approaches < 1):
        raise ValueError(f"approaches: must be an integer >= 1, got {approaches!r}")
    approaches = int(approaches)
    closing, reference = pairs.closing, pairs.references
    side = np.cross(closing, reference)
    half = approaches // 2 if approaches % 2 == 0 else approaches
    theta = 2.0 * np.pi * np.arange(half) / approaches
    directions = (np.cos(theta)[None, :, None] * reference[:, None, :]
                  + np.sin(theta)[None, :, None] * side[:, None, :])  # (n, half, 3)
    if half != approaches:
        directions = np.concatenate([directions, -directions], axis=1)
    centers, half_widths = pairs.centers, 0.5 * pairs.widths
    return [Posture(segment_id=-1, surface=ANTIPODAL, position=centers[i].copy(),
                    approach=directions[i, k].copy(), closing=closing[i].copy(),
                    approach_axis=-1, closing_axis=-1, height=0.0,
                    half_width=float(half_widths[i]), curvatures=np.zeros(2))
            for i in range(len(pairs)) for k in range(approaches)]


def _pair_epsilons(pairs: AntipodalPairs, wanted: np.ndarray, mu: float,
                   props: ObjectProperties) -> np.ndarray:
    """(n_pairs,) the point-contact epsilon of the pairs ``wanted`` (bool), NaN elsewhere."""
    out = np.full(len(pairs), np.nan)
    inward = pairs.inward
    for i in np.flatnonzero(wanted):
        out[i] = point_contact_epsilon(pairs.points[i], inward[i], mu, props.center_of_mass,
                                       props.torque_scale).value
    return out


def _message(candidates: list, pairs: AntipodalPairs, max_opening: float) -> str:
    if not len(pairs):
        return (f"no antipodal pair: none of the {pairs.samples} sampled points has an "
                f"opposite point within the gripper's opening ({max_opening * 1e3:.3g} mm) "
                f"and both friction cones; nothing to plan")
    counts = {s: sum(c.status == s for c in candidates) for s in STATUSES}
    message = (f"{len(candidates)} candidates on {len(pairs)} antipodal pairs of "
               f"{pairs.samples} samples: "
               + ", ".join(f"{n} {s}" for s, n in counts.items() if n))
    return message + ("" if counts["ok"] else "; no candidate passed")


def _checked_surface(surface: Surface, settings: PlanSettings) -> trimesh.Trimesh:
    mesh = surface.contact_mesh
    if mesh is None:
        raise ValueError("surface: has no contact mesh; the antipodal baseline casts rays "
                         "at triangles (reconstruct a point cloud's surface first)")
    if settings.contact_model != "mesh":
        raise ValueError(f"settings.contact_model: antipodal postures have no fitted "
                         f"quadric; use 'mesh', got {settings.contact_model!r}")
    return mesh


def plan_antipodal(surface: Surface, gripper: Gripper, settings: PlanSettings,
                   props: ObjectProperties, support: np.ndarray | None, samples: int = 200,
                   approaches: int = 8, seed: int = 0) -> AntipodalPlan:
    """The antipodal baseline's candidates, evaluated and ranked (module docstring).

    Parameters
    ----------
    surface : Surface
        With a contact mesh (m), e.g. :func:`softgrasp.surface.load_surface`'s.
    gripper : Gripper
        ``mu`` and ``max_opening`` select the pairs; the rest as in the planner.
    settings : PlanSettings
        As for the planner; ``contact_model`` must be ``"mesh"``.
    props : ObjectProperties
        Centre of mass and ``torque_scale`` of the ranking metric, and the mass the
        quality stage holds (``surface.mass_properties(...)``).
    support : (4,) ndarray or None
        The support plane ``(nx, ny, nz, d)`` (m) the gripper stays above, e.g.
        ``settings.support_plane(surface.points)``; None for none.
    samples, approaches, seed : int
        See :func:`antipodal_pairs` and :func:`antipodal_postures`.

    Returns
    -------
    AntipodalPlan
        No pair gives no candidates and a message saying so; that is not an error.
    """
    start = time.perf_counter()
    mesh = _checked_surface(surface, settings)
    pairs = antipodal_pairs(mesh, gripper.mu, gripper.max_opening, samples, seed)
    timings = {"pairs": time.perf_counter() - start}
    t0 = time.perf_counter()
    postures = antipodal_postures(pairs, approaches)
    postures = lift_postures(postures, gripper, support, settings.support_clearance)
    timings["postures"] = time.perf_counter() - t0
    ev = Evaluation(surface, [], gripper, settings, props, support)
    evaluated = evaluate(ev, postures)
    timings.update(ev.timings)
    t0 = time.perf_counter()
    ok = np.array([c.status == "ok" for c in evaluated], dtype=bool)
    wanted = np.asarray(ok.reshape(len(pairs), -1).any(axis=1) if len(pairs) else ok)
    per_pair = _pair_epsilons(pairs, wanted, gripper.mu, props)
    point_epsilon = np.where(ok, np.repeat(per_pair, int(approaches)), np.nan)
    timings["point_epsilon"] = time.perf_counter() - t0
    candidates, ranked = rank(evaluated, key=lambda c: (-_compared(point_epsilon[c.index]),
                                                        c.index))
    timings["total"] = time.perf_counter() - start
    return AntipodalPlan(candidates, ranked, pairs, point_epsilon, timings,
                         _message(candidates, pairs, gripper.max_opening))

