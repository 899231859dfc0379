"""Sweep configuration: the TOML file, its parameters by dotted name, and the grid points.

A sweep config names the objects, the units, fixed parameters and a grid (or an explicit
list) of parameter values::

    objects = ["duck", "meshes/part.stl", "scans/*.ply"]   # built-in names, paths, globs
    units = "mm"        # of the object files and of every length parameter (default "m")
    seed = 0            # for every random choice (object.noise); default 0
    gripper = "my_gripper.toml"   # optional base gripper (lengths in its own or these units)
    candidates = "all"  # "all" (default) or "ok": which candidates become rows

    [fixed]
    "gripper.press_depth" = 2.0

    [grid]                        # the Cartesian product of every list
    "gripper.mu" = [0.3, 0.5, 0.8]
    "decomposition.threshold" = [0.01, 0.05]

    [[points]]                    # optional explicit points, crossed with the grid
    "gripper.pad_width" = 22
    "gripper.pad_height" = 38

Relative paths and globs are resolved against the config file's folder first, then the
current folder; ``pkg:NAME/rest`` resolves ``rest`` inside the installed package ``NAME``
(``"pkg:pybullet_data/random_urdfs/*/*.obj"``). Parameter names are listed in
:data:`PARAMETERS` (``softgrasp sweep --list-parameters`` prints them); lengths are in
``units``, areas in ``units``², everything else in SI. Any mistake (an unknown key, a
value of the wrong type or range, an empty grid, a missing object file, a glob that
matches nothing) raises :class:`ConfigError` naming the key and value before any work.
"""

from __future__ import annotations

import dataclasses
import difflib
import glob
import hashlib
import importlib.util
import itertools
import json
import math
import os
import tomllib
from dataclasses import dataclass, field

from ..gripper import _UNITLESS, DEFAULT_GRIPPER, Gripper, GripperError, load_gripper
from ..mesh import MESH_SUFFIXES, unit_scale

__all__ = [
    "CLOUD_SUFFIXES",
    "PARAMETERS",
    "ConfigError",
    "ObjectSpec",
    "Parameter",
    "PointTask",
    "SweepConfig",
    "expand_points",
    "load_config",
    "parse_config",
]

CLOUD_SUFFIXES = (".pcd", ".xyz", ".pts")
"""Point-cloud files (PLY may hold either); the planner decides how to read them."""
TOP_LEVEL_KEYS = ("objects", "units", "seed", "gripper", "candidates", "fixed", "grid",
                  "points", "name", "description")
NAMESPACES = ("object", "decomposition", "gripper", "contact", "planner")


class ConfigError(ValueError):
    """A sweep config that cannot run; the message names the file, the key and the value."""


@dataclass(frozen=True)
class Parameter:
    """One sweepable parameter.

    Attributes
    ----------
    name : str
        Dotted name, ``namespace.field``.
    kind : str
        ``"float"``, ``"int"`` or ``"vector"`` (three numbers).
    unit : str
        ``"length"`` (config units), ``"area"`` (config units²) or an SI unit / ``"1"``.
    minimum : float
        Smallest allowed value; ``strict`` says whether it is excluded.
    strict : bool
    optional : bool
        The default is None (resolved by the stage: e.g. the decomposition threshold).
    description : str
    """

    name: str
    kind: str
    unit: str
    minimum: float
    strict: bool
    optional: bool
    description: str

    @property
    def namespace(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def field(self) -> str:
        return self.name.split(".", 1)[1]

    def scale(self, metres_per_unit: float) -> float:
        """SI value per config value."""
        return {"length": metres_per_unit, "area": metres_per_unit ** 2}.get(self.unit, 1.0)

    def check(self, value, where: str):
        """The value as a float / int / tuple, or ConfigError naming ``where``."""
        if self.kind == "vector":
            if (not isinstance(value, list) or len(value) != 3
                    or not all(_is_number(v) for v in value)):
                raise ConfigError(f"{where}: {self.name!r} must be a list of three numbers, "
                                  f"got {value!r}")
            vector = tuple(float(v) for v in value)
            norm = math.sqrt(sum(v * v for v in vector))
            if not abs(norm - 1.0) < 1e-6:
                raise ConfigError(f"{where}: {self.name!r} must be a unit vector, got "
                                  f"{value!r} (length {norm:.6g})")
            return vector
        if self.kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{where}: {self.name!r} must be an integer, got {value!r}")
        elif not _is_number(value):
            raise ConfigError(f"{where}: {self.name!r} must be a number, got {value!r}")
        number = int(value) if self.kind == "int" else float(value)
        if not math.isfinite(number) or number < self.minimum or (
                self.strict and number == self.minimum):
            bound = ">" if self.strict else ">="
            raise ConfigError(f"{where}: {self.name!r} must be a finite number "
                              f"{bound} {self.minimum:g}, got {value!r}")
        return number


def _is_number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float)


