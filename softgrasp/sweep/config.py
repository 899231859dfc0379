"""Sweep configuration: the TOML file, its parameters by dotted name, and the grid points.

A sweep config names the objects, the units, fixed parameters and a grid (or an explicit
list) of parameter values::

    objects = ["duck", "meshes/part.stl", "scans/*.ply"]   # built-in names, paths, globs
    units = "mm"        # of the object files and of every length parameter (default "m")
    seed = 0            # for every random choice (object.noise); default 0
    gripper = "my_gripper.toml"   # optional base gripper: a file (lengths in its own or
                                  # these units) or a preset name ("robotiq_2f85")
    candidates = "all"  # "all" (default) or "ok": which candidates become rows

    [fixed]
    "gripper.press_depth" = 2.0

    [grid]                        # the Cartesian product of every list
    "gripper.mu" = [0.3, 0.5, 0.8]
    "decomposition.threshold" = [0.01, 0.05]

    [[points]]                    # optional explicit points, crossed with the grid
    "gripper.pad_width" = 22
    "gripper.pad_height" = 38

    [lift]                        # optional: execute the grasps (lift-and-shake, MuJoCo)
    grip_multiple = 2.0           # SI units; keys of softgrasp.simulate.lift_study.LiftStudy
    top = 5                       # and softgrasp.simulate.lift.LiftSettings

With a ``[lift]`` table every point also runs the lift-and-shake study of
:mod:`softgrasp.simulate.lift_study` (the optional extra ``sim``): its rows are the ``ok``
candidates of every compared planner with their ranks and trials, in place of the plan's
candidates.

Relative paths and globs are resolved against the config file's folder first, then the
current folder; ``pkg:NAME/rest`` resolves ``rest`` inside the installed package ``NAME``
(``"pkg:pybullet_data/random_urdfs/*/*.obj"``). Parameter names are listed in
:data:`PARAMETERS` (``softgrasp sweep --list-parameters`` prints them); lengths are in
``units``, areas in ``units``², everything else in SI. Any mistake (an unknown key, a
value of the wrong type or range, an empty grid, a missing object file, a glob that
matches nothing) raises :class:`ConfigError` naming the key and value before any work.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import tomllib
from dataclasses import dataclass, field

from ..gripper import DEFAULT_GRIPPER, GripperError, gripper_presets, load_gripper
from ..objects import FIXED_MESHES
from ..planner import PlanSettings
from ..segmentation import DecompositionSettings
from ..units import unit_scale
from .objects import CLOUD_SUFFIXES, ObjectSpec, _existing_path, resolve_objects
from .parameters import (
    NAMESPACES,
    PARAMETERS,
    PLANNER_FIELDS,
    SETTINGS_CLASSES,
    ConfigError,
    ObjectSettings,
    Parameter,
    stage_inputs,
    suggest,
)

__all__ = [
    "CLOUD_SUFFIXES",
    "PARAMETERS",
    "PLANNER_FIELDS",
    "SETTINGS_CLASSES",
    "ConfigError",
    "ObjectSettings",
    "ObjectSpec",
    "Parameter",
    "PointTask",
    "SweepConfig",
    "expand_points",
    "load_config",
    "parse_config",
    "stage_inputs",
]

TOP_LEVEL_KEYS = ("objects", "units", "seed", "gripper", "candidates", "fixed", "grid",
                  "points", "name", "description", "lift")


@dataclass(frozen=True)
class PointTask:
    """Everything one grid point needs, plain data only (it travels to worker processes).

    Attributes
    ----------
    point_id : str
        Hash of the inputs (object, units, seed, every parameter value); names the point's
        part file, so an identical point is never computed twice.
    order : int
        Position in the sweep (rows are merged in this order).
    object : ObjectSpec
    units : str
    seed : int
    values : dict
        Every parameter by dotted name, in config units; None where the stage's own
        default applies.
    candidates : str
        ``"all"`` or ``"ok"``.
    lift : dict or None
        The config's ``[lift]`` table (validated), or None: no execution study.
    """

    point_id: str
    order: int
    object: ObjectSpec
    units: str
    seed: int
    values: dict
    candidates: str = "all"
    lift: dict | None = None


@dataclass(frozen=True)
class SweepConfig:
    """A parsed, validated sweep config (see the module docstring).

    Attributes
    ----------
    source : str
        The config file (or ``"<config>"``).
    objects : tuple of ObjectSpec
    units : str
    seed : int
    fixed : dict
        Dotted name -> value (config units), validated.
    grid : dict
        Dotted name -> tuple of values, in the order given.
    points : tuple of dict
        Explicit points (each dotted name -> value), crossed with the grid.
    base : dict
        Every parameter's value before ``fixed`` / ``grid`` / ``points`` apply (the
        defaults, and the base gripper), config units.
    candidates : str
    lift : dict or None
        The ``[lift]`` table (validated by
        :func:`softgrasp.simulate.lift_study.lift_study`), or None.
    data : dict
        The TOML as parsed (for the manifest).
    text : str
        The file's text ('' when parsed from a dict).
    """

    source: str
    objects: tuple
    units: str
    seed: int
    fixed: dict
    grid: dict
    points: tuple
    base: dict
    candidates: str = "all"
    lift: dict | None = None
    data: dict = field(default_factory=dict, repr=False)
    text: str = field(default="", repr=False)

    @property
    def varied(self) -> tuple:
        """Dotted names that take more than one value."""
        names = [n for n, v in self.grid.items() if len(v) > 1]
        for point in self.points:
            names += [n for n in point if n not in names]
        return tuple(n for n in PARAMETERS if n in names)

    @property
    def n_points(self) -> int:
        return len(self.objects) * max(1, len(self.points)) * math.prod(
            len(v) for v in self.grid.values())


def load_config(path: str | os.PathLike) -> SweepConfig:
    """Read and validate a sweep config TOML file (see the module docstring).

    Raises
    ------
    ConfigError
        The file is missing or not TOML, or any key, value or object is unusable.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot be read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
        data = tomllib.loads(text)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: not a valid TOML file ({exc})") from None
    return parse_config(data, base_dir=os.path.dirname(os.path.abspath(path)), source=path,
                        text=text)


