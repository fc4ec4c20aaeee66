"""The pymunk world of PushT: a walled table, a velocity-servoed round pusher and the T block."""

from __future__ import annotations

import atexit
import math
import weakref

import pymunk

from rc_envs.pusht import geometry

TABLE = 512.0  # side of the table (PushT's units)
WALL_LO, WALL_HI, WALL_RADIUS = 5.0, 506.0, 2.0  # PushT's wall segments
PUSHER_RADIUS = 15.0
BLOCK_MASS = 1.0
# Moment of inertia of the uniform T about its centroid (the origin of its vertices).
BLOCK_MOMENT = sum(
    pymunk.moment_for_poly(BLOCK_MASS * abs(geometry.polygon_area(p)) / geometry.AREA, p)
    for p in geometry.PARTS
)
PUSHER_MASS = 1.0
# The servo's force limit: ample to move pusher and block at full speed within one substep,
# finite so that the walls (hard contacts) always win and a squeezed block cannot be forced through.
SERVO_FORCE = 1.0e5
PUSHER_FRICTION, BLOCK_FRICTION, WALL_FRICTION = 1.0, 0.5, 0.5


class PushWorld:
    """One episode's pymunk space, built afresh so that every episode replays bit for bit.

    Damping 0, as in PushT, removes all velocity before each substep's constraints are solved, so
    the block moves only while it is pushed (quasi-static pushing). The pusher is a dynamic disc
    that does not rotate; a ``PivotJoint`` with ``max_bias = 0`` to a kinematic control body makes
    it track the commanded velocity with a bounded force, so it stops at walls. Fresh chipmunk
    spaces are deterministic: same start, same commands, same floats.
    """

    def __init__(self, pusher: tuple[float, float], block: tuple[float, float, float]) -> None:
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = 0.0
        lo, hi = WALL_LO, WALL_HI
        for a, b in (
            ((lo, lo), (hi, lo)),
            ((hi, lo), (hi, hi)),
            ((hi, hi), (lo, hi)),
            ((lo, hi), (lo, lo)),
        ):
            wall = pymunk.Segment(space.static_body, a, b, WALL_RADIUS)
            wall.friction = WALL_FRICTION
            space.add(wall)

        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position = pusher
        self.pusher = pymunk.Body(PUSHER_MASS, math.inf)
        self.pusher.position = pusher
        disc = pymunk.Circle(self.pusher, PUSHER_RADIUS)
        disc.friction = PUSHER_FRICTION
        servo = pymunk.PivotJoint(self.control, self.pusher, (0.0, 0.0), (0.0, 0.0))
        servo.max_bias = 0.0  # a pure velocity constraint: no drift back to the control body
        servo.max_force = SERVO_FORCE

        self.block = pymunk.Body(BLOCK_MASS, BLOCK_MOMENT)
        self.block.position = block[:2]
        self.block.angle = block[2]
        parts = [pymunk.Poly(self.block, p) for p in geometry.PARTS]
        for part in parts:
            part.friction = BLOCK_FRICTION
        space.add(self.control, self.pusher, disc, servo, self.block, *parts)
        self.space = space
        _OPEN.add(self)

    def close(self) -> None:
        """Free the pymunk objects now (the world cannot step afterwards)."""
        self.space = self.control = self.pusher = self.block = None
        _OPEN.discard(self)

    def step(self, velocity: tuple[float, float], dt: float, n_substeps: int) -> None:
        """Command the pusher's velocity and advance ``n_substeps`` physics steps of ``dt``."""
        self.control.velocity = velocity
        for _ in range(n_substeps):
            self.space.step(dt)

    @property
    def pusher_state(self) -> tuple[float, float, float, float]:
        """Pusher ``(x, y, vx, vy)``."""
        (x, y), (vx, vy) = self.pusher.position, self.pusher.velocity
        return x, y, vx, vy

    @property
    def block_pose(self) -> tuple[float, float, float]:
        """Block ``(x, y, theta)`` of its centroid frame (theta unwrapped, as simulated)."""
        x, y = self.block.position
        return x, y, self.block.angle


_OPEN: weakref.WeakSet[PushWorld] = weakref.WeakSet()


@atexit.register
def _close_open_worlds() -> None:
    # pymunk frees its C objects in callbacks that need pymunk's module globals; a world still
    # alive when the interpreter clears them prints "Exception ignored ... spacefree" (pymunk#270).
    for world in list(_OPEN):
        world.close()
