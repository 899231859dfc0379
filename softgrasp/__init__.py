"""softgrasp: grasp planning for parallel grippers with soft, flat finger pads.

The package reads like the pipeline; each stage is a module with plain data in and out,
and none imports a later one:

- :mod:`softgrasp.surface` -- every input (mesh, point cloud, built-in object) as one
  surface, loaded once, with units
- :mod:`softgrasp.moments`, :mod:`softgrasp.quadric` -- exact surface moments, Taubin fit
- :mod:`softgrasp.segmentation` -- hierarchical decomposition into quadric regions
- :mod:`softgrasp.contact` -- Winkler soft contacts and the eccentricity e_n
- :mod:`softgrasp.postures` -- the paper's 24 postures per region
- :mod:`softgrasp.quality` -- grasp quality as conic programs (Clarabel)
- :mod:`softgrasp.planner` -- filter, place pads, collide, score, rank

Every length in the Python API is in metres (areas in m², forces in N, torques in N·m);
the input's units matter only where a file or a command line is read or written.
"""

__version__ = "0.1.0"

_LAZY = {
    "load_surface": "softgrasp.surface",
    "load_mesh": "softgrasp.surface",
    "load_cloud": "softgrasp.surface",
    "Surface": "softgrasp.surface",
    "MeshSurface": "softgrasp.surface",
    "CloudSurface": "softgrasp.surface",
    "CloudSettings": "softgrasp.surface",
    "SurfaceError": "softgrasp.surface",
    "MeshError": "softgrasp.surface",
    "decompose": "softgrasp.segmentation",
    "DecompositionSettings": "softgrasp.segmentation",
    "Segmentation": "softgrasp.segmentation",
    "Segment": "softgrasp.segmentation",
    "builtin_object": "softgrasp.objects",
    "builtin_names": "softgrasp.objects",
    "plan": "softgrasp.planner",
    "PlanResult": "softgrasp.planner",
    "PlanSettings": "softgrasp.planner",
    "Candidate": "softgrasp.planner",
    "Gripper": "softgrasp.gripper",
    "load_gripper": "softgrasp.gripper",
    "plan_to_dict": "softgrasp.plan_json",
    "read_plan": "softgrasp.plan_json",
    "render_view": "softgrasp.surface.views",
    "simulate_plan": "softgrasp.simulate",
    "run_sweep": "softgrasp.sweep",
}
# Former names, kept so that existing scripts run.
_ALIASES = {
    "LoadedMesh": ("softgrasp.surface", "MeshSurface"),
    "LoadedCloud": ("softgrasp.surface", "CloudSurface"),
    "CloudOptions": ("softgrasp.surface", "CloudSettings"),
    "DecompositionParams": ("softgrasp.segmentation", "DecompositionSettings"),
}

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name):
    # Lazy: `import softgrasp` stays cheap (numba and trimesh load on first use).
    import importlib

    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    if name in _ALIASES:
        module, target = _ALIASES[name]
        return getattr(importlib.import_module(module), target)
    raise AttributeError(f"module 'softgrasp' has no attribute {name!r}")
