"""The sweep folder: one part file per finished point, merged into the tables.

Layout of ``DIR``:

``parts/<point_id>.json``
    A finished point (its rows, summary and timing); ``parts/<point_id>.failed.json`` a
    failed one (its error). Each is written to a temporary file, flushed to disk and
    renamed, so a part either exists whole or not at all: an interrupted sweep loses at
    most the points that were running, and its next run skips every point with a part.
``results.csv``
    One row per candidate of every finished point, in sweep order (objects, then
    [[points]], then the grid): ``point_id``, ``object``, every parameter by its dotted
    name (config units), then the candidate's columns (:mod:`softgrasp.sweep.point`).
    Rebuilt from the parts at the end of every run, so it never depends on the order in
    which points finished (the same config gives the same file on every executor).
``points.csv``
    One row per point: parameters, ``outcome``, counts per status, regions, fit errors,
    best epsilon, ``seconds``, ``error``.
``failures.csv``
    The failed points with ``error_type``, ``error`` and the traceback's last lines.
``manifest.json``
    The config, package version, git commit, seed, machine and the history of runs.

Files in ``DIR`` that the sweep did not write are never touched; if ``DIR`` already holds
a file of the names above without a sweep manifest, nothing is written unless
``force`` is given.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Sequence
from typing import Any

from ..outputs import atomic_write, stale_temporary
from .config import PARAMETERS, PointTask

__all__ = ["OWN_FILES", "SweepStore", "atomic_write", "format_value"]

OWN_FILES = ("manifest.json", "results.csv", "points.csv", "failures.csv", "parts")
TOOL = "softgrasp sweep"
_DONE, _FAILED = ".json", ".failed.json"


def format_value(value: Any) -> str:
    """A CSV cell: floats round-trip exactly (repr), None is empty."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | tuple):
        return " ".join(format_value(v) for v in value)
    return str(value)


