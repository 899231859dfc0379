"""Writing what a command produces: JSON documents, checked before any work is done."""

from __future__ import annotations

import json
import os

__all__ = ["OutputExistsError", "check_writable", "write_json"]


class OutputExistsError(ValueError):
    """An output file exists and overwriting was not asked for (a user mistake: ValueError)."""


def check_writable(path: str, overwrite: bool) -> None:
    """Raise ValueError if ``path`` exists and may not be replaced, or cannot be written."""
    if os.path.exists(path) and not overwrite:
        raise OutputExistsError(f"{path}: already exists; pass --force to overwrite it")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise ValueError(f"{path}: the folder {parent} does not exist")


def write_json(data: dict, path: str, overwrite: bool = False) -> None:
    """Write ``data`` as indented JSON; refuses to replace a file unless ``overwrite``."""
    check_writable(path, overwrite)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=2)
        fh.write("\n")
