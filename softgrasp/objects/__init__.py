"""Built-in test objects: the five models of the paper's Section VII (Fig. 9), made by code.

The paper plans grasps on a duck, a seasoning bottle, a sake bottle, a snack bottle and a
PET bottle, but publishes no meshes, so this module generates look-alikes with realistic
dimensions. Every generated mesh is a closed, watertight, consistently wound shell with
outward normals, **authored in millimetres** (``mesh.metadata["units"] == "mm"``; the
mesh loader converts to the SI metres used inside softgrasp). The same arguments give the
same mesh, bit for bit.

The objects are built from exact quadric pieces, so a quadric decomposition has a known
answer:

* ``duck``: a body ellipsoid, a smaller head ellipsoid above the front of the body and a
  flattened beak ellipsoid, joined by an exact boolean union (manifold3d, in double
  precision). Away from the two seams every vertex lies on its ellipsoid to rounding error
  (about 1e-15 relative); the seams are crisp creases, as on a moulded toy.
* ``seasoning_bottle``, ``sake_bottle``, ``snack_bottle``, ``pet_bottle``: surfaces of
  revolution about +z (base at z = 0, centred on the z axis) whose generating profile is a
  chain of pieces that are each exactly one quadric of revolution: flat discs and annuli
  (planes), vertical lines (circular cylinders), elliptic arcs centred on the axis
  (spheroids) and, for the sake flask's flared neck, a hyperbolic arc (a hyperboloid of one
  sheet). Each object's docstring says which joins are tangent and which are crisp.

``pybullet_duck`` loads the ``duck.obj`` that ships with ``pybullet_data`` (at run time;
it is never copied into this repository) as a realistic scanned-style mesh.

Resolution: each generator takes ``faces``, an approximate triangle count (default 8000).
Triangles are near-isotropic and spread uniformly over the surface, so the count comes in
steps (a geodesic ellipsoid has ``20 n**2`` faces, a revolved profile ``2 x sections x
rings``); from 2000 faces up the result is within 8 % of the target (measured over
2000-100000), and coarser below. The same arguments give a bit-identical mesh.

Every generated mesh carries ground truth in ``mesh.metadata`` (plain Python lists and
floats, JSON-serialisable):

``units``
    ``"mm"``.
``name``
    The object's registry name.
``primitives``
    One dict per quadric piece: ``name``, ``type`` (``"ellipsoid"``,
    ``"elliptic_cylinder"``, ``"plane"`` or ``"hyperboloid_of_one_sheet"``), ``center``
    [3], ``axes`` [3][3] (rows are unit vectors, right-handed, sorted by semi-axis length,
    shortest first, except that a cylinder's generatrix and a hyperboloid's axis of
    revolution come last), ``semi_axes`` [3] (``None`` on a cylinder's generatrix; for the
    hyperboloid the third entry is its imaginary semi-axis ``c`` in
    ``(x'^2 + y'^2) / a^2 - z'^2 / c^2 = 1``), and ``coefficients`` [10]: the quadric
    ``a0..a9`` multiplying ``[x², y², z², xy, yz, zx, x, y, z, 1]`` (the convention of the
    paper's Eq. (1), cross terms without a factor 1/2), in millimetres, scaled so that the
    value is positive outside the object and, for curved pieces, equals ``-1`` at the
    centre (for planes the value is the signed distance in mm). Pieces of revolution also
    give ``z_range`` [2]; planes give ``normal`` [3] (outward) and ``radial_range`` [2].
``face_primitive``
    One int per face: the index into ``primitives`` of the piece that face lies on.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import trimesh

from ._quadrics import (  # noqa: F401  (the ground truth's helpers, for tests)
    DEFAULT_FACES,
    MAX_FACES,
    MIN_FACES,
    _ellipsoid_record,
    _quadric_values,
)
from .bottles import pet_bottle, sake_bottle, seasoning_bottle, snack_bottle
from .ducks import (
    PYBULLET_DUCK_SCALE_MM,
    PybulletNotInstalledError,
    _pybullet_data_available,
    duck,
    pybullet_duck,
)
from .household import household_names, household_object

__all__ = ["BUILTIN_OBJECTS", "DEFAULT_FACES", "PYBULLET_DUCK_SCALE_MM",
           "PybulletNotInstalledError", "builtin_names", "builtin_object", "duck",
           "pet_bottle", "pybullet_duck", "sake_bottle", "seasoning_bottle", "snack_bottle"]

_GENERATORS: dict[str, Callable[..., trimesh.Trimesh]] = {
    "duck": duck,
    "seasoning_bottle": seasoning_bottle,
    "sake_bottle": sake_bottle,
    "snack_bottle": snack_bottle,
    "pet_bottle": pet_bottle,
}

#: Registry of built-in objects, name -> function returning a ``trimesh.Trimesh`` in mm:
#: the paper's look-alikes, pybullet's duck, then the household set
#: (:mod:`softgrasp.objects.household`). The pybullet ones are present only when
#: ``pybullet_data`` is importable.
BUILTIN_OBJECTS: dict[str, Callable[..., trimesh.Trimesh]] = dict(_GENERATORS)
if _pybullet_data_available():
    BUILTIN_OBJECTS["pybullet_duck"] = pybullet_duck
for _name in household_names():
    BUILTIN_OBJECTS[_name] = partial(household_object, _name)
FIXED_MESHES = ("pybullet_duck", *household_names())
"""Built-in objects with a fixed resolution (``faces`` must be None)."""


def builtin_names() -> tuple[str, ...]:
    """Names accepted by :func:`builtin_object`, generated objects first."""
    return tuple(BUILTIN_OBJECTS)


def builtin_object(name: str, faces: int | None = None) -> trimesh.Trimesh:
    """A built-in object by name, in millimetres (``mesh.metadata["units"] == "mm"``).

    Parameters
    ----------
    name : str
        One of :func:`builtin_names`.
    faces : int or None
        Approximate face count for the generated paper objects (default 8000). The fixed
        meshes (:data:`FIXED_MESHES`: pybullet's duck, the household set) accept only None.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the valid ones) or a bad ``faces``.
    """
    if name not in BUILTIN_OBJECTS:
        raise ValueError(
            f"unknown built-in object {name!r}; valid names: {', '.join(builtin_names())}"
        )
    if name in FIXED_MESHES:
        if faces is not None:
            raise ValueError(
                f"faces must be None for {name!r} (fixed resolution), got {faces!r}"
            )
        return BUILTIN_OBJECTS[name]()
    if faces is None:
        return BUILTIN_OBJECTS[name]()
    return BUILTIN_OBJECTS[name](faces=faces)
