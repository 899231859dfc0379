"""One grid point: load the object, decompose, plan, and flatten the candidates into rows.

:func:`run_point` is what every executor runs (in this process, a worker process or a Dask
worker). It never raises for a problem of the point itself: a mesh that cannot be loaded,
a decomposition or planner error, come back as ``outcome = "failed"`` with the error, so
one broken object never stops a sweep.

Row columns (``results.csv``): the candidate as in the plan JSON (the plan model of
:mod:`softgrasp.planner.results`, written by :mod:`softgrasp.records`), flattened. The
quality values are lifted to the top level under their JSON names (``epsilon``,
``epsilon_ciocarlie``, ``epsilon_point``, ``epsilon_fc``, ``min_grip_force``, ...); every
other nested field is its JSON path joined by dots and list items by their index
(``position.0``,
``contacts.1.en``, ``contacts.0.quadric.model``, ``epsilon_bounds.1``, the pose's
``pose.0.3`` (row 0, column 3: x of the grasp centre) and ``quaternion.3`` (w)); a list of
names (``collision_parts``) is one space-separated string. Lengths are in the config's
units.
"""

from __future__ import annotations

import dataclasses
import time
import traceback
from collections import OrderedDict
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from ..objects import builtin_object
from ..plan_json import with_pose
from ..planner import Candidate, PlanResult, plan
from ..records import flatten
from ..segmentation import Segmentation, decompose
from ..shapes import GRASPABLE_TYPES
from ..surface import MeshSurface, Surface, load_mesh, load_surface
from ..units import unit_scale
from .config import PointTask, stage_inputs

__all__ = ["candidate_row", "load_object", "object_seed", "run_point", "stage_inputs"]

_CACHE_SIZE = 4
_segmentations: OrderedDict = OrderedDict()


def load_object(task: PointTask) -> Surface:
    """The point's object as a surface reporting in ``task.units``.

    Files go through :func:`softgrasp.surface.load_surface` (a mesh file gives a mesh
    surface, a cloud file a cloud surface). Built-in objects are generated in their own
    units (mm) and then report in the config's units (the geometry itself is in metres
    either way).
    """
    spec = task.object
    if spec.kind == "builtin":
        built = builtin_object(spec.name, task.values.get("object.faces"))
        loaded = load_mesh(built, built.metadata.get("units", "mm"))
        return dataclasses.replace(loaded, units=task.units, source=spec.name)
    surface: Any = load_surface(spec.path, task.units)  # a dataclass, whichever kind
    return dataclasses.replace(surface, source=spec.name)


def _with_noise(surface: Surface, noise_m: float, task: PointTask) -> Surface:
    """Every vertex displaced by N(0, noise²) per axis, seeded by the sweep seed and object."""
    if not noise_m:
        return surface
    if not isinstance(surface, MeshSurface):
        raise ValueError(f"object.noise: applies to meshes; {task.object.name!r} is a point "
                         "cloud (add the noise to the cloud's file instead)")
    import trimesh

    rng = np.random.default_rng(_object_entropy(task))
    mesh = surface.mesh
    vertices = mesh.vertices + rng.normal(0.0, noise_m, size=mesh.vertices.shape)
    noisy = trimesh.Trimesh(vertices, mesh.faces, process=False, validate=False)
    noisy.metadata.update(mesh.metadata)
    return dataclasses.replace(surface, mesh=noisy)


def _segmentation(task: PointTask, decomposition, objects) -> Segmentation:
    """The decomposition of the point's object, shared by points that differ only in
    gripper, contact or planner parameters (the stages are deterministic)."""
    key = (task.object, task.units, task.seed, objects, decomposition)
    if key in _segmentations:
        _segmentations.move_to_end(key)
        return _segmentations[key]
    surface = _with_noise(load_object(task), objects.noise, task)
    segmentation = decompose(surface, settings=decomposition)
    _segmentations[key] = segmentation
    while len(_segmentations) > _CACHE_SIZE:
        _segmentations.popitem(last=False)
    return segmentation


