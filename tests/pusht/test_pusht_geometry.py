"""The T's geometry: exact coverage against closed forms and a dense sample grid."""

import math

import numpy as np
import pytest

from rc_envs.pusht import geometry

TARGET = (256.0, 256.0, math.pi / 4)


def grid_coverage(block, target, h=1.0):
    """Coverage estimated on the centres of an ``h`` grid over the target T."""
    pts = []
    for part in geometry.PARTS:
        (x0, y0), (x1, y1) = part[0], part[2]
        xs = np.arange(x0 + h / 2, x1, h)
        ys = np.arange(y0 + h / 2, y1, h)
        pts += [(x, y) for x in xs for y in ys]
    world = geometry.to_world(target, pts)
    return np.mean([geometry.distance_to_t(block, p) == 0.0 for p in world])


def test_shape_constants():
    assert geometry.AREA == 6300.0
    assert sum(abs(geometry.polygon_area(p)) for p in geometry.PARTS) == 6300.0
    assert geometry.polygon_area(geometry.OUTLINE) == pytest.approx(6300.0)
    # The frame's origin is the centroid: the area-weighted part centres cancel.
    moment = sum(geometry.polygon_area(p) * sum(v[1] for v in p) / 4 for p in geometry.PARTS)
    assert moment == pytest.approx(0.0, abs=1e-9)
    corners = [v for p in geometry.PARTS for v in p]
    assert max(math.hypot(*v) for v in corners) == geometry.RADIUS


@pytest.mark.parametrize("d", [0.5, 3.0, 10.0, 29.0])
def test_coverage_of_shifts_along_the_axes(d):
    # Shifting along either T axis by d < 30 loses 120 d of the 6300 area.
    for theta in (0.0, 0.3, TARGET[2]):
        c, s = math.cos(theta), math.sin(theta)
        for dx, dy in ((d, 0.0), (0.0, d), (-d, 0.0), (0.0, -d)):
            block = (256.0 + c * dx - s * dy, 256.0 + s * dx + c * dy, theta)
            assert geometry.coverage(block, (256.0, 256.0, theta)) == pytest.approx(
                1.0 - 120.0 * d / 6300.0, abs=1e-12
            )


def test_coverage_identity_disjoint_and_half_turn():
    assert geometry.coverage(TARGET, TARGET) == pytest.approx(1.0, abs=1e-12)
    assert geometry.coverage((100.0, 100.0, 0.0), TARGET) == 0.0
    flipped = (TARGET[0], TARGET[1], TARGET[2] + math.pi)
    assert geometry.coverage(flipped, TARGET) == pytest.approx(
        grid_coverage(flipped, TARGET), abs=0.01
    )


def test_coverage_matches_a_dense_grid():
    rng = np.random.default_rng(0)
    for _ in range(12):
        block = (256.0 + rng.uniform(-50, 50), 256.0 + rng.uniform(-50, 50), rng.uniform(-3, 3))
        exact = geometry.coverage(block, TARGET)
        assert 0.0 <= exact <= 1.0
        assert exact == pytest.approx(grid_coverage(block, TARGET), abs=0.01)
        assert exact == pytest.approx(geometry.coverage(TARGET, block), abs=1e-9)  # symmetric


def test_distance_to_t():
    pose = (100.0, 200.0, math.pi / 2)  # stem points along -x
    assert geometry.distance_to_t(pose, (100.0, 200.0)) == 0.0
    tip = geometry.to_world(pose, [(0.0, 4 * geometry.SCALE - geometry.CENTROID_Y)])[0]
    assert tip[0] == pytest.approx(100.0 - (120.0 - geometry.CENTROID_Y))
    assert geometry.distance_to_t(pose, (tip[0] - 7.0, tip[1])) == pytest.approx(7.0)
    local = geometry.to_local(pose, geometry.to_world(pose, [(3.0, -4.0)])[0])
    assert local == pytest.approx((3.0, -4.0))


def test_clip_convex():
    square = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]
    shifted = [(1.0, 1.0), (3.0, 1.0), (3.0, 3.0), (1.0, 3.0)]
    assert geometry.polygon_area(geometry.clip_convex(square, shifted)) == pytest.approx(1.0)
    far = [(5.0, 5.0), (6.0, 5.0), (6.0, 6.0), (5.0, 6.0)]
    assert geometry.clip_convex(square, far) == []
