"""What every stage needs of a surface, whatever it was made from: the :class:`Surface` protocol.

A surface is the object as the pipeline sees it, in metres: its elements (a mesh's faces
or a point cloud's area-weighted points) with their exact moments and adjacency for the
clustering (:class:`SurfaceGraph`), the points that span it, a collider for the gripper's
bodies, the triangles a pad presses into (if any), its mass properties and what the JSON
says of it. :class:`~softgrasp.surface.mesh.MeshSurface` and
:class:`~softgrasp.surface.cloud.CloudSurface` implement it; nothing downstream asks which
of the two it has.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..units import quantity

__all__ = ["Collider", "ObjectProperties", "Surface", "SurfaceError", "SurfaceGraph",
           "normalising_frame", "object_radius"]


class SurfaceError(ValueError):
    """An input that cannot be used as a surface, with the source and the reason."""


@dataclass(frozen=True)
class SurfaceGraph:
    """What the clustering needs of a surface: elements with exact moments, and adjacency.

    Everything is in a normalised frame ``x_norm = (x − origin) / scale`` (metres for
    origin and scale).

    Attributes
    ----------
    area : (n,) array
        Element areas (normalised units²).
    centroid : (n, 3) array
    moments : callable
        ``moments(elements)`` -> ``(M, V)``, (k, 10, 10) arrays: the given elements'
        moments, each about its own centroid (see :mod:`softgrasp.moments`). Computed
        when asked, a block at a time, so that no (n, 10, 10) array is ever held; an
        element's values must not depend on which others are asked with it (the
        clustering asks again for the regions it reports), must be exactly symmetric,
        and V exactly zero where ∇p∇pᵀ is.
    perimeter : (n,) array
        Element boundary lengths, for the compactness tie-break.
    edge_a, edge_b : (E,) int arrays
        Adjacent element pairs.
    edge_length : (E,) array
        Length of the boundary each pair shares (normalised units).
    origin : (3,) array
    scale : float
    """

    area: np.ndarray
    centroid: np.ndarray
    moments: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    perimeter: np.ndarray
    edge_a: np.ndarray
    edge_b: np.ndarray
    edge_length: np.ndarray
    origin: np.ndarray
    scale: float

    def __len__(self) -> int:
        return len(self.area)


def object_radius(points: np.ndarray) -> tuple[np.ndarray, float]:
    """The points' mean and their largest distance from it: a centre and a size that move
    with the object (no axis-aligned box, so nothing depends on how it is turned)."""
    points = np.asarray(points, dtype=float)
    centre = points.mean(axis=0)
    return centre, float(np.sqrt(np.max(np.sum((points - centre) ** 2, axis=1))))


def normalising_frame(points: np.ndarray) -> tuple[np.ndarray, float]:
    """The frame every kernel works in: origin and scale of :func:`object_radius`."""
    origin, scale = object_radius(points)
    if not scale > 0:
        raise ValueError(f"mesh: all vertices coincide (size {scale!r})")
    return origin, scale


@dataclass(frozen=True)
class ObjectProperties:
    """Mass properties used by the quality metrics (SI units).

    Attributes
    ----------
    center_of_mass : (3,) ndarray
        m.
    center_source : str
        Where the centre came from (see below).
    volume : float
        m³ of the solid the centre came from.
    mass : float
        kg.
    density : float
        kg/m³.
    torque_scale : float
        Largest distance from the centre of mass to a vertex of the object's bodies, m.
    mass_source : str
        Where the mass came from: ``"given"``, or density times the volume of the
        ``center_source`` solid (``"volume"``, ``"union"``, ``"filled"``,
        ``"convex_hull"``, ``"sum_of_bodies"``), or ``"none"`` (a flat sheet: mass 0).
    bodies : int
        Connected bodies of the mesh (1 for a cloud).
    bodies_used : int
        Bodies that make the object's mass (the rest are stray, see ``notes``).
    notes : tuple of str
        What was assumed or repaired to get these numbers (stray bodies, open bodies
        filled or replaced by their hulls); empty for one closed body.

    ``center_source`` is ``"volume"`` (one closed body), ``"union"`` (the union of
    several), ``"filled"`` (open bodies with their holes filled), ``"convex_hull"`` (open
    bodies replaced by their convex hulls, or a point cloud's hull), ``"surface"`` (the
    area centroid of a sheet with no volume), ``"sum_of_bodies"`` (the union failed) or
    ``"given"``.
    """

    center_of_mass: np.ndarray = quantity("length")
    center_source: str = quantity("1")
    volume: float = quantity("volume")
    mass: float = quantity("kg")
    density: float = quantity("kg/m^3")
    torque_scale: float = quantity("length")
    mass_source: str = quantity("1", default="volume")
    bodies: int = quantity("1", default=1)
    bodies_used: int = quantity("1", default=1)
    notes: tuple = quantity("1", default=())


@runtime_checkable
class Collider(Protocol):
    """A surface's elements prepared for box queries."""

    element_name: str

    @property
    def n_elements(self) -> int: ...

    def elements_in_box(self, extents: ArrayLike, transform: ArrayLike,
                        limit: int = ...) -> np.ndarray: ...

    def corners(self, indices: np.ndarray) -> np.ndarray: ...


