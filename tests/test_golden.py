"""Golden test: the plan JSON of every built-in object and of one point cloud is pinned.

The documents in ``tests/golden/`` were written by ``tests/golden/regenerate.py``; a
refactoring must reproduce them (numbers to 1e-9 relative) apart from added fields.
Timings are left out (they are measurements, not results).
"""

from __future__ import annotations

import functools
import gzip
import json
import math
import os

import pytest
from threadpoolctl import threadpool_limits

GOLDEN_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "golden")
RELATIVE = 1e-9
CLOUD = "duck_view_cloud"
MM = 0.001


def golden_cases() -> list:
    from softgrasp.objects import builtin_names

    return [*builtin_names(), CLOUD]


@functools.cache
def golden_document(name: str) -> dict:
    """The plan document of one golden case, as plain JSON data (computed once per run;
    ``tests/test_real_objects.py`` reads the same documents)."""
    from softgrasp.plan_json import plan_to_dict
    from softgrasp.planner import plan
    from softgrasp.surface import CloudSettings
    from softgrasp.surface.views import render_view

    with threadpool_limits(limits=1):
        if name == CLOUD:  # the duck is in mm: 0.2 mm of depth noise, 1 mm voxels
            view = render_view("duck", azimuth=30.0, elevation=25.0, noise=0.2 * MM, seed=0)
            source = view.to_cloud(CloudSettings(voxel_size=1.0 * MM))
        else:
            source = name
        document = plan_to_dict(plan(source))
    document.pop("timings_s", None)
    return json.loads(json.dumps(document))


def differences(expected, actual, path: str = "", scale: float = 0.0) -> list:
    """Where ``actual`` departs from ``expected``: a missing key, another value or type.

    Keys only in ``actual`` are added fields and allowed. Numbers compare to
    ``RELATIVE`` of the larger of the two and of the largest magnitude in the same list
    (a vector's tiny components are judged against its length).
    """
    if isinstance(expected, dict):
        if not isinstance(actual, dict):
            return [f"{path}: expected an object, got {type(actual).__name__}"]
        out = []
        for key, value in expected.items():
            if key not in actual:
                out.append(f"{path}.{key}: missing")
            else:
                out += differences(value, actual[key], f"{path}.{key}")
        return out
    if isinstance(expected, list):
        if not isinstance(actual, list) or len(actual) != len(expected):
            return [f"{path}: expected a list of {len(expected)}, got {actual!r:.80}"]
        numbers = [abs(v) for v in expected if _is_number(v)]
        own = max(numbers, default=0.0)
        out = []
        for i, (a, b) in enumerate(zip(expected, actual, strict=True)):
            out += differences(a, b, f"{path}[{i}]", own)
        return out
    if _is_number(expected) and _is_number(actual):
        tolerance = RELATIVE * max(abs(expected), abs(actual), scale, 1e-300)
        if abs(expected - actual) <= tolerance:
            return []
        return [f"{path}: expected {expected!r}, got {actual!r}"]
    if expected != actual or type(expected) is not type(actual):
        return [f"{path}: expected {expected!r:.80}, got {actual!r:.80}"]
    return []


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(
        value)


@pytest.mark.parametrize("name", golden_cases())
def test_plan_document_matches_the_golden_one(name):
    with gzip.open(os.path.join(GOLDEN_DIR, f"plan_{name}.json.gz"), "rt",
                   encoding="utf-8") as fh:
        expected = json.load(fh)
    found = differences(expected, golden_document(name))
    assert not found, f"{len(found)} differences, first: " + "; ".join(found[:10])


def test_the_comparison_can_disagree():
    base = {"a": [1.0, 2.0, 1e-12], "b": "ok", "c": {"d": None}}
    assert differences(base, json.loads(json.dumps(base))) == []
    assert differences(base, {**base, "extra": 1}) == []
    assert differences(base, {**base, "a": [1.0, 2.0 * (1 + 1e-8), 1e-12]})
    assert differences(base, {**base, "a": [1.0, 2.0, 1e-12 + 1e-8]})
    assert differences(base, {**base, "b": "collision"})
    assert differences(base, {"a": base["a"], "b": "ok"})
    assert differences(base, {**base, "c": {"d": 0.0}})
