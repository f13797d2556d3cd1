"""Arenas for the FMAV tasks: the vehicle's scene with task sensors and obstacles, built with ``dm_control.mjcf``.

The root MJCF is the vehicle's own scene (``models/scene.xml`` including ``models/fmav.xml``), so the
vehicle's bodies, joints and actuators keep their plain names (the root entity's elements carry no
``prefix/``) and :class:`~fmav_mujoco.sim.Simulator` finds them in the compiled composer model. The
vehicle's ``<custom>`` parameters are dropped from this copy: dm-control's MJCF parser reserves ``/``
for scoping, and the parameters come from the vehicle's own compiled :class:`~fmav_mujoco.vehicles.VehicleSpec`
(the single source of truth) instead.

Added to every arena (none of it changes the vehicle's mass properties):

* ``haltere``: a ``gyro`` at the ``imu`` site with a MuJoCo sensor ``delay`` (history ring buffer);
* ``compass``: a ``magnetometer`` at the ``imu`` site;
* ``envelope``: a massless, non-colliding sphere around the vehicle's centre whose radius is the
  wing tip's reach (half-span), used to detect wing contact with obstacles (wings have no collision
  geometry);
* obstacles (group 0, so the task's ray fans see them): corridor wall segments, room walls with a
  doorway, pillars. Their poses are changed per episode through ``physics.bind(...)`` (no
  recompilation); sizes are fixed at build time.

Frames: world z up; the corridor runs along world +x; the room spans x in [0, room_length].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources

import numpy as np
from dm_control import composer, mjcf

__all__ = ["ArenaSpec", "FlightArena", "ARENA_KINDS"]

ARENA_KINDS = ("open", "corridor", "room")
OBSTACLE_GROUP = 0


@dataclass
class ArenaSpec:
    """Geometry of an arena (m, world frame).

    Attributes:
        kind: "open" (floor only), "corridor" or "room".
        corridor_length: length of the corridor along +x (starts at x = 0), m.
        corridor_segments: wall segments per side (each may sit at its own half-width), count.
        wall_height: height of the walls, m.
        room_length, room_width: inner size of the room, m (x in [0, length], y in [-width/2, width/2]).
        door_width: width of the doorway in the dividing wall at x = room_length / 2, m.
        n_pillars: cylindrical pillars in the room, count; pillar_radius: m.
    """

    kind: str = "open"
    corridor_length: float = 1.6
    corridor_segments: int = 8
    wall_height: float = 0.6
    room_length: float = 2.0
    room_width: float = 1.2
    door_width: float = 0.36
    n_pillars: int = 4
    pillar_radius: float = 0.03
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in ARENA_KINDS:
            raise ValueError(f"arena kind {self.kind!r}; available: {ARENA_KINDS}")


class FlightArena(composer.Entity):
    """The root entity: the vehicle's scene plus task sensors and obstacles.

    Args:
        spec: the :class:`ArenaSpec`.
        haltere_delay: transport delay of the haltere gyro, s (MuJoCo sensor ``delay``).
        physics_timestep: s, to size the sensor's history buffer.
        envelope_radius: radius of the wing-envelope sphere, m.
        vehicle_file: the vehicle's scene MJCF in ``fmav_mujoco.models`` (default ``scene.xml``).
    """

    def _build(self, spec: ArenaSpec, haltere_delay: float, physics_timestep: float, envelope_radius: float,
               vehicle_file: str = "scene.xml") -> None:
        path = str(resources.files("fmav_mujoco.models").joinpath(vehicle_file))
        model = mjcf.from_path(path, escape_separators=True)
        if model.custom is not None:
            for tag in ("numeric", "text", "tuple"):
                for el in list(model.custom.get_children(tag)):
                    el.remove()
        self._model = model
        self.spec = spec
        root = model.find("body", "fmav")
        if root is None:
            raise ValueError(f"{vehicle_file}: no body named 'fmav' to attach the task sensors to")
        imu = model.find("site", "imu")
        nsample = int(np.ceil(haltere_delay / physics_timestep)) + 2
        if haltere_delay > 0:
            model.sensor.add("gyro", name="haltere", site=imu, nsample=nsample, delay=haltere_delay)
        else:
            model.sensor.add("gyro", name="haltere", site=imu)
        model.sensor.add("magnetometer", name="compass", site=imu)
        self.envelope = root.add("geom", name="envelope", type="sphere", size=[envelope_radius], contype=0,
                                 conaffinity=0, group=5, density=0, rgba=[0, 0, 0, 0])
        self.obstacles: list = []
        self.walls_left: list = []
        self.walls_right: list = []
        self.pillars: list = []
        self.divider: list = []
        wb = model.worldbody
        mat = model.asset.add("material", name="obstacle", rgba=[0.55, 0.5, 0.45, 1])
        h = spec.wall_height
        if spec.kind == "corridor":
            seg = spec.corridor_length / spec.corridor_segments
            for i in range(spec.corridor_segments):
                x = (i + 0.5) * seg
                for side, lst in ((1, self.walls_left), (-1, self.walls_right)):
                    g = wb.add("geom", name=f"wall_{'left' if side > 0 else 'right'}_{i}", type="box",
                               size=[seg / 2, 0.005, h / 2], pos=[x, side * 0.2, h / 2], material=mat,
                               group=OBSTACLE_GROUP)
                    lst.append(g)
                    self.obstacles.append(g)
        elif spec.kind == "room":
            L, W = spec.room_length, spec.room_width
            t = 0.01
            for name, pos, size in (("room_wall_back", [-t, 0, h / 2], [t, W / 2 + 2 * t, h / 2]),
                                    ("room_wall_front", [L + t, 0, h / 2], [t, W / 2 + 2 * t, h / 2]),
                                    ("room_wall_left", [L / 2, W / 2 + t, h / 2], [L / 2 + 2 * t, t, h / 2]),
                                    ("room_wall_right", [L / 2, -W / 2 - t, h / 2], [L / 2 + 2 * t, t, h / 2])):
                self.obstacles.append(wb.add("geom", name=name, type="box", size=size, pos=pos, material=mat,
                                             group=OBSTACLE_GROUP))
            half = W / 2  # each divider half is a room-width long, so it covers the room for any door position
            for side in (1, -1):
                g = wb.add("geom", name=f"divider_{'left' if side > 0 else 'right'}", type="box",
                           size=[t, half, h / 2], pos=[L / 2, side * (spec.door_width / 2 + half), h / 2],
                           material=mat, group=OBSTACLE_GROUP)
                self.divider.append(g)
                self.obstacles.append(g)
            for i in range(spec.n_pillars):
                g = wb.add("geom", name=f"pillar_{i}", type="cylinder", size=[spec.pillar_radius, h / 2],
                           pos=[0.25 * L, 0, h / 2], material=mat, group=OBSTACLE_GROUP)
                self.pillars.append(g)
                self.obstacles.append(g)

    @property
    def mjcf_model(self):
        return self._model