class SweepStore:
    """The output folder of a sweep (see the module docstring).

    Parameters
    ----------
    out : str or os.PathLike
        Created when missing.
    force : bool
        Write even where files of the sweep's names exist that a sweep did not write.

    Raises
    ------
    ValueError
        ``out`` is a file, or holds files of the sweep's names that it did not write.
    """

    def __init__(self, out: str | os.PathLike, force: bool = False):
        self.out = os.fspath(out)
        if os.path.exists(self.out) and not os.path.isdir(self.out):
            raise ValueError(f"--out: {self.out} is a file, not a folder")
        self.manifest_path = os.path.join(self.out, "manifest.json")
        self.parts = os.path.join(self.out, "parts")
        self.previous = self._previous_manifest(force)
        os.makedirs(self.parts, exist_ok=True)
        for name in os.listdir(self.parts):  # leftovers of a write that was cut short
            if stale_temporary(name):  # never another live process's write in progress
                os.remove(os.path.join(self.parts, name))

    def _previous_manifest(self, force: bool):
        if not os.path.isdir(self.out):
            return None
        if os.path.exists(self.manifest_path):
            try:
                with open(self.manifest_path, encoding="utf-8") as fh:
                    data = json.load(fh)
            except (OSError, ValueError):
                data = None
            if isinstance(data, dict) and data.get("tool") == TOOL:
                return data
            if not force:
                raise ValueError(f"--out: {self.manifest_path} exists and was not written by "
                                 "softgrasp sweep; choose another --out or pass --force")
            return None
        present = [n for n in OWN_FILES if os.path.exists(os.path.join(self.out, n))]
        if present and not force:
            raise ValueError(f"--out: {os.path.join(self.out, present[0])} exists and this "
                             "folder has no sweep manifest.json; choose another --out or "
                             "pass --force to overwrite it")
        return None

    # -- parts ------------------------------------------------------------------------
    def _part(self, point_id: str, failed: bool) -> str:
        return os.path.join(self.parts, point_id + (_FAILED if failed else _DONE))

    def status(self) -> dict:
        """point_id -> ``"done"`` or ``"failed"`` for every part on disk."""
        out: dict = {}
        for name in os.listdir(self.parts):
            if name.endswith(_FAILED):
                out.setdefault(name[: -len(_FAILED)], "failed")
            elif name.endswith(_DONE):
                out[name[: -len(_DONE)]] = "done"
        return out

    def write(self, result: dict) -> None:
        """Store one point's result atomically (a success replaces an earlier failure)."""
        failed = result["outcome"] != "done"
        path = self._part(result["point_id"], failed)
        atomic_write(path, lambda fh: json.dump(result, fh))
        if not failed and os.path.exists(self._part(result["point_id"], True)):
            os.remove(self._part(result["point_id"], True))

    def read(self, point_id: str) -> dict | None:
        for failed in (False, True):
            path = self._part(point_id, failed)
            if os.path.exists(path):
                with open(path, encoding="utf-8") as fh:
                    return json.load(fh)
        return None

    # -- tables -----------------------------------------------------------------------
    def merge(self, tasks: Sequence[PointTask]) -> dict:
        """Rebuild results.csv, points.csv and failures.csv from the parts of ``tasks``.

        Returns the number of rows written per table.
        """
        parameters = list(PARAMETERS)
        candidate_columns = []
        for task in tasks:  # first pass: the union of candidate columns, in order
            part = self.read(task.point_id)
            if part and part["outcome"] == "done":
                for c in part["columns"]:
                    if c not in candidate_columns:
                        candidate_columns.append(c)
        counts = {"results.csv": 0, "points.csv": 0, "failures.csv": 0}

        def lead(task, part):
            values = part["values"] if part else task.values
            return [task.point_id, task.object.name] + [values.get(p) for p in parameters]

        def results(fh):
            writer = csv.writer(fh, lineterminator="\n")
            writer.writerow(["point_id", "object"] + parameters + candidate_columns)
            for task in tasks:
                part = self.read(task.point_id)
                if not part or part["outcome"] != "done":
                    continue
                first = lead(task, part)
                index = [part["columns"].index(c) if c in part["columns"] else None
                         for c in candidate_columns]
                for row in part["rows"]:
                    cells = first + [None if i is None else row[i] for i in index]
                    writer.writerow([format_value(v) for v in cells])
                    counts["results.csv"] += 1

        from ..planner import STATUSES

        summary_keys = ("regions", "graspable_regions", "fit_error_mean", "fit_error_max",
                        "faces", "best_epsilon", "best_index")

        def points(fh):
            writer = csv.writer(fh, lineterminator="\n")
            writer.writerow(["point_id", "object"] + parameters + ["outcome", "candidates"]
                            + [f"n_{s}" for s in STATUSES] + list(summary_keys)
                            + ["message", "seconds", "error"])
            for task in tasks:
                part = self.read(task.point_id)
                if not part:
                    continue
                done = part["outcome"] == "done"
                status_counts = part.get("counts", {})
                summary = part.get("summary", {})
                cells = (lead(task, part)
                         + [part["outcome"], sum(status_counts.values()) if done else None]
                         + [status_counts.get(s) for s in STATUSES]
                         + [summary.get(k) for k in summary_keys]
                         + [part.get("message"), part["seconds"], part.get("error")])
                writer.writerow([format_value(v) for v in cells])
                counts["points.csv"] += 1

        def failures(fh):
            writer = csv.writer(fh, lineterminator="\n")
            writer.writerow(["point_id", "object"] + parameters
                            + ["error_type", "error", "traceback"])
            for task in tasks:
                part = self.read(task.point_id)
                if part and part["outcome"] != "done":
                    cells = lead(task, part) + [part.get("error_type"), part.get("error"),
                                                part.get("traceback")]
                    writer.writerow([format_value(v) for v in cells])
                    counts["failures.csv"] += 1

        for name, write in (("results.csv", results), ("points.csv", points),
                            ("failures.csv", failures)):
            atomic_write(os.path.join(self.out, name), write)
        return counts

    def write_manifest(self, manifest: dict) -> None:
        manifest = {"tool": TOOL, **manifest}
        def write(fh) -> None:
            json.dump(manifest, fh, indent=2)
            fh.write("\n")

        atomic_write(self.manifest_path, write)
