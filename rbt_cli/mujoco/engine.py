"""The MuJoCo engine (:class:`~rbt_cli.sim.engine.Engine`): the scene of a tabletop configuration
built with ``mujoco.MjSpec`` around the Panda of :mod:`rbt_cli.mujoco.model`, and what the world
senses, read from MuJoCo's own state and contacts.

The scene is the pybullet one's (:mod:`rbt_cli.sim.scene` gives the sizes): a floor, the table (its
top covering everything with a margin), the storage plate and the target markers, the containers (a
floor and four walls, one fixed body each), the regions (visual-only tinted rectangles) and a free
body per object (box or upright cylinder, its mass, friction 1). MuJoCo's model is fixed once
compiled, so every configured object has its body from the start: one not in the scene (``present:
false``, or removed) is parked out of sight below the floor, colliding with nothing and held against
gravity, until a spawn puts it back. A grasp is a weld equality from the hand to the object, one per
object made inactive in the model and switched on, at the pose the object has in the hand then, by
:meth:`MujocoEngine.weld`. MuJoCo lets nothing sleep here (every object is read every tick).

After each step the positions, contacts and velocities are those of the state the step reached
(``mj_fwdPosition``), as pybullet's are.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

# MuJoCo picks its OpenGL at import: headless EGL (Mesa's, no display or GPU needed) unless the
# environment says otherwise (MUJOCO_GL=osmesa, glfw)
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

from rbt_cli.mujoco import model
from rbt_cli.sim import panda, scene
from rbt_cli.sim.scene import Footprint, Scene
from rbt_cli.sim.world import SimError
from rbt_cli.tabletop import geometry
from rbt_cli.tabletop.config import TabletopConfig, TabletopObject
from rbt_cli.worlds.base import Quat, Vec3

#: MuJoCo's solver and integrator for the scene: implicit in the actuators' damping, so the stiff
#: position servos of the wrist stay stable at 240 Hz.
INTEGRATOR = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
FRICTION = (scene.OBJECT_FRICTION, 0.001, 0.0)  # sliding, torsional, rolling: pybullet's
#: Contacts twice as stiff as MuJoCo's default (time constant 0.02 s), critically damped: a released
#: object settles within a tick of 30 Hz, as in pybullet (with the default it rebounds off its support
#: for two more ticks, neither held nor placed); 0.01 s is still over two physics steps at 240 Hz.
CONTACT_SOLREF = (0.01, 1.0)
#: The largest picture (width, height) MuJoCo's offscreen buffer is made for.
MAX_IMAGE = (1920, 1440)
#: Where parked objects wait (m below the floor), each a metre apart along x.
PARK_DEPTH = 5.0


def _xyzw(q: Any) -> Quat:
    return (float(q[1]), float(q[2]), float(q[3]), float(q[0]))


TABLE, STORAGE = "scene table", "scene storage"


def _object(name: str) -> str:
    """The MuJoCo name of object ``name``'s body, free joint and grasp weld."""
    return f"object {name}"


def _container(name: str) -> str:
    return f"container {name}"


def _region(name: str) -> str:
    return f"region {name}"


def _marker(name: str) -> str:
    return f"marker {name}"


def _yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


