"""Sweep table helpers: reading CSVs, grouping, finger-swap duplicates, ranking agreement."""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import kendalltau

from softgrasp.sweep.analysis import distinct_grasps, groups, ranking_agreement, read_table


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


def test_finger_swaps_count_once():
    table = {"point_id": np.array(["p", "p", "p", "q"], dtype=object),
             "segment_id": np.array([0.0, 0.0, 0.0, 0.0])}
    for k, values in enumerate([(1, 1, 1, 1), (2, 2, 2, 2), (3, 3, 4, 3)]):
        table[f"position.{k}"] = np.array(values, dtype=float)
    for k in range(3):
        table[f"approach.{k}"] = np.array([0.0, 0.0, 1.0, 0.0]) if k == 2 else np.zeros(4)
    # Rows 0 and 1 differ only in closing (not stored in the key): the same grasp.
    table["position.2"][1] = 3.0
    assert list(distinct_grasps(table, [0, 1, 2, 3])) == [0, 2, 3]


def test_ranking_agreement_against_scipy_and_by_hand():
    rng = np.random.default_rng(3)
    a = rng.random(12)
    b = a + rng.normal(0, 0.2, 12)
    out = ranking_agreement(a, b)
    assert math.isclose(out["tau"], kendalltau(a, b).statistic, rel_tol=1e-12)
    pairs = sum((a[i] - a[j]) * (b[i] - b[j]) < 0 for i in range(12) for j in range(i))
    assert out["swapped"] == pairs
    assert out["top1"] == float(np.argmax(a) == np.argmax(b))
    assert math.isclose(out["best_loss"], (a.max() - a[np.argmax(b)]) / a.max())
    same = ranking_agreement(a, 2 * a)
    assert math.isclose(same["tau"], 1.0)
    assert (same["top1"], same["swapped"], same["best_loss"]) == (1.0, 0, 0.0)
    flat = ranking_agreement(a, np.zeros(12))  # hard point contacts: no ranking
    assert math.isnan(flat["tau"]) and math.isnan(flat["top1"])
    # Ties within the tolerance are ties, not swaps.
    near = ranking_agreement([1.0, 1.0 + 1e-12, 2.0], [1.0 + 1e-12, 1.0, 2.0])
    assert near["swapped"] == 0 and near["top1"] == 1.0