def parse_config(data: dict, base_dir: str = ".", source: str = "<config>",
                 text: str = "") -> SweepConfig:
    """Validate a parsed config mapping; relative paths resolve against ``base_dir``."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a config must be a mapping (a parsed TOML table), got "
                          f"{type(data).__name__}; use load_config for a file")
    unknown = [k for k in data if k not in TOP_LEVEL_KEYS]
    if unknown:
        raise ConfigError(f"{source}: unknown top-level key {unknown[0]!r}"
                          f"{suggest(unknown[0], TOP_LEVEL_KEYS)}; valid keys: "
                          f"{', '.join(TOP_LEVEL_KEYS)}")
    units = data.get("units", "m")
    try:
        scale = unit_scale(units)
    except ValueError:
        raise ConfigError(f"{source}: 'units' must be one of 'm', 'cm', 'mm', "
                          f"got {units!r}") from None
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{source}: 'seed' must be a non-negative integer, got {seed!r}")
    candidates = data.get("candidates", "all")
    if candidates not in ("all", "ok"):
        raise ConfigError(f"{source}: 'candidates' must be \"all\" or \"ok\", "
                          f"got {candidates!r}")
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            raise ConfigError(f"{source}: {key!r} must be a string, got {data[key]!r}")

    base = _base_values(data.get("gripper"), units, scale, base_dir, source)
    fixed = _parameter_table(data, "fixed", source, lists=False)
    grid = _parameter_table(data, "grid", source, lists=True)
    points = _points_table(data, source)
    overlap = [n for n in grid if n in fixed] + [n for p in points for n in p
                                                  if n in fixed or n in grid]
    if overlap:
        raise ConfigError(f"{source}: {overlap[0]!r} is given more than once "
                          "(in [fixed], [grid] or [[points]]); give it in one place")
    objects = resolve_objects(data, base_dir, source)
    file_objects = [o.name for o in objects if o.kind == "file"]
    faces_set = "object.faces" in fixed or "object.faces" in grid or any(
        "object.faces" in p for p in points)
    if faces_set and file_objects:
        raise ConfigError(f"{source}: 'object.faces' applies to generated built-in objects "
                          f"only, but the objects include the file {file_objects[0]!r}")
    fixed_meshes = [o.name for o in objects if o.name in FIXED_MESHES]
    if faces_set and fixed_meshes:
        raise ConfigError(f"{source}: 'object.faces' cannot be set for {fixed_meshes[0]!r} "
                          "(a fixed mesh)")
    config = SweepConfig(source, objects, units, seed, fixed, grid, tuple(points), base,
                         candidates, _lift_table(data, source), data, text)
    # Build every point's stage inputs once, so an inconsistent combination (a press
    # depth beyond the pad thickness, say) is reported before anything runs.
    for values, own in _combinations(config):
        _check_combination(values, own, scale, source)
    return config


def _lift_table(data: dict, source: str) -> dict | None:
    if "lift" not in data:
        return None
    table = data["lift"]
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: 'lift' must be a table ([lift]), got {table!r}")
    from ..simulate.lift_study import lift_study

    try:
        lift_study(table, f"{source} [lift]")
    except ValueError as exc:
        message = str(exc)
        raise ConfigError(message if message.startswith(source) else
                          f"{source} [lift]: {message}") from None
    return dict(table)


def _parameter(name, where: str) -> Parameter:
    if not isinstance(name, str) or name not in PARAMETERS:
        if isinstance(name, str) and "." not in name and name in NAMESPACES:
            hint = f"; use dotted names such as \"{name}.{_first_field(name)}\""
        else:
            hint = suggest(str(name), PARAMETERS)
        raise ConfigError(f"{where}: unknown parameter {name!r}{hint}; valid namespaces: "
                          f"{', '.join(NAMESPACES)} (see softgrasp sweep --list-parameters)")
    return PARAMETERS[name]


def _first_field(namespace: str) -> str:
    return next(p.field for p in PARAMETERS.values() if p.namespace == namespace)


def _parameter_table(data, key, source, lists: bool) -> dict:
    table = data.get(key, {})
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: [{key}] must be a table of \"dotted.name\" = value, "
                          f"got {table!r}")
    out: dict = {}
    for name, value in table.items():
        if isinstance(value, dict):  # [grid] gripper.mu = [...] unquoted parses as nested
            raise ConfigError(f"{source}: [{key}] {name!r} is a table; quote dotted names: "
                              f"\"{name}.{next(iter(value), 'field')}\" = ...")
        where = f"{source}: [{key}]"
        p = _parameter(name, where)
        if lists:
            vector_value = (p.kind in ("vector", "position") and isinstance(value, list)
                            and value and not isinstance(value[0], list))
            if not isinstance(value, list) or vector_value:
                raise ConfigError(f"{where} {name!r} must be a list of values, got {value!r} "
                                  "(a single value belongs in [fixed])")
            if not value:
                raise ConfigError(f"{where} {name!r} is an empty list: the grid would have "
                                  "no points")
            checked = tuple(p.check(v, where) for v in value)
            if len(set(checked)) != len(checked):
                raise ConfigError(f"{where} {name!r} repeats a value: {value!r}")
            out[name] = checked
        else:
            out[name] = p.check(value, where)
    return out


def _points_table(data, source) -> list:
    points = data.get("points", [])
    if not isinstance(points, list) or not all(isinstance(p, dict) for p in points):
        raise ConfigError(f"{source}: 'points' must be an array of tables ([[points]]), "
                          f"got {points!r}")
    out = []
    for i, point in enumerate(points, start=1):
        if not point:
            raise ConfigError(f"{source}: [[points]] number {i} is empty")
        out.append(_parameter_table({"p": point}, "p", source, lists=False))
    names = [tuple(sorted(p)) for p in out]
    if len(set(names)) > 1:
        raise ConfigError(f"{source}: every [[points]] entry must set the same parameters; "
                          f"entry 1 sets {list(names[0])}, another sets "
                          f"{list(next(n for n in names if n != names[0]))}")
    if len({tuple(sorted(p.items())) for p in out}) != len(out):
        raise ConfigError(f"{source}: [[points]] repeats an entry")
    return out


def _base_values(gripper_file, units, scale, base_dir, source) -> dict:
    """Every parameter before the config's own values: defaults and the base gripper."""
    gripper = DEFAULT_GRIPPER
    if gripper_file is not None:
        if not isinstance(gripper_file, str):
            raise ConfigError(f"{source}: 'gripper' must be a path to a gripper TOML file "
                              f"or a preset name, got {gripper_file!r}")
        path = _existing_path(gripper_file, base_dir) or gripper_presets().get(gripper_file)
        if path is None:
            raise ConfigError(f"{source}: 'gripper': no such file or preset {gripper_file!r} "
                              f"(looked in {base_dir} and {os.getcwd()}; presets: "
                              f"{', '.join(gripper_presets())})")
        try:
            gripper = load_gripper(path, units)
        except GripperError as exc:
            raise ConfigError(f"{source}: 'gripper': {exc}") from None
    defaults = {"object": ObjectSettings(), "decomposition": DecompositionSettings(),
                "gripper": gripper, "contact": PlanSettings(), "planner": PlanSettings()}
    values: dict = {}
    for name, p in PARAMETERS.items():
        si = getattr(defaults[p.namespace], p.field)
        if si is None:
            values[name] = None
        elif p.kind == "plane":
            values[name] = si if isinstance(si, str) else (
                *(float(v) for v in si[:3]), float(f"{float(si[3]) / scale:.12g}"))
        elif p.kind == "vector":
            values[name] = tuple(float(v) for v in si)
        elif p.kind == "position":
            values[name] = tuple(float(f"{float(v) / scale:.12g}") for v in si)
        elif p.kind == "bool":
            values[name] = bool(si)
        elif p.kind == "choice":
            values[name] = si
        elif p.kind == "int":
            values[name] = int(si)
        else:  # 12 digits: 0.022 m shows as 22 mm, not 21.999999999999996
            values[name] = float(f"{float(si) / p.scale(scale):.12g}")
    return values


