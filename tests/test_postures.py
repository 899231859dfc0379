"""Candidate postures of Sec. V on synthetic ellipsoid and cylinder regions."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from softgrasp.postures import generate_postures, postures_for_segment

ROTATION = Rotation.from_euler("zyx", [30, -20, 55], degrees=True).as_matrix()
AXES = ROTATION.T  # rows: a right-handed frame
CENTER = np.array([0.3, -0.1, 0.05])


def region(kind, semi, extent, sid=0):
    return SimpleNamespace(id=sid, type=kind, center=CENTER, axes=AXES,
                           semi_axes=np.asarray(semi, dtype=float),
                           extent=np.asarray(extent, dtype=float))


def direction_index(v):
    """(axis index, sign) of a vector along one of AXES."""
    dots = AXES @ v
    i = int(np.argmax(np.abs(dots)))
    assert abs(abs(dots[i]) - 1) < 1e-12
    return i, int(np.sign(dots[i]))


def test_ellipsoid_has_6_approaches_times_4_closings_at_the_centre():
    semi = [0.010, 0.020, 0.030]
    postures = postures_for_segment(region("ellipsoid", semi, [0.02, 0.04, 0.06]),
                                    pad_swaps=True)
    assert len(postures) == 24
    approaches = [direction_index(p.approach) for p in postures]
    assert sorted(set(approaches)) == [(i, s) for i in range(3) for s in (-1, 1)]
    assert all(approaches.count(a) == 4 for a in set(approaches))
    for start in range(0, 24, 4):
        group = postures[start:start + 4]
        a = group[0].approach
        closings = [direction_index(p.closing) for p in group]
        # The four 90-degree turns of the closing direction about the approach.
        assert len(set(closings)) == 4
        assert all(i != direction_index(a)[0] for i, _ in closings)
        for p, q in zip(group, group[1:], strict=False):
            assert np.allclose(q.closing, np.cross(a, p.closing), atol=1e-12)
        for p in group:
            assert np.allclose(p.position, CENTER)
            assert p.half_width == pytest.approx(semi[direction_index(p.closing)[0]])
            assert abs(p.approach @ p.closing) < 1e-12


def test_ellipsoid_curvatures_are_those_of_the_closing_axis_tip():
    semi = np.array([0.010, 0.020, 0.030])
    for p in postures_for_segment(region("ellipsoid", semi, [0.02, 0.04, 0.06])):
        j = direction_index(p.closing)[0]
        k = direction_index(p.across)[0]
        i = direction_index(p.approach)[0]
        assert p.curvatures[0] == pytest.approx(semi[j] / semi[k] ** 2)
        assert p.curvatures[1] == pytest.approx(semi[j] / semi[i] ** 2)


def test_cylinder_has_4_approaches_2_closings_3_heights():
    length = 0.12
    semi = [0.015, 0.025, np.nan]
    postures = postures_for_segment(region("elliptic_cylinder", semi, [0.03, 0.05, length]),
                                    pad_swaps=True)
    assert len(postures) == 24
    approaches = [direction_index(p.approach) for p in postures]
    assert sorted(set(approaches)) == [(0, -1), (0, 1), (1, -1), (1, 1)]
    assert all(approaches.count(a) == 6 for a in set(approaches))
    for p in postures:
        i = direction_index(p.approach)[0]
        j, _ = direction_index(p.closing)
        assert j == 1 - i  # the other cross-section axis
        assert p.half_width == pytest.approx(semi[j])
        assert np.allclose(p.position, CENTER + p.height * AXES[2])
        assert p.curvatures[0] == 0.0  # along the generatrix (the pad's width)
        assert p.curvatures[1] == pytest.approx(semi[j] / semi[i] ** 2)
    heights = sorted({round(p.height, 12) for p in postures})
    assert heights == pytest.approx([-length / 4, 0.0, length / 4])
    for start in range(0, 24, 6):  # per approach: closing +c, -c
        closings = [postures[start + m].closing for m in (0, 3)]
        assert np.allclose(closings[0], -closings[1])


def test_other_region_types_give_no_postures_and_regions_are_concatenated():
    assert postures_for_segment(region("plane", [np.nan] * 3, [0.1, 0.1, 0.0])) == []
    assert postures_for_segment(region("hyperboloid_of_one_sheet", [1, 1, 1], [1, 1, 1])) == []
    both = generate_postures([region("ellipsoid", [.01, .02, .03], [1, 1, 1], sid=3),
                              region("plane", [np.nan] * 3, [1, 1, 0], sid=4),
                              region("elliptic_cylinder", [.01, .02, np.nan], [1, 1, 1],
                                     sid=5)])
    assert [p.segment_id for p in both] == [3] * 12 + [5] * 12


@pytest.mark.parametrize("kind, semi", [("ellipsoid", [.01, .02, .03]),
                                        ("elliptic_cylinder", [.01, .02, np.nan])])
def test_by_default_each_physical_grasp_once(kind, semi):
    """The paper's 24 are 12 grasps twice over: reversing the closing direction only swaps
    the identical fingers."""
    twins = postures_for_segment(region(kind, semi, [0.02, 0.04, 0.06]), pad_swaps=True)
    distinct = postures_for_segment(region(kind, semi, [0.02, 0.04, 0.06]))
    assert len(distinct) == 12

    def key(p):
        closing = p.closing if p.closing[np.argmax(np.abs(p.closing))] > 0 else -p.closing
        return (*np.round(p.approach, 9), *np.round(closing, 9), round(p.height, 9))

    assert len({key(p) for p in distinct}) == 12
    assert {key(p) for p in twins} == {key(p) for p in distinct}
