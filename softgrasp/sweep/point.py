"""One grid point: load the object, decompose, plan, and flatten the candidates into rows.

:func:`run_point` is what every executor runs (in this process, a worker process or a Dask
worker). It never raises for a problem of the point itself: a mesh that cannot be loaded,
a decomposition or planner error, come back as ``outcome = "failed"`` with the error, so
one broken object never stops a sweep.

Row columns (``results.csv``): the candidate as in the plan JSON
(:func:`softgrasp.plan_report.candidate_to_dict`), flattened. The quality values are lifted
to the top level under their JSON names (``epsilon``, ``epsilon_ciocarlie``,
``epsilon_point``, ``epsilon_fc``, ``min_grip_force``, ...); every other nested field is
its JSON path joined by dots and list items by their index (``position.0``,
``contacts.1.en``, ``contacts.0.quadric.model``, ``epsilon_bounds.1``); a list of names
(``collision_parts``) is one space-separated string. Lengths are in the config's units.
"""

from __future__ import annotations

import dataclasses
import time
import traceback
from collections import OrderedDict

import numpy as np
from threadpoolctl import threadpool_limits

from .config import PARAMETERS, PLANNER_FIELDS, PointTask

__all__ = ["candidate_row", "load_object", "run_point", "stage_inputs"]

# Fixed-length vectors of the plan JSON, so a null one still gives its columns.
_VECTOR_LENGTHS = {"position": 3, "approach": 3, "closing": 3, "curvatures": 2, "point": 3,
                   "normal": 3, "semi_axes": 2, "half_sides": 2, "epsilon_bounds": 2,
                   "epsilon_ciocarlie_bounds": 2}
_QUADRIC_KEYS = ("model", "area", "semi_axes", "half_sides", "en", "en_ciocarlie")
_CACHE_SIZE = 4
_segmentations: OrderedDict = OrderedDict()


def stage_inputs(values: dict, metres_per_unit: float):
    """The stage inputs of one point from its parameter values (config units).

    Returns
    -------
    gripper : softgrasp.gripper.Gripper
    settings : softgrasp.planner.PlanSettings
    decomposition : softgrasp.segmentation.DecompositionParams
        ``threshold`` stays in config units² (``decompose`` converts it).
    noise : float
        Vertex noise, m.
    faces : int or None

    Raises
    ------
    ValueError
        A combination a stage rejects (the message names the field).
    """
    from ..gripper import DEFAULT_GRIPPER
    from ..planner import PlanSettings
    from ..segmentation import DecompositionParams

    def si(name):
        value = values[name]
        if value is None:
            return None
        if PARAMETERS[name].kind == "vector":
            return np.asarray(value, dtype=float)
        if PARAMETERS[name].kind == "int":
            return value
        return value * PARAMETERS[name].scale(metres_per_unit)

    gripper = DEFAULT_GRIPPER.replace(**{
        p.field: si(n) for n, p in PARAMETERS.items() if p.namespace == "gripper"})
    settings = PlanSettings(**{f: si(n) for f, n in PLANNER_FIELDS.items()})
    decomposition = DecompositionParams(**{
        p.field: values[n] for n, p in PARAMETERS.items() if p.namespace == "decomposition"})
    return gripper, settings, decomposition, si("object.noise"), values["object.faces"]


def load_object(task: PointTask):
    """The point's object as a :class:`softgrasp.mesh.LoadedMesh` reporting in ``task.units``.

    Files go through :func:`softgrasp.pointcloud.load_surface`, the loader
    :func:`softgrasp.segmentation.decompose` (and so :func:`softgrasp.plan`) uses: a mesh
    file gives a LoadedMesh, a cloud file a LoadedCloud. Built-in objects are generated in
    their own units (mm) and then report in the config's units (the geometry itself is in
    metres either way).
    """
    from ..mesh import load_mesh
    from ..objects import builtin_object
    from ..pointcloud import load_surface

    spec = task.object
    if spec.kind == "builtin":
        faces = task.values.get("object.faces")
        built = builtin_object(spec.name, faces)
        loaded = load_mesh(built, built.metadata.get("units", "mm"))
        loaded = dataclasses.replace(loaded, units=task.units, source=spec.name)
    else:
        loaded = load_surface(spec.path, task.units)
        loaded = dataclasses.replace(loaded, source=spec.name)
    return loaded


