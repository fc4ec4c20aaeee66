"""The MuJoCo model of the robot world, built once with ``mujoco.MjSpec`` and re-filled per map.

The model has a floor, a round robot on planar joints (slide x, slide y, hinge yaw) driven by
velocity actuators, and fixed pools of box/cylinder geoms for walls and static obstacles plus mocap
bodies for moving obstacles. A new map writes positions and sizes into the pools (unused entries are
hidden below the floor with collisions off), so a reset never recompiles and a renderer built once
keeps working.

Because geoms move and resize at run time, the model disables the compile-time midphase (its body
bounding-volume hierarchy would go stale), and ``load`` keeps ``geom_rbound``/``geom_aabb`` current.

Collisions: the robot geom collides with walls and obstacles (contype/conaffinity bits 1/2), nothing
else collides with anything. Contact *forces* are not simulated: an episode ends at the first
contact, so physics substeps only integrate the actuated velocities (contacts off), and ``step``
then runs ``mj_kinematics`` + ``mj_collision`` once on the final state to find MuJoCo contacts.
"""

from __future__ import annotations

import mujoco
import numpy as np

from rc_envs.robot.maps import MAX_MOVING, MAX_STATIC, MAX_WALLS, Layout

WALL_HEIGHT = 0.5
OBSTACLE_HEIGHT = 0.6
ROBOT_HALF_HEIGHT = 0.1
ROBOT_Z = 0.15  # height of the robot body frame, also the lidar's height
HIDDEN_Z = -5.0
VISIBLE_GROUP, FLOOR_GROUP, ROBOT_GROUP, HIDDEN_GROUP = 0, 1, 2, 3

_BOX = mujoco.mjtGeom.mjGEOM_BOX
_CYL = mujoco.mjtGeom.mjGEOM_CYLINDER
_NO_CONTACT = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)


