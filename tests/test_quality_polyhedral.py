"""ferrari_canny when qhull fails: inward-moved retries, never a false verdict (issue 19).

Two soft contacts take the closed form by default (no 6-D hull; tests/test_planner_speedups.py
compares it with qhull); the qhull path is asked for with ``method="qhull"`` here.

The reference for the linearized polytope's epsilon is independent of qhull's 6-D hull:
the closed-form facet enumeration of two soft contacts (``two_finger.FaceNormals``, equal
to 6-D qhull to 1e-13 where qhull works) on the same lattice points, ``cone_directions``.
"""

import numpy as np
import pytest
from scipy.spatial import ConvexHull, QhullError

from softgrasp.quality import Contact, ferrari_canny, polyhedral, unit_wrench_sets, wrench_ball
from softgrasp.quality.polyhedral import cone_directions, inscribed_hull, linearized_wrenches
from softgrasp.quality.two_finger import FaceNormals, SphereHull, TwoContactGeometry
from tests.test_quality_epsilon import SCALE, squeeze, tilted_pair


def closed_form_polyhedral(contacts, norm, edges):
    """Inradius of the linearized polytope of two soft pads, from two 3-D hulls."""
    c, B = unit_wrench_sets(contacts, np.zeros(3), SCALE)
    lattice = cone_directions(4, edges)
    hull = SphereHull(lattice)
    return float(FaceNormals(TwoContactGeometry(c, B), hull, hull, norm).offsets.min())


def test_tilted_pair_at_200_edges_is_force_closure():
    """The issue's case: qhull stops with QH6271 (dupridge) on these 401 points; it used to
    come back as ``not_force_closure`` with value 0 on a force-closure grasp."""
    contacts = tilted_pair(1)
    points = np.concatenate([np.zeros((1, 6))]
                            + linearized_wrenches(contacts, np.zeros(3), SCALE, 200))
    with pytest.raises(QhullError):
        ConvexHull(points)  # the failure is real, not simulated
    result = ferrari_canny(contacts, [0, 0, 0], SCALE, norm="L1", edges=200, method="qhull")
    reference = closed_form_polyhedral(contacts, "L1", 200)
    assert reference == pytest.approx(0.08638240504, rel=1e-9)  # 0.0864 in the issue
    assert result.status == "optimal" and 0 < result.shrink <= 1e-5
    # Inscribed: never above the polytope's inradius, and at most `shrink` below it.
    assert reference * (1 - 2 * result.shrink) <= result.value <= reference * (1 + 1e-12)
    exact = wrench_ball(contacts, [0, 0, 0], SCALE, tol=1e-4)
    assert result.value <= exact.lower and result.value >= 0.98 * exact.upper
    # The default for two soft contacts builds no 6-D hull: the closed form, exactly.
    default = ferrari_canny(contacts, [0, 0, 0], SCALE, norm="L1", edges=200)
    assert default.status == "optimal" and default.shrink == 0.0
    assert default.value == pytest.approx(reference, rel=1e-12)


def test_a_successful_first_hull_is_unchanged():
    contacts = tilted_pair(1)
    result = ferrari_canny(contacts, [0, 0, 0], SCALE, norm="L1", edges=50, method="qhull")
    assert result.shrink == 0.0 and result.status == "optimal"
    assert result.value == pytest.approx(closed_form_polyhedral(contacts, "L1", 50), rel=1e-12)


def test_inward_moved_points_stay_inside_the_hull():
    """Every moved point is a convex combination of the origin and an original point."""
    contacts = tilted_pair(2)
    points = np.concatenate([np.zeros((1, 6))]
                            + linearized_wrenches(contacts, np.zeros(3), SCALE, 20))
    original = ConvexHull(points)
    for shrink in polyhedral._SHRINKS:
        factors = np.random.default_rng(polyhedral._SHRINK_SEED).random(len(points))
        moved = points * (1.0 - shrink * factors)[:, None]
        inside = moved @ original.equations[:, :6].T + original.equations[:, 6]
        assert inside.max() <= 1e-15


class FailingHull:
    """scipy's ConvexHull, raising QhullError on the first ``failures`` calls."""

    def __init__(self, failures):
        self.failures = failures
        self.calls = 0

    def __call__(self, points, *args, **kwargs):
        self.calls += 1
        if self.calls <= self.failures:
            raise QhullError("QH6271 qhull topology error (simulated)")
        return ConvexHull(points, *args, **kwargs)