class MujocoEngine:
    """One MuJoCo model and data holding the scene of ``config``, stepped at ``physics_hz``."""

    def __init__(self, config: TabletopConfig, physics_hz: float) -> None:
        self._config = config
        self._renderer: Any = None
        spec = model.load_spec()
        spec.option.timestep = 1.0 / physics_hz
        spec.option.integrator = INTEGRATOR
        spec.visual.global_.offwidth, spec.visual.global_.offheight = MAX_IMAGE
        spec.visual.global_.fovy = scene.FOV
        base = spec.body("panda_link0")
        base.pos = list(config.robot_base)
        self._origin: Vec3 = tuple(float(v) for v in config.robot_base)  # type: ignore[assignment]
        self._objects = list(config.objects)
        storage_area = self._build(spec)
        self.m = spec.compile()
        self.d = mujoco.MjData(self.m)
        m = self.m
        m.geom_solref[:] = CONTACT_SOLREF

        def ids(names: dict[str, str]) -> dict[str, int]:
            return {key: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body) for key, body in names.items()}

        robot = ids({name: name for name in ("panda_link0", panda.HAND_LINK_NAME, panda.GRASP_LINK_NAME,
                                              *panda.FINGER_LINK_NAMES)})  # fmt: skip
        objects = ids({o.name: _object(o.name) for o in self._objects})
        self.scene = Scene(
            plane=0,  # the floor is the world body's
            table=ids({"": TABLE})[""],
            storage=None if storage_area is None else ids({"": STORAGE})[""],
            robot=robot["panda_link0"],
            bodies={o.name: objects[o.name] for o in self._objects if o.present},
            markers=ids({o.name: _marker(o.name) for o in self._objects if o.target is not None}),
            table_area=Footprint(*scene.table_rect(config), config.table_height),
            storage_area=storage_area,
            containers={
                n: (b,) for n, b in ids({c.name: _container(c.name) for c in config.containers}).items()
            },
            regions=ids({name: _region(name) for name in config.regions}),
        )
        self.robot = robot["panda_link0"]
        self._robot_bodies = {
            b
            for b in range(m.nbody)
            if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b).startswith("panda_")
        }
        self.finger_links = (robot[panda.FINGER_LINK_NAMES[0]], robot[panda.FINGER_LINK_NAMES[1]])
        self._hand = robot[panda.HAND_LINK_NAME]
        self._grasp = robot[panda.GRASP_LINK_NAME]
        self._arm_q = [m.jnt_qposadr[m.joint(j).id] for j in model.ARM_JOINTS]
        self._arm_v = [m.jnt_dofadr[m.joint(j).id] for j in model.ARM_JOINTS]
        self._finger_q = [m.jnt_qposadr[m.joint(j).id] for j in model.FINGER_JOINTS]
        self._arm_act = [m.actuator(j).id for j in model.ARM_JOINTS]
        self._finger_act = [m.actuator(j).id for j in model.FINGER_JOINTS]
        self._free: dict[int, tuple[int, int]] = {}  # object body -> (qpos, qvel) address of its free joint
        self._geoms: dict[int, list[int]] = {}  # object body -> its geoms
        self._welds: dict[int, int] = {}  # object body -> its weld equality
        self._bodies = objects
        self._object_at = {objects[o.name]: o for o in self._objects}  # object body -> its object
        for o in self._objects:
            body = objects[o.name]
            joint = m.body_jntadr[body]
            self._free[body] = (int(m.jnt_qposadr[joint]), int(m.jnt_dofadr[joint]))
            self._geoms[body] = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body]
            self._welds[body] = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, _object(o.name))
        self._present = {objects[o.name] for o in self._objects if o.present}
        for i, o in enumerate(self._objects):
            body = objects[o.name]
            if o.present:
                self._set_pose(body, o.position, o.yaw)
            else:
                self._park(body, i)
        mujoco.mj_fwdPosition(m, self.d)

    # -- building ------------------------------------------------------------------------------------

    def _build(self, spec: Any) -> Footprint | None:
        """Add the scene's bodies to ``spec`` (named by :func:`_object` and its kin, so no object's
        name meets one of the Panda's); the storage plate's footprint, if there is one."""
        config = self._config
        top = config.table_height
        world = spec.worldbody

        def body(name: str) -> Any:
            return world.add_body(name=name)

        def box(
            parent: Any,
            half: Sequence[float],
            centre: Sequence[float],
            rgba: Sequence[float],
            *,
            collide: bool = True,
            yaw: float = 0.0,
        ) -> Any:
            return parent.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=list(half),
                pos=list(centre),
                quat=_yaw_quat(yaw),
                rgba=list(rgba),
                friction=list(FRICTION),
                contype=1 if collide else 0,
                conaffinity=1 if collide else 0,
            )

        floor = top - scene.TABLE_THICKNESS - scene.LEG_LENGTH
        world.add_geom(
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 0.05],
            pos=[0.0, 0.0, floor],
            rgba=[0.85, 0.85, 0.85, 1.0],
        )
        spec.worldbody.add_light(
            pos=[0.0, 0.0, top + 3.0], dir=[0.0, 0.0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
        )

        (x0, y0), (x1, y1) = scene.table_rect(config)
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        table = body(TABLE)
        box(
            table,
            ((x1 - x0) / 2, (y1 - y0) / 2, scene.TABLE_THICKNESS / 2),
            (cx, cy, top - scene.TABLE_THICKNESS / 2),
            scene.TABLE_RGBA,
        )
        leg_half = (0.03, 0.03, scene.LEG_LENGTH / 2)
        for lx in (x0 + 0.06, x1 - 0.06):
            for ly in (y0 + 0.06, y1 - 0.06):
                box(
                    table,
                    leg_half,
                    (lx, ly, top - scene.TABLE_THICKNESS - scene.LEG_LENGTH / 2),
                    scene.LEG_RGBA,
                    collide=False,
                )

        for i, (name, r) in enumerate(config.regions.items()):
            (rx0, ry0), (rx1, ry1) = r.low, r.high
            b = body(_region(name))
            half = (max((rx1 - rx0) / 2, 0.0005), max((ry1 - ry0) / 2, 0.0005), 0.0004)
            rgba = scene.REGION_RGBA[i % len(scene.REGION_RGBA)]
            box(b, half, ((rx0 + rx1) / 2, (ry0 + ry1) / 2, top + 0.0004), rgba, collide=False)

        plate = scene.storage_plate(config)
        storage_area: Footprint | None = None
        if plate is not None:
            storage_area, thickness = plate
            (sx0, sy0), (sx1, sy1) = storage_area.low, storage_area.high
            b = body(STORAGE)
            half_xy = ((sx1 - sx0) / 2, (sy1 - sy0) / 2)
            centre = ((sx0 + sx1) / 2, (sy0 + sy1) / 2)
            if thickness >= 0.002:
                box(b, (*half_xy, thickness / 2), (*centre, top + thickness / 2), scene.STORAGE_RGBA)
            else:
                box(b, (*half_xy, 0.0005), (*centre, top + 0.0005), scene.STORAGE_RGBA, collide=False)
        surface = storage_area.top if storage_area is not None else top
        for o in config.objects:
            if o.target is None:
                continue
            b = body(_marker(o.name))
            tx, ty, _ = o.target
            z = scene.marker_height(o, surface)
            if o.shape == "cylinder":
                b.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    size=[o.dims[0] * scene.MARKER_SCALE / 2, 0.0006],
                    pos=[tx, ty, z],
                    rgba=list(o.color),
                    contype=0,
                    conaffinity=0,
                )
            else:
                sx, sy, _ = o.dims
                box(
                    b,
                    (sx * scene.MARKER_SCALE / 2, sy * scene.MARKER_SCALE / 2, 0.0006),
                    (tx, ty, z),
                    o.color,
                    collide=False,
                    yaw=o.yaw,
                )

        for c in config.containers:
            b = body(_container(c.name))
            for part, middle in scene.container_parts(c, top):
                box(b, part, middle, c.color)

        for o in self._objects:
            b = body(_object(o.name))
            b.add_freejoint(name=_object(o.name))
            if o.shape == "cylinder":
                b.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    size=[o.dims[0] / 2, o.dims[2] / 2],
                    mass=o.mass,
                    rgba=list(o.color),
                    friction=list(FRICTION),
                )
            else:
                sx, sy, sz = o.dims
                b.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_BOX,
                    size=[sx / 2, sy / 2, sz / 2],
                    mass=o.mass,
                    rgba=list(o.color),
                    friction=list(FRICTION),
                )
            weld = spec.add_equality(
                name=_object(o.name),
                type=mujoco.mjtEq.mjEQ_WELD,
                name1=panda.HAND_LINK_NAME,
                name2=_object(o.name),
            )
            weld.objtype = mujoco.mjtObj.mjOBJ_BODY
            weld.active = False
        return storage_area

    @property
    def client(self) -> Any:
        return (self.m, self.d)

    def close(self) -> None:
        renderer, self._renderer = self._renderer, None
        if renderer is not None:
            renderer.close()

    # -- the arm (Joints) ----------------------------------------------------------------------------

    @property
    def origin(self) -> Vec3:
        return self._origin

    def reset_joints(self, arm: Sequence[float], fingers: float) -> None:
        d = self.d
        for adr, value in zip(self._arm_q, arm, strict=True):
            d.qpos[adr] = value
        for adr in self._finger_q:
            d.qpos[adr] = fingers
        d.qvel[:] = 0.0
        mujoco.mj_fwdPosition(self.m, d)

    def arm_positions(self) -> list[float]:
        return [float(self.d.qpos[a]) for a in self._arm_q]

    def arm_velocities(self) -> list[float]:
        return [float(self.d.qvel[a]) for a in self._arm_v]

    def finger_positions(self) -> tuple[float, float]:
        a, b = self._finger_q
        return float(self.d.qpos[a]), float(self.d.qpos[b])

    def grasp_pose(self) -> tuple[Vec3, Quat]:
        x, y, z = self.d.xpos[self._grasp]
        return (float(x), float(y), float(z)), _xyzw(self.d.xquat[self._grasp])

    def drive_arm(self, targets: Sequence[float]) -> None:
        for a, value in zip(self._arm_act, targets, strict=True):
            self.d.ctrl[a] = value

    def drive_fingers(self, target: float) -> None:
        for a in self._finger_act:
            self.d.ctrl[a] = target

    # -- the scene -----------------------------------------------------------------------------------

    def step(self, steps: int) -> None:
        m, d = self.m, self.d
        mujoco.mj_step(m, d, nstep=steps)
        mujoco.mj_fwdPosition(m, d)

    def pose(self, body: int) -> tuple[Vec3, Quat]:
        q, _ = self._free[body]
        p = self.d.qpos
        return (float(p[q]), float(p[q + 1]), float(p[q + 2])), _xyzw(p[q + 3 : q + 7])

    def velocity(self, body: int) -> tuple[Vec3, Vec3]:
        _, v = self._free[body]
        qvel = self.d.qvel
        # a free joint's angular velocity is in the body's frame: turned into the world's
        spin = self.d.xmat[body].reshape(3, 3) @ qvel[v + 3 : v + 6]
        return (float(qvel[v]), float(qvel[v + 1]), float(qvel[v + 2])), (
            float(spin[0]),
            float(spin[1]),
            float(spin[2]),
        )

    def _contacts(self) -> Iterator[tuple[int, int]]:
        """The bodies of each contact now, both ways round."""
        m, d = self.m, self.d
        bodyid = m.geom_bodyid
        for i in range(d.ncon):
            c = d.contact[i]
            a, b = int(bodyid[c.geom1]), int(bodyid[c.geom2])
            yield a, b
            yield b, a

    def robot_contacts(self) -> Mapping[int, set[int]]:
        touching: dict[int, set[int]] = {}
        robot = self._robot_bodies
        for a, b in self._contacts():
            if a in robot and b not in robot:
                touching.setdefault(b, set()).add(a)
        return touching

    def touching(self, body: int) -> Iterator[int]:
        robot = self._robot_bodies
        for a, b in self._contacts():
            if a == body:
                yield self.robot if b in robot else b

    def bottom(self, body: int) -> float:
        # an object is one box or cylinder at its body's origin: its lowest point is the tabletop's
        position, orientation = self.pose(body)
        return position[2] - geometry.vertical_half(self._object_at[body], orientation)

    def weld(self, body: int) -> int:
        m, d = self.m, self.d
        eq = self._welds[body]
        # the object's pose in the hand's frame, now
        hand_pos, hand_quat = d.xpos[self._hand], d.xquat[self._hand]
        inverse = np.zeros(4)
        mujoco.mju_negQuat(inverse, hand_quat)
        rel_pos = np.zeros(3)
        mujoco.mju_rotVecQuat(rel_pos, d.xpos[body] - hand_pos, inverse)
        rel_quat = np.zeros(4)
        mujoco.mju_mulQuat(rel_quat, inverse, d.xquat[body])
        m.eq_data[eq][0:3] = 0.0  # the anchor: the object's origin
        m.eq_data[eq][3:6] = rel_pos
        m.eq_data[eq][6:10] = rel_quat
        m.eq_data[eq][10] = 1.0  # torquescale
        d.eq_active[eq] = 1
        return eq

    def unweld(self, weld: int) -> None:
        self.d.eq_active[weld] = 0

    def spawn(self, o: TabletopObject, position: Vec3, yaw: float) -> int:
        body = self._bodies[o.name]
        for g in self._geoms[body]:
            self.m.geom_contype[g] = self.m.geom_conaffinity[g] = 1
        self.m.body_gravcomp[body] = 0.0
        self._present.add(body)
        self._set_pose(body, position, yaw)
        return body

    def remove(self, body: int) -> None:
        self._present.discard(body)
        index = [self._bodies[o.name] for o in self._objects].index(body)
        self._park(body, index)

    def put(self, body: int, position: Vec3, yaw: float) -> None:
        self._set_pose(body, position, yaw)

    def collide(self) -> None:
        mujoco.mj_fwdPosition(self.m, self.d)

    def near(self, margin: float, moving: Sequence[tuple[int, float]]) -> set[int]:
        return set(self._present)

    def around(self, body: int, margin: float) -> set[int]:
        return set(self._present)

    def sleep(self, body: int) -> None:
        return None

    def wake(self, body: int) -> None:
        return None

    def image(self, width: int, height: int) -> Any:
        """The scene from the snapshots' camera (:func:`rbt_cli.sim.scene.camera_pose`), rendered by
        MuJoCo offscreen (``MUJOCO_GL``, EGL by default)."""
        if width > MAX_IMAGE[0] or height > MAX_IMAGE[1]:
            raise ValueError(f"MuJoCo renders at most {MAX_IMAGE[0]}x{MAX_IMAGE[1]}, not {width}x{height}")
        renderer = self._renderer
        if renderer is None or (renderer.width, renderer.height) != (width, height):
            if renderer is not None:
                renderer.close()
            try:
                renderer = self._renderer = mujoco.Renderer(self.m, height, width)
            except Exception as e:  # no OpenGL of the kind MUJOCO_GL names: say which, and the ways out
                gl = os.environ.get("MUJOCO_GL", "")
                raise SimError(
                    f"MuJoCo cannot render here (MUJOCO_GL={gl!r}, chosen when mujoco was first imported): "
                    f"{e}; headless, set MUJOCO_GL=egl (Debian's libegl1) or osmesa (libosmesa6)"
                ) from None
        eye, target = scene.camera_pose(self._config, width / height)
        forward = np.subtract(target, eye)
        distance = float(np.linalg.norm(forward))
        camera = mujoco.MjvCamera()
        camera.lookat[:] = target
        camera.distance = distance
        camera.azimuth = math.degrees(math.atan2(forward[1], forward[0]))
        camera.elevation = math.degrees(math.asin(forward[2] / distance))
        renderer.update_scene(self.d, camera)
        return np.ascontiguousarray(renderer.render())

    # -- internals -----------------------------------------------------------------------------------

    def _set_pose(self, body: int, position: Sequence[float], yaw: float) -> None:
        q, v = self._free[body]
        self.d.qpos[q : q + 3] = position
        self.d.qpos[q + 3 : q + 7] = _yaw_quat(yaw)
        self.d.qvel[v : v + 6] = 0.0

    def _park(self, body: int, index: int) -> None:
        """Out of the scene: below the floor, colliding with nothing, held against gravity."""
        for g in self._geoms[body]:
            self.m.geom_contype[g] = self.m.geom_conaffinity[g] = 0
        self.m.body_gravcomp[body] = 1.0
        floor = self._config.table_height - scene.TABLE_THICKNESS - scene.LEG_LENGTH
        self._set_pose(body, (float(index), 0.0, floor - PARK_DEPTH), 0.0)
