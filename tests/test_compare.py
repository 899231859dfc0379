"""Comparing grasps and rankings: identity up to the finger swap, matching, Kendall's tau."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import kendalltau

from softgrasp.compare import (
    distinct_grasps,
    distinct_rows,
    grasp_key,
    kendall_tau,
    match_grasps,
    ranking_agreement,
    same_grasp,
)


def grasp(position, approach, closing, segment_id=0):
    return SimpleNamespace(segment_id=segment_id, position=np.asarray(position, float),
                           approach=np.asarray(approach, float),
                           closing=np.asarray(closing, float))


def test_the_finger_swap_is_the_same_grasp_and_nothing_else_is():
    x, y, z = np.eye(3)
    a = grasp([0, 0, 1e-3], z, x)
    assert grasp_key(0, a.position, a.approach, x) == grasp_key(0, a.position, a.approach, -x)
    others = [grasp([0, 0, 1e-3], z, y),            # another closing line, same centre
              grasp([0, 0, 1e-3], -z, x),           # approached from the other side
              grasp([0, 0, 2e-3], z, x),            # another centre
              grasp([0, 0, 1e-3], z, x, segment_id=1)]
    twin = grasp([0, 0, 1e-3], z, -x)
    assert distinct_grasps([a, twin, *others]) == [a, *others]


def test_table_rows_count_each_grasp_once_per_point():
    n = 5
    table = {"point_id": np.array(["p", "p", "p", "p", "q"], dtype=object),
             "segment_id": np.zeros(n)}
    closing = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (1, 0, 0), (1, 0, 0)]
    for k in range(3):
        table[f"position.{k}"] = np.array([0, 0, 0, 5, 0], float) if k == 2 else np.zeros(n)
        table[f"approach.{k}"] = np.full(n, 1.0 if k == 2 else 0.0)
        table[f"closing.{k}"] = np.array([c[k] for c in closing], float)
    # Row 1 is row 0 with the fingers swapped; rows 2 (closing), 3 (centre) and 4 (another
    # point) are other grasps.
    assert list(distinct_rows(table, range(n))) == [0, 2, 3, 4]


def test_same_grasp_within_distance_and_angle():
    x, z = np.eye(3)[0], np.eye(3)[2]
    a = grasp([0, 0, 0], z, x)
    tilt = np.radians(10.0)
    tilted = grasp([0, 0.002, 0], [0, np.sin(tilt), np.cos(tilt)], -x)
    assert same_grasp(a, tilted, distance=0.003, angle_deg=15.0)
    assert not same_grasp(a, tilted, distance=0.001, angle_deg=15.0)
    assert not same_grasp(a, tilted, distance=0.003, angle_deg=5.0)
    assert not same_grasp(a, grasp([0, 0, 0], -z, x), distance=0.003)
    pairs = match_grasps([a], [tilted, grasp([1, 0, 0], z, x)], distance=0.003)
    assert pairs == [(a, tilted)]


def test_kendall_tau_is_scipys_tau_b_with_ties():
    rng = np.random.default_rng(5)
    a = np.round(rng.random(15), 1)  # ties in both
    b = np.round(a + rng.normal(0, 0.2, 15), 1)
    tau, swapped = kendall_tau(a, b)
    assert tau == pytest.approx(kendalltau(a, b).statistic, rel=1e-12)
    assert swapped == sum((a[i] - a[j]) * (b[i] - b[j]) < 0 for i in range(15)
                          for j in range(i))
    assert math.isnan(kendall_tau([1.0, 1.0], [2.0, 3.0])[0])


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