def run_point(task: PointTask) -> dict:
    """Plan one grid point.

    Returns
    -------
    dict
        ``point_id``, ``outcome`` (``"done"`` or ``"failed"``), ``seconds``; when done
        ``columns`` and ``rows`` (one row per candidate, see the module docstring),
        ``message``, ``counts`` (candidates per status) and ``summary`` (threshold used,
        number of regions, fit errors, best epsilon); when failed ``error`` (type and
        message) and ``traceback`` (its last lines).
    """
    start = time.perf_counter()
    # One BLAS thread in every executor: threaded reductions can round differently with
    # the thread count, and the table must be the same bit for bit wherever it ran.
    with threadpool_limits(limits=1):
        try:
            return _run_point(task, start)
        except Exception as exc:  # a point's failure is data, never the end of the sweep
            lines = traceback.format_exception(type(exc), exc, exc.__traceback__)
            return {
                "point_id": task.point_id,
                "outcome": "failed",
                "seconds": time.perf_counter() - start,
                "values": dict(task.values),
                "error_type": type(exc).__name__,
                "error": f"{type(exc).__name__}: {exc}",
                "traceback": "".join(lines[-3:]).strip(),
            }


def _run_point(task: PointTask, start: float) -> dict:
    scale = unit_scale(task.units)
    gripper, settings, decomposition, objects = stage_inputs(task.values, scale)
    segmentation = _segmentation(task, decomposition, objects)
    result = plan(segmentation, gripper=gripper, settings=settings)
    k = 1.0 / scale
    used = dict(task.values)
    used["decomposition.threshold"] = float(f"{segmentation.threshold * k * k:.12g}")
    if task.lift is not None:
        rows = _lift_rows(task, result, scale)
    else:
        chosen = [c for c in result.candidates if task.candidates == "all" or c.status == "ok"]
        rows = [candidate_row(c, scale) for c in chosen]
    columns = list(dict.fromkeys(c for row in rows for c in row))
    return {
        "point_id": task.point_id,
        "outcome": "done",
        "seconds": time.perf_counter() - start,
        "values": used,
        "columns": columns,
        "rows": [[row.get(c) for c in columns] for row in rows],
        "message": result.message,
        "counts": result.counts(),
        "summary": _summary(segmentation, result, k),
    }


def _object_entropy(task: PointTask) -> np.random.SeedSequence:
    """The sweep's seed and the object's digest: random choices differ per object and
    repeat per run."""
    return np.random.SeedSequence([task.seed, int(task.object.digest.encode().hex()[:15], 16)])


def object_seed(task: PointTask) -> int:
    """An integer seed of :func:`_object_entropy` (the lift study's random planner and
    antipodal sampling)."""
    return int(_object_entropy(task).generate_state(1)[0])


def _lift_rows(task: PointTask, result: PlanResult, scale: float) -> list:
    """The lift-and-shake study's rows (:func:`softgrasp.simulate.lift_study.study_rows`)."""
    from ..simulate.lift_study import lift_study, study_rows

    study = lift_study(task.lift, "[lift]")
    return study_rows(result, study, object_seed(task), scale, candidate_row)


def _summary(segmentation: Segmentation, result: PlanResult, k: float) -> dict:
    segments = segmentation.segments
    areas = np.array([s.area for s in segments])
    errors = np.array([s.fit_error for s in segments])
    graspable = [s for s in segments if s.type in GRASPABLE_TYPES]
    best = result.ranked[0].quality if result.ranked else None
    return {
        "regions": len(segments),
        "graspable_regions": len(graspable),
        "fit_error_mean": float(np.sum(areas * errors) / np.sum(areas)) * k * k,
        "fit_error_max": float(np.max(errors)) * k * k,
        "faces": int(len(segmentation.labels)),
        "best_epsilon": None if best is None else float(best.epsilon.value),
        "best_index": result.ranked[0].index if result.ranked else None,
    }


def candidate_row(candidate: Candidate, metres_per_unit: float = 1.0) -> dict:
    """One candidate as a flat row (see the module docstring), lengths in units of
    ``metres_per_unit`` metres: the plan JSON's candidate with its quality values lifted
    to the top level, every column present whatever the status."""
    data = with_pose(candidate, metres_per_unit, expand_none=True)
    quality = data.pop("quality")
    row = flatten(data)
    row.update(flatten(quality))
    return row