def _combinations(config: SweepConfig):
    """(every parameter's value, the values this point varies) in sweep order, config
    units, objects aside."""
    names = list(config.grid)
    for point in config.points or ({},):
        for combo in itertools.product(*(config.grid[n] for n in names)):
            own = dict(point)
            own.update(zip(names, combo, strict=True))
            values = dict(config.base)
            values.update(config.fixed)
            values.update(own)
            yield values, own


def _check_combination(values: dict, own: dict, scale: float, source: str) -> None:
    try:
        stage_inputs(values, scale)
    except ValueError as exc:
        which = (f"the point {json.dumps(own)}" if own
                 else "the [fixed] parameters")
        raise ConfigError(f"{source}: {which} is not valid: {exc}") from None


def point_key(spec: ObjectSpec, units: str, seed: int, values: dict,
              lift: dict | None = None) -> str:
    """A short hash of everything a point's result depends on (a sweep without ``[lift]``
    keeps the keys it always had)."""
    inputs = {"object": [spec.name, spec.digest], "units": units, "seed": seed,
              "values": values}
    if lift is not None:
        inputs["lift"] = lift
    canonical = json.dumps(inputs, sort_keys=True, allow_nan=False)
    return hashlib.sha256(canonical.encode()).hexdigest()[:20]


def expand_points(config: SweepConfig) -> list:
    """The sweep's points in order: objects outermost, then [[points]], then the grid
    (its keys in the order given, the last varying fastest)."""
    tasks: list = []
    combos = [values for values, _ in _combinations(config)]
    for spec in config.objects:
        for values in combos:
            key = point_key(spec, config.units, config.seed, values, config.lift)
            tasks.append(PointTask(key, len(tasks), spec, config.units, config.seed, values,
                                   config.candidates, config.lift))
    return tasks