def _gripper_parameters() -> list:
    out = []
    for f in dataclasses.fields(Gripper):
        unitless = f.name in _UNITLESS
        out.append(Parameter(f"gripper.{f.name}", "float", "1" if unitless else "length",
                             0.0, not unitless, False,
                             f"Gripper.{f.name} (see softgrasp.gripper)"))
    return out


# Every field of PlanSettings and DecompositionParams, classified by hand so that a new
# field is a deliberate decision (tests check the tables cover the dataclasses).
_PLANNER = {
    "density": ("float", "kg/m^3", 0.0, True, False, "object density"),
    "gravity": ("vector", "1", 0.0, False, False, "unit direction of gravity, mesh frame"),
    "epsilon_tol": ("float", "1", 0.0, True, False, "relative gap of the epsilon bounds"),
    "epsilon_iterations": ("int", "1", 1, False, False, "hull refinements per epsilon"),
    "seam_tolerance": ("float", "length", 0.0, False, True,
                       "reach of another region into a pad before it collides "
                       "(default: half the press depth)"),
}
_CONTACT = {
    "resolution": ("int", "1", 4, False, False,
                   "grid intervals per side of each contact patch (PlanSettings.resolution)"),
}
_DECOMPOSITION = {
    "threshold": ("float", "area", 0.0, True, True,
                  "largest fit error of a merge, mean squared distance "
                  "(default: (0.005 half-diagonal)^2)"),
    "shape_weight": ("float", "1", 0.0, False, False, "compactness weight of tied merges"),
    "tie_tolerance": ("float", "1", 0.0, False, False, "relative RMS error counted as a tie"),
    "plane_ratio": ("float", "1", 0.0, False, False, "plane if its error is within this factor"),
    "flat_tol": ("float", "1", 0.0, False, False, "flatness tolerance of the canonical form"),
    "rank_tol": ("float", "1", 0.0, False, False, "rank test rejecting plane pairs"),
}
_OBJECT = {
    "noise": ("float", "length", 0.0, False, False,
              "std of a seeded Gaussian displacement of every vertex (0: none)"),
    "faces": ("int", "1", 500, False, True,
              "face count of a generated built-in object (default 8000)"),
}

PLANNER_FIELDS = {"resolution": "contact.resolution", **{k: f"planner.{k}" for k in _PLANNER}}
"""PlanSettings field -> dotted name."""


def _table(namespace, table) -> list:
    return [Parameter(f"{namespace}.{name}", *spec) for name, spec in table.items()]


PARAMETERS: dict = {p.name: p for p in (
    _table("object", _OBJECT) + _table("decomposition", _DECOMPOSITION)
    + _gripper_parameters() + _table("contact", _CONTACT) + _table("planner", _PLANNER))}
"""Every sweepable parameter by dotted name, in table-column order."""