@runtime_checkable
class Surface(Protocol):
    """The object as the pipeline sees it (metres); see the module docstring.

    Attributes
    ----------
    element_name : str
        How messages and tables name the elements (``"faces"``, ``"points"``).
    """

    element_name: str

    @property
    def units(self) -> str:
        """The input's units; outputs report lengths in these."""
        ...

    @property
    def source(self) -> str:
        """File path, built-in name or ``"<points>"``."""
        ...

    @property
    def scale(self) -> float:
        """Metres per input unit."""
        ...

    @property
    def element_count(self) -> int: ...

    @property
    def points(self) -> np.ndarray:
        """(n, 3) points that span the surface (a mesh's vertices), m."""
        ...

    @property
    def noise(self) -> float:
        """Measurement noise about the surface (an RMS distance), m; 0 for meshes."""
        ...

    @property
    def threshold_floor(self) -> float:
        """Smallest sensible decomposition threshold, m² (0 when noise-free)."""
        ...

    @property
    def contact_mesh(self) -> Any:
        """The triangles (trimesh.Trimesh, m) a pad presses into, or None when the pads
        press into the fitted quadrics (a cloud without a reconstructed mesh)."""
        ...

    def graph(self) -> SurfaceGraph: ...

    def element_points(self, elements: np.ndarray) -> np.ndarray:
        """(m, 3) points of a set of elements (a region's vertices or points), m."""
        ...

    def element_corners(self) -> np.ndarray:
        """(n, k, 3) corners of every element: triangles (k = 3) or points (k = 1), m."""
        ...

    def element_normals(self) -> np.ndarray:
        """(n, 3) outward unit normals of every element."""
        ...

    def collider(self) -> Collider:
        """The elements the gripper must miss."""
        ...

    @property
    def may_be_unseen(self) -> bool:
        """Whether some of the surface may never have been observed (a view's point
        cloud), so that :meth:`seen_fraction` can be below 1; False for a mesh."""
        ...

    def seen_fraction(self, points: np.ndarray, weights: np.ndarray) -> float | None:
        """Share of ``weights`` at ``points`` near observed surface; None if all is seen."""
        ...

    def mass_properties(self, density: float, bodies: str = "main", mass: float | None = None,
                        center_of_mass: np.ndarray | None = None) -> ObjectProperties:
        """Mass, centre and torque scale at uniform ``density`` (kg/m³); ``mass`` (kg)
        and ``center_of_mass`` (m) replace the estimates when given; ``bodies`` as in
        :func:`softgrasp.surface.bodies.mesh_mass_properties`."""
        ...

    def summary(self) -> dict:
        """Plain data about the surface for the JSON's ``mesh`` entry (input units)."""
        ...

    def describe(self) -> str:
        """One console line: what was read and what loading did to it."""
        ...

    def region_fields(self, elements: np.ndarray, segment: Any) -> dict:
        """A region's element count (and coverage) under the JSON names of its kind."""
        ...

    def write_colored(self, path: str, colors: np.ndarray) -> None:
        """Write the surface in input units with RGB(A) colours (0..1) per element."""
        ...
