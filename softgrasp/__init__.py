"""softgrasp: grasp planning for parallel grippers with soft, flat finger pads.

The package reads like the pipeline; each stage is a module with plain data in and out:

- :mod:`softgrasp.mesh` -- loading and validating meshes, with units
- :mod:`softgrasp.objects` -- the built-in test objects (duck, bottles)
- :mod:`softgrasp.moments` -- exact surface moments of the quadric monomials
- :mod:`softgrasp.quadric` -- Taubin fitting and the canonical form of a quadric
- :mod:`softgrasp.segmentation` -- hierarchical decomposition into quadric regions
- :mod:`softgrasp.contact` -- Winkler soft contacts and the eccentricity e_n
- :mod:`softgrasp.quality` -- grasp quality as conic programs (Clarabel)

Internally every length is in metres, forces in N and torques in N·m; public outputs
report lengths in the input's units.
"""

__version__ = "0.1.0"

_LAZY = {
    "load_mesh": "softgrasp.mesh",
    "LoadedMesh": "softgrasp.mesh",
    "MeshError": "softgrasp.mesh",
    "decompose": "softgrasp.segmentation",
    "DecompositionParams": "softgrasp.segmentation",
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
    "load_cloud": "softgrasp.pointcloud",
    "load_surface": "softgrasp.pointcloud",
    "LoadedCloud": "softgrasp.pointcloud",
    "CloudOptions": "softgrasp.pointcloud",
    "render_view": "softgrasp.views",
    "simulate_plan": "softgrasp.simulate",
    "run_sweep": "softgrasp.sweep",
}

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name):
    # Lazy: `import softgrasp` stays cheap (numba and trimesh load on first use).
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'softgrasp' has no attribute {name!r}")
