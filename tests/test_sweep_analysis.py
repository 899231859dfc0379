"""Sweep table helpers: reading CSVs and grouping rows."""

from __future__ import annotations

import math

from softgrasp.sweep.analysis import groups, read_table


def test_read_table_types_and_groups(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("object,gripper.mu,status,epsilon\nduck,0.5,ok,0.1\nduck,0.8,ok,\n"
                    "cup,0.5,collision,0.2\n")
    table = read_table(path)
    assert table["gripper.mu"].dtype == float and math.isnan(table["epsilon"][1])
    assert list(table["status"]) == ["ok", "ok", "collision"]
    found = groups(table, ["object"])
    assert [k for k, _ in found] == [("duck",), ("cup",)]
    assert [list(r) for _, r in found] == [[0, 1], [2]]