@dataclass(frozen=True)
class ObjectSpec:
    """One object of a sweep.

    Attributes
    ----------
    name : str
        As it appears in the ``object`` column: a built-in name, or the path as written
        in the config (for a glob, the matched path in the pattern's form).
    kind : str
        ``"builtin"`` or ``"file"``.
    path : str or None
        Absolute path of a file.
    digest : str
        SHA-256 of the file's bytes, or ``"builtin:<name>"``; part of every point's key.
    """

    name: str
    kind: str
    path: str | None
    digest: str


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
    """

    point_id: str
    order: int
    object: ObjectSpec
    units: str
    seed: int
    values: dict
    candidates: str = "all"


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


def load_config(path) -> SweepConfig:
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
    unknown = [k for k in data if k not in TOP_LEVEL_KEYS]
    if unknown:
        raise ConfigError(f"{source}: unknown top-level key {unknown[0]!r}"
                          f"{_suggest(unknown[0], TOP_LEVEL_KEYS)}; valid keys: "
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
    objects = _objects(data, base_dir, source)
    file_objects = [o.name for o in objects if o.kind == "file"]
    faces_set = "object.faces" in fixed or "object.faces" in grid or any(
        "object.faces" in p for p in points)
    if faces_set and file_objects:
        raise ConfigError(f"{source}: 'object.faces' applies to generated built-in objects "
                          f"only, but the objects include the file {file_objects[0]!r}")
    if faces_set and "pybullet_duck" in [o.name for o in objects]:
        raise ConfigError(f"{source}: 'object.faces' cannot be set for 'pybullet_duck' "
                          "(a fixed mesh)")
    config = SweepConfig(source, objects, units, seed, fixed, grid, tuple(points), base,
                         candidates, data, text)
    # Build every point's stage inputs once, so an inconsistent combination (a press
    # depth beyond the pad thickness, say) is reported before anything runs.
    for values, own in _combinations(config):
        _check_combination(values, own, scale, source)
    return config


def _suggest(name: str, choices) -> str:
    close = []
    if "." in name:  # the right field in another namespace?
        tail = name.split(".", 1)[1]
        close = [c for c in choices if c.split(".", 1)[-1] == tail][:1]
    close = close or difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _parameter(name, where: str) -> Parameter:
    if not isinstance(name, str) or name not in PARAMETERS:
        if isinstance(name, str) and "." not in name and name in NAMESPACES:
            hint = f"; use dotted names such as \"{name}.{_first_field(name)}\""
        else:
            hint = _suggest(str(name), PARAMETERS)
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
    out = {}
    for name, value in table.items():
        if isinstance(value, dict):  # [grid] gripper.mu = [...] unquoted parses as nested
            raise ConfigError(f"{source}: [{key}] {name!r} is a table; quote dotted names: "
                              f"\"{name}.{next(iter(value), 'field')}\" = ...")
        where = f"{source}: [{key}]"
        p = _parameter(name, where)
        if lists:
            vector_value = p.kind == "vector" and isinstance(value, list) and value and not \
                isinstance(value[0], list)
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
            raise ConfigError(f"{source}: 'gripper' must be a path to a gripper TOML file, "
                              f"got {gripper_file!r}")
        path = _existing_path(gripper_file, base_dir)
        if path is None:
            raise ConfigError(f"{source}: 'gripper': no such file {gripper_file!r} (looked "
                              f"in {base_dir} and {os.getcwd()})")
        try:
            gripper = load_gripper(path, units)
        except GripperError as exc:
            raise ConfigError(f"{source}: 'gripper': {exc}") from None
    from ..planner import PlanSettings
    from ..segmentation import DecompositionParams

    settings, decomposition = PlanSettings(), DecompositionParams()
    values = {}
    for name, p in PARAMETERS.items():
        if p.namespace == "gripper":
            si = getattr(gripper, p.field)
        elif p.namespace == "decomposition":
            si = getattr(decomposition, p.field)
        elif p.namespace in ("planner", "contact"):
            field_name = next(k for k, v in PLANNER_FIELDS.items() if v == name)
            si = getattr(settings, field_name)
        else:
            si = {"object.noise": 0.0, "object.faces": None}[name]
        if si is None:
            values[name] = None
        elif p.kind == "vector":
            values[name] = tuple(float(v) for v in si)
        elif p.kind == "int":
            values[name] = int(si)
        else:  # 12 digits: 0.022 m shows as 22 mm, not 21.999999999999996
            values[name] = float(f"{float(si) / p.scale(scale):.12g}")
    return values


def _existing_path(path: str, base_dir: str) -> str | None:
    resolved = _package_path(path)
    if resolved is not None:
        return resolved if os.path.exists(resolved) else None
    for root in (base_dir, os.getcwd()):
        candidate = os.path.join(root, os.path.expanduser(path))
        if os.path.exists(candidate):
            return os.path.abspath(candidate)
    return None


def _package_path(path: str) -> str | None:
    """``pkg:NAME/rest`` -> the path of ``rest`` inside the installed package NAME."""
    if not path.startswith("pkg:"):
        return None
    package, _, rest = path[4:].partition("/")
    spec = importlib.util.find_spec(package) if package else None
    if spec is None or not spec.submodule_search_locations:
        raise ConfigError(f"objects: {path!r} names the package {package!r}, which is not "
                          "installed")
    return os.path.join(list(spec.submodule_search_locations)[0], rest)


def _objects(data, base_dir, source) -> tuple:
    from ..objects import builtin_names

    objects = data.get("objects")
    if objects is None:
        raise ConfigError(f"{source}: 'objects' is missing; list built-in names, mesh or "
                          "cloud paths, or globs, e.g. objects = [\"duck\"]")
    if isinstance(objects, str):
        objects = [objects]
    if not isinstance(objects, list) or not objects:
        raise ConfigError(f"{source}: 'objects' must be a non-empty list of names, paths or "
                          f"globs, got {objects!r}")
    builtins = builtin_names()
    out = []
    for entry in objects:
        if not isinstance(entry, str) or not entry:
            raise ConfigError(f"{source}: objects: {entry!r} is not a name, path or glob")
        if entry in builtins and not os.path.exists(os.path.join(base_dir, entry)):
            out.append(ObjectSpec(entry, "builtin", None, f"builtin:{entry}"))
        elif glob.has_magic(entry):
            out += _glob_objects(entry, base_dir, source)
        else:
            path = _existing_path(entry, base_dir)
            if path is None:
                hint = _suggest(entry, builtins)
                raise ConfigError(f"{source}: objects: {entry!r} is neither a built-in object "
                                  f"({', '.join(builtins)}){hint} nor an existing file "
                                  f"(looked in {base_dir} and {os.getcwd()})")
            out.append(_file_object(entry, path, source))
    names = [o.name for o in out]
    repeated = next((n for n in names if names.count(n) > 1), None)
    if repeated:
        raise ConfigError(f"{source}: objects: {repeated!r} is listed more than once")
    return tuple(out)


def _glob_objects(pattern, base_dir, source) -> list:
    resolved = _package_path(pattern)
    if resolved is not None:
        prefix = pattern[: len(pattern) - len(pattern.split("/", 1)[1])]
        root = resolved[: len(resolved) - len(pattern.split("/", 1)[1])]
        matches = [(prefix + os.path.relpath(m, root), m)
                   for m in sorted(glob.glob(resolved, recursive=True))]
    else:
        matches = []
        for root in (base_dir, os.getcwd()):
            found = sorted(glob.glob(os.path.expanduser(pattern), root_dir=root,
                                     recursive=True)) if not os.path.isabs(pattern) else \
                sorted(glob.glob(pattern, recursive=True))
            matches = [(m, os.path.abspath(os.path.join(root, m))) for m in found]
            if matches:
                break
    files = [(name, path) for name, path in matches if os.path.isfile(path)
             and os.path.splitext(path)[1].lower() in MESH_SUFFIXES + CLOUD_SUFFIXES]
    if not files:
        raise ConfigError(f"{source}: objects: the glob {pattern!r} matches no mesh or cloud "
                          f"file (suffixes {', '.join(MESH_SUFFIXES + CLOUD_SUFFIXES)}; "
                          f"looked in {base_dir} and {os.getcwd()})")
    return [_file_object(name, path, source) for name, path in files]


def _file_object(name, path, source) -> ObjectSpec:
    if os.path.isdir(path):
        raise ConfigError(f"{source}: objects: {name!r} is a folder; use a glob such as "
                          f"\"{name.rstrip('/')}/*.stl\"")
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in MESH_SUFFIXES + CLOUD_SUFFIXES:
        raise ConfigError(f"{source}: objects: {name!r} has the unsupported suffix "
                          f"{suffix!r}; expected one of "
                          f"{', '.join(MESH_SUFFIXES + CLOUD_SUFFIXES)}")
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
    except OSError as exc:
        raise ConfigError(f"{source}: objects: {name!r} cannot be read "
                          f"({exc.strerror})") from None
    return ObjectSpec(name, "file", path, digest.hexdigest())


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
    from .point import stage_inputs

    try:
        stage_inputs(values, scale)
    except ValueError as exc:
        which = (f"the point {json.dumps(own)}" if own
                 else "the [fixed] parameters")
        raise ConfigError(f"{source}: {which} is not valid: {exc}") from None


def point_key(spec: ObjectSpec, units: str, seed: int, values: dict) -> str:
    """A short hash of everything a point's result depends on."""
    canonical = json.dumps({"object": [spec.name, spec.digest], "units": units, "seed": seed,
                            "values": values}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(canonical.encode()).hexdigest()[:20]


def expand_points(config: SweepConfig) -> list:
    """The sweep's points in order: objects outermost, then [[points]], then the grid
    (its keys in the order given, the last varying fastest)."""
    tasks = []
    combos = [values for values, _ in _combinations(config)]
    for spec in config.objects:
        for values in combos:
            key = point_key(spec, config.units, config.seed, values)
            tasks.append(PointTask(key, len(tasks), spec, config.units, config.seed, values,
                                   config.candidates))
    return tasks