def _with_noise(loaded, noise_m: float, task: PointTask):
    """Every vertex displaced by N(0, noise²) per axis, seeded by the sweep seed and object."""
    if not noise_m:
        return loaded
    if getattr(loaded, "element", "face") != "face":
        raise ValueError(f"object.noise: applies to meshes; {task.object.name!r} is a point "
                         "cloud (add the noise to the cloud's file instead)")
    import trimesh

    entropy = [task.seed, int(task.object.digest.encode().hex()[:15], 16)]
    rng = np.random.default_rng(np.random.SeedSequence(entropy))
    mesh = loaded.mesh
    vertices = mesh.vertices + rng.normal(0.0, noise_m, size=mesh.vertices.shape)
    noisy = trimesh.Trimesh(vertices, mesh.faces, process=False, validate=False)
    noisy.metadata.update(mesh.metadata)
    return dataclasses.replace(loaded, mesh=noisy)


def _segmentation(task: PointTask, decomposition, noise_m: float, faces):
    """The decomposition of the point's object, shared by points that differ only in
    gripper, contact or planner parameters (the stages are deterministic)."""
    from ..segmentation import decompose

    key = (task.object, task.units, task.seed, noise_m, faces, decomposition)
    if key in _segmentations:
        _segmentations.move_to_end(key)
        return _segmentations[key]
    loaded = _with_noise(load_object(task), noise_m, task)
    segmentation = decompose(loaded, params=decomposition)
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
    from ..plan_report import candidate_to_dict
    from ..planner import plan

    start = time.perf_counter()
    # One BLAS thread in every executor: threaded reductions can round differently with
    # the thread count, and the table must be the same bit for bit wherever it ran.
    with threadpool_limits(limits=1):
        return _run_point(task, start, plan, candidate_to_dict)


def _run_point(task, start, plan, candidate_to_dict) -> dict:
    try:
        scale = _metres_per_unit(task.units)
        gripper, settings, decomposition, noise, faces = stage_inputs(task.values, scale)
        segmentation = _segmentation(task, decomposition, noise, faces)
        result = plan(segmentation, gripper=gripper, settings=settings)
        k = 1.0 / scale
        used = dict(task.values)
        used["decomposition.threshold"] = float(f"{segmentation.threshold * k * k:.12g}")
        chosen = [c for c in result.candidates
                  if task.candidates == "all" or c.status == "ok"]
        rows = [candidate_row(candidate_to_dict(c, result)) for c in chosen]
        columns = list(rows[0]) if rows else []
        return {
            "point_id": task.point_id,
            "outcome": "done",
            "seconds": time.perf_counter() - start,
            "values": used,
            "columns": columns,
            "rows": [[row[c] for c in columns] for row in rows],
            "message": result.message,
            "counts": result.counts(),
            "summary": _summary(segmentation, result, k),
        }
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


def _metres_per_unit(units: str) -> float:
    from ..mesh import unit_scale

    return unit_scale(units)


def _summary(segmentation, result, k: float) -> dict:
    from ..postures import GRASPABLE_TYPES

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
        "faces": int(len(segmentation.face_labels)),
        "best_epsilon": None if best is None else best.epsilon,
        "best_index": result.ranked[0].index if result.ranked else None,
    }


def candidate_row(candidate: dict) -> dict:
    """One plan-JSON candidate as a flat row (see the module docstring)."""
    row = {}
    quality = candidate.get("quality") or {}
    for key, value in candidate.items():
        if key == "quality":
            continue
        if key == "contacts":
            for i, contact in enumerate(value):
                _flatten(contact, f"contacts.{i}", row)
        else:
            _flatten(value, key, row)
    for key, value in quality.items():
        _flatten(value, key, row)
    return row


def _flatten(value, key: str, row: dict) -> None:
    name = key.rsplit(".", 1)[-1]
    if value is None and name in _VECTOR_LENGTHS:
        value = [None] * _VECTOR_LENGTHS[name]
    if value is None and name == "quadric":
        value = dict.fromkeys(_QUADRIC_KEYS)
    if isinstance(value, dict):
        for sub, item in value.items():
            _flatten(item, f"{key}.{sub}", row)
    elif isinstance(value, list) and all(isinstance(v, str) for v in value):
        row[key] = " ".join(value)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            _flatten(item, f"{key}.{i}", row)
    else:
        row[key] = value
