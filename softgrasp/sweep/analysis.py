"""Reading sweep tables (what the studies in ``experiments/`` use).

Plain numpy, no data-frame library: :func:`read_table` gives a dict of columns, numeric
ones as float arrays (empty cells NaN), the rest as arrays of strings. Comparing grasps
and rankings is :mod:`softgrasp.compare`'s job.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable

import numpy as np

__all__ = ["groups", "read_table"]


def read_table(path: str | os.PathLike) -> dict:
    """A sweep CSV (``results.csv``, ``points.csv``, ...) as ``{column: (n,) array}``.

    A column whose every non-empty cell parses as a number is a float array (empty cells
    NaN); any other column is an array of strings.
    """
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise ValueError(f"{path}: empty table (no header)")
        cells = list(reader)
    table = {}
    for j, name in enumerate(header):
        raw = [row[j] for row in cells]
        try:
            table[name] = np.array([float(v) if v != "" else math.nan for v in raw])
        except ValueError:
            table[name] = np.array(raw, dtype=object)
    return table


def groups(table: dict, keys: Iterable[str]) -> list:
    """``[(values of keys, row indices)]`` for every distinct combination, in the order
    the combinations first appear."""
    keys = list(keys)
    n = len(next(iter(table.values()))) if table else 0
    found: dict = {}
    for i in range(n):
        found.setdefault(tuple(table[k][i] for k in keys), []).append(i)
    return [(key, np.array(rows)) for key, rows in found.items()]