class RobotWorld:
    """The compiled model, its data, and the ids the environment needs.

    Args:
        size: side of the square map (m); sets the floor and the top-down camera.
        robot_radius: radius of the robot's cylinder (m).
        timestep: physics timestep (s); a control step runs ``n_substeps`` of them.
    """

    def __init__(self, size: float, robot_radius: float = 0.25, timestep: float = 0.01) -> None:
        self.size = float(size)
        self.robot_radius = float(robot_radius)
        spec = mujoco.MjSpec()
        spec.modelname = "mobile_robot"
        spec.option.timestep = timestep
        spec.option.gravity = [0.0, 0.0, 0.0]
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
        spec.visual.global_.offwidth = 1024
        spec.visual.global_.offheight = 1024
        spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
        spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
        spec.visual.headlight.specular = [0.0, 0.0, 0.0]
        world = spec.worldbody
        half = self.size / 2.0
        world.add_light(
            pos=[half, half, 10.0],
            dir=[0.0, 0.0, -1.0],
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        )
        world.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[half, half, 0.1],
            pos=[half, half, 0.0],
            rgba=[0.93, 0.93, 0.9, 1.0],
            group=FLOOR_GROUP,
            contype=0,
            conaffinity=0,
        )
        world.add_camera(
            name="top",
            pos=[half, half, 2.0 * self.size],
            quat=[1.0, 0.0, 0.0, 0.0],
            proj=mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC,
            fovy=self.size * 1.02,
        )

        def pool(prefix: str, n: int, gtype: mujoco.mjtGeom, rgba: list[float]) -> list[str]:
            names = [f"{prefix}{i}" for i in range(n)]
            for name in names:
                world.add_geom(
                    name=name,
                    type=gtype,
                    size=[0.1, 0.1, 0.1],
                    pos=[0, 0, HIDDEN_Z],
                    rgba=rgba,
                    group=HIDDEN_GROUP,
                    contype=0,
                    conaffinity=0,
                )
            return names

        walls = pool("wall", MAX_WALLS, _BOX, [0.35, 0.35, 0.4, 1.0])
        boxes = pool("box", MAX_STATIC, _BOX, [0.8, 0.55, 0.25, 1.0])
        cyls = pool("cyl", MAX_STATIC, _CYL, [0.8, 0.55, 0.25, 1.0])
        movers = []
        for i in range(MAX_MOVING):
            body = world.add_body(name=f"mover{i}", mocap=True, pos=[0.0, 0.0, HIDDEN_Z])
            body.add_geom(
                name=f"mover{i}",
                type=_CYL,
                size=[0.1, 0.1, 0.0],
                pos=[0.0, 0.0, OBSTACLE_HEIGHT / 2],
                rgba=[0.85, 0.2, 0.3, 1.0],
                group=HIDDEN_GROUP,
                contype=0,
                conaffinity=0,
            )
            movers.append(f"mover{i}")

        robot = world.add_body(name="robot", pos=[0.0, 0.0, ROBOT_Z])
        robot.add_joint(name="x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
        robot.add_joint(name="y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 1.0, 0.0])
        robot.add_joint(name="yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0])
        robot.add_geom(
            name="robot",
            type=_CYL,
            size=[self.robot_radius, ROBOT_HALF_HEIGHT, 0.0],
            mass=10.0,
            rgba=[0.15, 0.35, 0.85, 1.0],
            group=ROBOT_GROUP,
            contype=1,
            conaffinity=2,
        )
        robot.add_geom(
            name="heading",
            type=_BOX,
            pos=[0.6 * self.robot_radius, 0.0, 0.11],
            size=[0.4 * self.robot_radius, 0.05, 0.01],
            mass=0.01,
            rgba=[1.0, 1.0, 1.0, 1.0],
            group=ROBOT_GROUP,
            contype=0,
            conaffinity=0,
        )
        # Velocity servos on the planar joints; kv over mass gives a ~10 ms time constant.
        for joint, kv in (("x", 1000.0), ("y", 1000.0), ("yaw", 30.0)):
            act = spec.add_actuator(name=joint, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_velocity(kv=kv)

        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model

        def gid(name: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)

        self.wall_ids = np.array([gid(n) for n in walls])
        self.box_ids = np.array([gid(n) for n in boxes])
        self.cyl_ids = np.array([gid(n) for n in cyls])
        self.mover_geom_ids = np.array([gid(n) for n in movers])
        self.mover_mocap_ids = np.array(
            [m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)] for n in movers]
        )
        self.robot_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot")
        # The broadphase filters whole bodies by the OR of their geoms' bits, fixed at compile time
        # while every pool geom was still switched off: switch the pools' bodies on.
        for body in {0, *m.geom_bodyid[self.mover_geom_ids].tolist()}:
            m.body_contype[body] = 2
            m.body_conaffinity[body] = 1

    def load(self, layout: Layout) -> None:
        """Write ``layout``'s walls and obstacles into the pools and put the robot at its start."""
        m, d = self.model, self.data
        if not np.isclose(layout.size, self.size):
            raise ValueError(f"layout size {layout.size} differs from the model's {self.size}")
        boxes = layout.boxes
        for name, rows, cap in (
            ("walls", layout.walls, MAX_WALLS),
            ("boxes", boxes, MAX_STATIC),
            ("cylinders", layout.cylinders, MAX_STATIC),
            ("movers", layout.movers, MAX_MOVING),
        ):
            if len(rows) > cap:
                raise ValueError(f"{len(rows)} {name} exceed the model capacity {cap}")
        self._fill_boxes(self.wall_ids, layout.walls, WALL_HEIGHT)
        self._fill_boxes(self.box_ids, boxes, OBSTACLE_HEIGHT)
        cyl = layout.cylinders
        self._fill_cylinders(self.cyl_ids, cyl[:, :2], cyl[:, 2], OBSTACLE_HEIGHT / 2, True)
        mov = layout.movers
        self._fill_cylinders(
            self.mover_geom_ids, np.zeros((len(mov), 2)), mov[:, 4], OBSTACLE_HEIGHT / 2, False
        )
        mujoco.mj_resetData(m, d)
        d.mocap_pos[:, 2] = HIDDEN_Z
        d.mocap_pos[self.mover_mocap_ids[: len(mov)], 2] = 0.0
        d.qpos[:] = (layout.start[0], layout.start[1], layout.start_yaw)

    def _fill_boxes(self, ids: np.ndarray, rects: np.ndarray, height: float) -> None:
        m, n = self.model, len(rects)
        used, unused = ids[:n], ids[n:]
        m.geom_pos[used, 0:2] = rects[:, 0:2]
        m.geom_pos[used, 2] = height / 2
        m.geom_size[used, 0:2] = rects[:, 2:4]
        m.geom_size[used, 2] = height / 2
        m.geom_aabb[used, 0:3] = 0.0
        m.geom_aabb[used, 3:6] = m.geom_size[used]
        m.geom_rbound[used] = np.linalg.norm(m.geom_size[used], axis=1)
        self._visible(used, unused)

    def _fill_cylinders(
        self, ids: np.ndarray, xy: np.ndarray, radius: np.ndarray, half: float, set_pos: bool
    ) -> None:
        m, n = self.model, len(radius)
        used, unused = ids[:n], ids[n:]
        if set_pos:
            m.geom_pos[used, 0:2] = xy
            m.geom_pos[used, 2] = half
        m.geom_size[used, 0] = radius
        m.geom_size[used, 1] = half
        m.geom_aabb[used, 0:3] = 0.0
        m.geom_aabb[used, 3] = radius
        m.geom_aabb[used, 4] = radius
        m.geom_aabb[used, 5] = half
        m.geom_rbound[used] = np.hypot(radius, half)
        self._visible(used, unused)

    def _visible(self, used: np.ndarray, unused: np.ndarray) -> None:
        m = self.model
        m.geom_group[used] = VISIBLE_GROUP
        m.geom_contype[used] = 2
        m.geom_conaffinity[used] = 1
        m.geom_group[unused] = HIDDEN_GROUP
        m.geom_contype[unused] = 0
        m.geom_conaffinity[unused] = 0
        if unused.size and self.model.body_mocapid[self.model.geom_bodyid[unused[0]]] < 0:
            m.geom_pos[unused, 2] = HIDDEN_Z

    def set_movers(self, xy: np.ndarray) -> None:
        """Place the moving obstacles (``(n, 2)``, the first ``n`` movers)."""
        self.data.mocap_pos[self.mover_mocap_ids[: len(xy)], 0:2] = xy

    def forward(self) -> None:
        """Recompute kinematics (and contacts) of the current state."""
        mujoco.mj_forward(self.model, self.data)

    def step(self, velocity: np.ndarray, n_substeps: int) -> bool:
        """Drive with world-frame velocity ``(vx, vy, omega)`` for ``n_substeps`` physics steps.

        Returns whether the robot touches a wall or obstacle at the end. Kinematics are current
        afterwards (rays cast next see the new poses; mujoco#15).
        """
        m, d = self.model, self.data
        d.ctrl[:] = velocity
        d.qvel[:] = velocity  # the servos hold the commanded velocity exactly
        m.opt.disableflags |= _NO_CONTACT
        mujoco.mj_step(m, d, n_substeps)
        m.opt.disableflags &= ~_NO_CONTACT
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        return d.ncon > 0

    def in_contact(self) -> bool:
        """Whether the robot touches anything in the current (kinematically up-to-date) state."""
        mujoco.mj_collision(self.model, self.data)
        return self.data.ncon > 0
