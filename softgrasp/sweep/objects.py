"""The objects of a sweep: built-in names, paths, globs and ``pkg:`` paths, resolved once.

Relative paths and globs are resolved against the config file's folder first, then the
current folder; ``pkg:NAME/rest`` resolves ``rest`` inside the installed package ``NAME``.
Each object is identified by the SHA-256 of its bytes, which is part of every point's key.
"""

from __future__ import annotations

import glob
import hashlib
import importlib.util
import os
from dataclasses import dataclass

from ..objects import builtin_names
from ..surface import MESH_SUFFIXES
from .parameters import ConfigError, suggest

__all__ = ["CLOUD_SUFFIXES", "ObjectSpec", "resolve_objects"]

CLOUD_SUFFIXES = (".pcd", ".xyz", ".pts")
"""Point-cloud files (PLY may hold either); the planner decides how to read them."""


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


def resolve_objects(data: dict, base_dir: str, source: str) -> tuple:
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
                hint = suggest(entry, builtins)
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