def test_linf_retry_keeps_the_value_a_lower_bound(monkeypatch):
    """Linf's final hull failing once (as at 50 edges, which takes seconds) is retried."""
    contacts = tilted_pair(1)
    plain = ferrari_canny(contacts, [0, 0, 0], SCALE, norm="Linf", edges=12, method="qhull")
    reference = closed_form_polyhedral(contacts, "Linf", 12)
    assert plain.shrink == 0.0 and plain.value == pytest.approx(reference, rel=1e-12)
    # The pruning hull after the first contact is flat and fails anyway; fail the final one.
    original = polyhedral.inscribed_hull

    def failing_first(points):
        monkeypatch.setattr(polyhedral, "ConvexHull", FailingHull(1))
        return original(points)

    monkeypatch.setattr(polyhedral, "inscribed_hull", failing_first)
    retried = ferrari_canny(contacts, [0, 0, 0], SCALE, norm="Linf", edges=12, method="qhull")
    assert retried.status == "optimal" and retried.shrink == polyhedral._SHRINKS[0]
    assert reference * (1 - retried.shrink) <= retried.value <= reference * (1 + 1e-12)


def test_a_hull_that_cannot_be_built_says_so(monkeypatch):
    monkeypatch.setattr(polyhedral, "ConvexHull", FailingHull(10**6))
    result = ferrari_canny(tilted_pair(1), [0, 0, 0], SCALE, edges=8, method="qhull")
    assert result.status == "hull_failed" and np.isnan(result.value) and result.facets == 0
    assert inscribed_hull(np.eye(7, 6))[0] is None


def test_flat_polytopes_are_not_force_closure_without_qhull(monkeypatch):
    """Rank below six is the verdict itself; qhull is not asked (it would fail: QH6154)."""
    monkeypatch.setattr(polyhedral, "ConvexHull", FailingHull(10**6))
    for contacts in (squeeze(model="hard"), squeeze(model="frictionless"),
                     [Contact([0.04, 0, 0], [-1, 0, 0], 0.5, 0.01)]):
        for norm in ("L1", "Linf"):
            result = ferrari_canny(contacts, [0, 0, 0], SCALE, norm=norm, edges=8)
            assert result.status == "not_force_closure" and result.value == 0.0


@pytest.mark.slow
def test_linf_at_50_edges_is_force_closure():
    """The issue's Linf case (2601 points; qhull fails on them as given): about 10 s."""
    contacts = tilted_pair(1)
    result = ferrari_canny(contacts, [0, 0, 0], SCALE, norm="Linf", edges=50, method="qhull")
    reference = closed_form_polyhedral(contacts, "Linf", 50)
    assert result.status == "optimal" and result.shrink > 0
    assert reference * (1 - 2 * result.shrink) <= result.value <= reference * (1 + 1e-12)


def test_unknown_values_rank_last_and_print_as_a_dash(capsys):
    """A NaN quality (hull_failed, or a solver error) is null in the plan JSON; the ranking
    puts it below every known value and ``softgrasp plan`` prints ``-`` for it."""
    from types import SimpleNamespace

    from softgrasp.cli import _print_plan
    from softgrasp.planner.score import ranking_key

    def candidate(index, epsilon, epsilon_fc):
        quality = SimpleNamespace(epsilon=SimpleNamespace(value=epsilon),
                                  epsilon_fc=SimpleNamespace(value=epsilon_fc))
        return SimpleNamespace(index=index, quality=quality)

    for order in ([0, 1, 2], [2, 1, 0], [1, 0, 2]):
        pool = [candidate(0, 0.1, np.nan), candidate(1, 0.1, 0.05), candidate(2, 0.1, 0.02)]
        ranked = sorted((pool[i] for i in order), key=ranking_key)
        assert [c.index for c in ranked] == [1, 2, 0]
    entry = {"rank": 1, "index": 0, "segment_id": 3, "surface": "ellipsoid",
             "approach": [0, 0, -1], "closing": [0, 1, 0], "opening": 60.0,
             "quality": {"epsilon": 0.1, "epsilon_ciocarlie": 0.09, "epsilon_fc": None,
                         "min_grip_force": 4.2}}
    _print_plan({"source": "test", "message": "1 ok", "units": "mm", "candidates": [entry],
                 "object": {"torque_scale": 50.0}}, top=1)
    row = capsys.readouterr().out.splitlines()[-1]
    assert row.split()[4:7] == ["0.1000", "0.0900", "-"]
