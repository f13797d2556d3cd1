"""The ``fmav`` domain: hover and manoeuvre tasks of the default flapping-wing MAV.

Every factory has the dm-control suite signature ``task(time_limit=..., random=None,
environment_kwargs=None, **task_kwargs)`` and returns a ``composer.Environment`` (see :mod:`.base`
for the integration, the action interfaces, the sensors and the termination rules). Lengths in the
rewards are in body lengths ``L`` (the wing length, 0.06 m for the default FMAV), times in wingbeats
``T`` (1/f), speeds in ``L/T``. ``tol`` below is ``dm_control.utils.rewards.tolerance`` (gaussian,
value 0.1 at the margin, unless named otherwise).

Tasks (rewards are products of the named factors; each factor from ``env.task.reward_terms()``):

* ``hover_still``: hold the nominal point and heading from a randomised start (1/4 L, 5 deg, 10 deg
  heading). pos = tol(|p - p*|, (0, L/4), margin 2 L); up = tol(tilt, (0, 5 deg), margin 85 deg);
  calm = (1 + tol(|omega|, margin 0.5 rad/T)) / 2; effort = (4 + tol(|a|/sqrt(n), margin 1,
  quadratic)) / 5. Inputs: ``target_body`` (p* - p in the body frame, m), ``landmark_body`` (unit
  vector of the target heading in the body frame).
* ``hover_gust``: hover_still with a disturbance every 8-16 wingbeats: a force impulse (0.1 m/s of
  velocity change), a torque impulse (1.5 rad/s of rate change), each spread over one wingbeat, or a
  wind step (0.1-0.3 m/s horizontal, held until the next wind event).
* ``step_position``: the target sits 1-2 L from the start along a random axis of the heading frame
  (lateral, vertical or fore-aft). pos margin = max(2 L, step); up; calm.
* ``yaw_turn``: a heading step of 30-90 deg (a saccade) while holding position. heading =
  tol(|psi - psi*|, (0, 5 deg), margin 90 deg); pos (margin 2 L); up.
* ``climb``: climb at v* = 0.1-0.25 m/s holding the vertical line of the start. vz = tol(v_z - v*,
  (-0.02, 0.02) L/T, margin 0.2 L/T); lateral = tol(horizontal distance, (0, L/4), margin 2 L); up.
  Inputs add ``command`` = [v*] (m/s); the target point rises at v*.
* ``forward_flight``: fly along world +x at v* = 0.15-0.4 m/s at height h* = 0.25-0.35 m. speed =
  tol(v_x - v*, (-0.05, 0.05) L/T, margin v*); side = tol(v_y, (-0.05, 0.05) L/T, margin 0.2 L/T);
  height = tol(z - h*, (-L/4, L/4), margin 2 L); up softened to (1 + up) / 2. Inputs: ``command``
  = [v*, h*], ``landmark_body``.
* ``corridor_centering``: fly through a 1.6 m tunnel along +x whose half-width changes per wall
  segment (2.5-4 L, drawn per episode), at v* = 0.2-0.3 m/s and h* = 0.25-0.35 m. speed; centring =
  tol(y - y_mid, (-L/4, L/4), margin = half-width - half-span); height; up softened. Success (discount
  1): the vehicle passes x = 1.5 m. Inputs: ``command``, ``landmark_body``; sensors add ``proximity``.
* ``room_obstacles``: a 2 m x 1.2 m room divided at x = 1 m by a wall with a 0.36 m doorway (position
  drawn per episode), 4 pillars drawn per episode (by default off the straight route by
  ``route_clearance`` = 5 cm beyond the wing envelope; negative: anywhere); reach a goal in the far
  half. reach = tol(|p -
  goal|, (0, L), margin = initial distance, linear); clear = (1 + tol(nearest ray distance, (3 L, inf),
  margin 2 L)) / 2; up softened. Success: within L of the goal. Input: ``waypoint_body`` (the next
  waypoint of the route: 0.15 m before the doorway, 0.15 m after it, the goal; body frame, m; a
  waypoint is passed within L of it, the door points also when crossed in x), ``landmark_body``.

Each task has a ``<task>_ci`` variant of 5 wingbeats (tag ``ci``) for the test suite.
"""

from __future__ import annotations

import inspect
import math
from collections import OrderedDict

import numpy as np
from dm_control import composer
from dm_control.composer.environment import ObservationPadding
from dm_control.utils import containers, rewards

from fmav_mujoco.sim import vehicle_inertia

from .arenas import ArenaSpec
from .base import FlightTask
from .environment import FlightEnvironment

SUITE = containers.TaggedTasks()

_CI_TIME = 0.2  # s: 5 wingbeats of the 25 Hz default vehicle


def _tol(x, lo, hi, margin, sigmoid="gaussian", value_at_margin=0.1) -> float:
    return float(rewards.tolerance(x, bounds=(lo, hi), margin=margin, sigmoid=sigmoid,
                                   value_at_margin=value_at_margin))


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def _polyline_distance(p: np.ndarray, points) -> float:
    """Horizontal distance (m) from p (2,) to the polyline through points (each (>= 2,))."""
    best = math.inf
    for a, b in zip(points[:-1], points[1:]):
        a, b = np.asarray(a[:2], float), np.asarray(b[:2], float)
        ab = b - a
        u = 0.0 if not ab.any() else float(np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(p - (a + u * ab))))
    return best


class _PointTask(FlightTask):
    """A task with a target point p*(t) (m, world frame) and a target heading psi* (rad)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._target0 = self.nominal_start()
        self._target_velocity = np.zeros(3)
        self._target_yaw = 0.0
        self._t0 = 0.0

    def target(self) -> np.ndarray:
        return self._target0 + self._target_velocity * (self._d.time - self._t0)

    def _task_inputs(self) -> dict:
        def target_body(physics):
            return self.to_body(self.target() - self._com)

        def landmark_body(physics):
            return self.to_body([math.cos(self._target_yaw), math.sin(self._target_yaw), 0.0])

        return {"target_body": target_body, "landmark_body": landmark_body}

    def position_error(self) -> float:
        return float(np.linalg.norm(self.position() - self.target()))

    def reference_distance(self) -> float:
        return float(np.linalg.norm(self._com - self.target()))


class HoverStill(_PointTask):
    """Hold the nominal point and heading (see the module docstring for the reward)."""

    def reward_terms(self, physics=None):
        L = self.length
        return OrderedDict(pos=_tol(self.position_error(), 0.0, 0.25 * L, 2 * L), up=self.upright(),
                           calm=self.calm(), effort=self.effort())


class HoverGust(HoverStill):
    """hover_still with force and torque impulses and wind steps.

    Args:
        gust_interval_wingbeats: (lo, hi) wingbeats between disturbances.
        first_gust_wingbeat: wingbeat of the first disturbance.
        impulse_speed: velocity change of a force impulse, m/s.
        impulse_rate: body-rate change of a torque impulse, rad/s.
        wind_range: (lo, hi) horizontal wind speed of a wind step, m/s.
        **kwargs: :class:`FlightTask` arguments.
    """

    def __init__(self, gust_interval_wingbeats=(8, 16), first_gust_wingbeat: int = 4, impulse_speed: float = 0.1,
                 impulse_rate: float = 1.5, wind_range=(0.1, 0.3), **kwargs) -> None:
        super().__init__(**kwargs)
        self.gust_interval = tuple(int(v) for v in gust_interval_wingbeats)
        if len(self.gust_interval) != 2 or not 1 <= self.gust_interval[0] <= self.gust_interval[1]:
            raise ValueError(f"gust_interval_wingbeats = {gust_interval_wingbeats!r} must be (lo, hi), 1 <= lo <= hi")
        self.first_gust = int(first_gust_wingbeat)
        self.impulse_speed = float(impulse_speed)
        self.impulse_rate = float(impulse_rate)
        self.wind_range = tuple(float(v) for v in wind_range)
        self._events: list = []

    def _initialize(self, physics, random_state):
        super()._initialize(physics, random_state)
        T = 1.0 / self.frequency
        events = []
        wb = self.first_gust
        for _ in range(64):
            kind = random_state.choice(["force", "torque", "wind"])
            direction = random_state.normal(size=3)
            if kind == "wind":
                direction[2] = 0.0
            direction /= max(np.linalg.norm(direction), 1e-12)
            events.append((wb * T, kind, direction, random_state.uniform(*self.wind_range)))
            wb += int(random_state.randint(self.gust_interval[0], self.gust_interval[1] + 1))
        self._events = events
        self._inertia = np.diag(vehicle_inertia(self.sim)).copy()
        self._mass = self.vehicle.total_mass

    def _before_control_step(self, physics, random_state):
        t = self._d.time
        T = 1.0 / self.frequency
        xfrc = self._d.xfrc_applied[self._root]
        xfrc[:] = 0.0
        for t0, kind, direction, speed in self._events:
            if t0 > t + 1e-9:
                break
            if kind == "wind":
                self.sim.wind_world[:] = speed * direction
            elif t < t0 + T - 1e-9:
                if kind == "force":
                    xfrc[0:3] = self._mass * self.impulse_speed / T * direction
                else:
                    R = self._xmat_root.reshape(3, 3)
                    xfrc[3:6] = R @ (self._inertia * self.impulse_rate / T * direction)


class StepPosition(_PointTask):
    """Move to a target 1-2 L away along a random heading-frame axis.

    Args:
        step_range_lengths: (lo, hi) step size, body lengths.
        **kwargs: :class:`FlightTask` arguments.
    """

    def __init__(self, step_range_lengths=(1.0, 2.0), **kwargs) -> None:
        super().__init__(**kwargs)
        self.step_range = tuple(float(v) for v in step_range_lengths)
        self._step = 1.0

    def _initialize(self, physics, random_state):
        start = self.nominal_start()
        yaw = 0.0
        self.reset_vehicle(random_state, start, yaw=yaw)
        axis = int(random_state.randint(3))
        sign = 1.0 if random_state.uniform() < 0.5 else -1.0
        size = random_state.uniform(*self.step_range) * self.length
        step = np.zeros(3)
        step[axis] = sign * size
        c, s = math.cos(yaw), math.sin(yaw)
        step[:2] = [c * step[0] - s * step[1], s * step[0] + c * step[1]]
        self._target0 = start + step
        self._step = size

    def reference_distance(self) -> float:
        return min(float(np.linalg.norm(self._com - self.target())),
                   float(np.linalg.norm(self._com - self.nominal_start())))

    def reward_terms(self, physics=None):
        L = self.length
        return OrderedDict(pos=_tol(self.position_error(), 0.0, 0.25 * L, max(2 * L, self._step)), up=self.upright(),
                           calm=self.calm())


class YawTurn(_PointTask):
    """A heading step (saccade) of 30-90 deg while holding position.

    Args:
        turn_range_deg: (lo, hi) heading change, deg (sign random).
        **kwargs: :class:`FlightTask` arguments.
    """

    def __init__(self, turn_range_deg=(30.0, 90.0), **kwargs) -> None:
        super().__init__(**kwargs)
        self.turn_range = tuple(float(v) for v in turn_range_deg)

    def _initialize(self, physics, random_state):
        yaw0 = random_state.uniform(-math.pi, math.pi)
        self.reset_vehicle(random_state, self.nominal_start(), yaw=yaw0, yaw_noise_deg=0.0)
        sign = 1.0 if random_state.uniform() < 0.5 else -1.0
        self._target_yaw = _wrap(yaw0 + sign * math.radians(random_state.uniform(*self.turn_range)))

    def reward_terms(self, physics=None):
        L = self.length
        err = abs(_wrap(self.heading() - self._target_yaw))
        return OrderedDict(heading=_tol(err, 0.0, math.radians(5.0), math.radians(90.0)),
                           pos=_tol(self.position_error(), 0.0, 0.25 * L, 2 * L), up=self.upright())


class Climb(_PointTask):
    """Climb at a commanded vertical speed, holding the start's vertical line.

    Args:
        speed_range: (lo, hi) climb speed, m/s.
        **kwargs: :class:`FlightTask` arguments.
    """

    def __init__(self, speed_range=(0.1, 0.25), **kwargs) -> None:
        super().__init__(**kwargs)
        self.speed_range = tuple(float(v) for v in speed_range)

    def _initialize(self, physics, random_state):
        self.reset_vehicle(random_state, self.nominal_start())
        self._target_velocity = np.array([0.0, 0.0, random_state.uniform(*self.speed_range)])
        self._t0 = self._d.time

    def _task_inputs(self) -> dict:
        out = super()._task_inputs()
        out["command"] = lambda physics: np.array([self._target_velocity[2]])
        return out

    def reward_terms(self, physics=None):
        L, LT = self.length, self.length * self.frequency
        p, v = self.position(), self.velocity()
        lateral = float(np.linalg.norm(p[:2] - self._target0[:2]))
        return OrderedDict(vz=_tol(v[2] - self._target_velocity[2], -0.02 * LT, 0.02 * LT, 0.2 * LT),
                           lateral=_tol(lateral, 0.0, 0.25 * L, 2 * L), up=self.upright())


class ForwardFlight(_PointTask):
    """Fly along world +x at a commanded speed and height.

    Args:
        speed_range: (lo, hi) target speed v*, m/s.
        height_range: (lo, hi) target height h*, m.
        **kwargs: :class:`FlightTask` arguments.
    """

    def __init__(self, speed_range=(0.15, 0.4), height_range=(0.25, 0.35), **kwargs) -> None:
        super().__init__(**kwargs)
        self.speed_range = tuple(float(v) for v in speed_range)
        self.height_range = tuple(float(v) for v in height_range)
        self._v = 0.2
        self._h = 0.3

    def _initialize(self, physics, random_state):
        self._v = random_state.uniform(*self.speed_range)
        self._h = random_state.uniform(*self.height_range)
        self.reset_vehicle(random_state, np.array([0.0, 0.0, self._h]))
        self._target0 = np.array([0.0, 0.0, self._h])
        self._target_velocity = np.array([self._v, 0.0, 0.0])
        self._t0 = self._d.time

    def _task_inputs(self) -> dict:
        out = super()._task_inputs()
        del out["target_body"]
        out["command"] = lambda physics: np.array([self._v, self._h])
        return out

    def reference_distance(self) -> float:
        c = self._com
        return float(math.hypot(c[1], c[2] - self._h)) + max(0.0, -c[0])

    def _speed_terms(self) -> "OrderedDict[str, float]":
        L, LT = self.length, self.length * self.frequency
        v, p = self.velocity(), self.position()
        return OrderedDict(speed=_tol(v[0] - self._v, -0.05 * LT, 0.05 * LT, self._v),
                           side=_tol(v[1], -0.05 * LT, 0.05 * LT, 0.2 * LT),
                           height=_tol(p[2] - self._h, -0.25 * L, 0.25 * L, 2 * L),
                           up=0.5 * (1.0 + self.upright()))

    def reward_terms(self, physics=None):
        return self._speed_terms()


class CorridorCentering(ForwardFlight):
    """Fly through a tunnel of varying width, centred (the seed's indoor flight).

    Args:
        half_width_range_lengths: (lo, hi) half-width of each wall segment, body lengths.
        speed_range: (lo, hi) target speed, m/s; height_range: (lo, hi) target height, m.
        **kwargs: :class:`FlightTask` arguments (the arena is fixed).
    """

    def __init__(self, half_width_range_lengths=(2.5, 4.0), speed_range=(0.2, 0.3), height_range=(0.25, 0.35),
                 **kwargs) -> None:
        if "arena" in kwargs:
            raise TypeError("corridor_centering builds its own arena; 'arena' is not a task kwarg here")
        super().__init__(speed_range=speed_range, height_range=height_range, arena=ArenaSpec(kind="corridor"),
                         **kwargs)
        self.half_width_range = tuple(float(v) for v in half_width_range_lengths)
        if self.half_width_range[0] * self.length <= self.half_span:
            raise ValueError(f"half_width_range_lengths {half_width_range_lengths!r}: the narrowest half-width must "
                             f"exceed the half-span {self.half_span / self.length:.2f} L")
        spec = self._arena.spec
        self._seg = spec.corridor_length / spec.corridor_segments
        self._centre = np.zeros(spec.corridor_segments)
        self._half = np.ones(spec.corridor_segments)
        self._end = spec.corridor_length - 0.1

    def _initialize(self, physics, random_state):
        n = len(self._centre)
        self._half[:] = random_state.uniform(*self.half_width_range, n) * self.length
        self._centre[:] = 0.0
        for i, (gl, gr) in enumerate(zip(self._arena.walls_left, self._arena.walls_right)):
            physics.bind(gl).pos[1] = self._centre[i] + self._half[i] + 0.005
            physics.bind(gr).pos[1] = self._centre[i] - self._half[i] - 0.005
        self._v = random_state.uniform(*self.speed_range)
        self._h = random_state.uniform(*self.height_range)
        margin = 0.5 * (self._half.min() - self.half_span)
        start = np.array([0.1, 0.0, self._h])
        self.reset_vehicle(random_state, start, position_noise=min(0.25 * self.length, 0.5 * margin))
        self._target0 = start
        self._target_velocity = np.array([self._v, 0.0, 0.0])
        self._t0 = self._d.time

    def _segment(self, x: float) -> int:
        return int(min(len(self._half) - 1, max(0, x // self._seg)))

    def reference_distance(self) -> float:
        c = self._com
        i = self._segment(c[0])
        return float(math.hypot(c[1] - self._centre[i], c[2] - self._h)) + max(0.0, -c[0])

    def succeeded(self) -> bool:
        return bool(self._com[0] > self._end)

    def reward_terms(self, physics=None):
        out = self._speed_terms()
        p = self.position()
        i = self._segment(p[0])
        margin = max(self._half[i] - self.half_span, 1e-3)
        out["centring"] = _tol(p[1] - self._centre[i], -0.25 * self.length, 0.25 * self.length, margin)
        del out["side"]
        return out


class RoomObstacles(_PointTask):
    """Reach a goal through a doorway in a room with pillars, without contact.

    Args:
        n_pillars: pillars in the room.
        door_approach: distance of the waypoints before and after the doorway from the wall, m.
        route_clearance: pillars keep at least this gap (m) between their surface and the wing
            envelope of a vehicle on the straight route (start, doorway, goal); negative: pillars
            anywhere (they may block the route, which then has to be flown around).
        **kwargs: :class:`FlightTask` arguments (the arena is fixed).
    """

    def __init__(self, n_pillars: int = 4, door_approach: float = 0.15, route_clearance: float = 0.05,
                 **kwargs) -> None:
        if "arena" in kwargs:
            raise TypeError("room_obstacles builds its own arena; 'arena' is not a task kwarg here")
        super().__init__(arena=ArenaSpec(kind="room", n_pillars=int(n_pillars)), **kwargs)
        self.approach = float(door_approach)
        self.route_clearance = float(route_clearance)
        self._goal = np.zeros(3)
        self._door = np.zeros(3)
        self._route: list = [self._target0]
        self._leg = 0
        self._d0 = 1.0

    def _initialize(self, physics, random_state):
        spec = self._arena.spec
        Lr, W, h = spec.room_length, spec.room_width, self.start_height
        door_y = random_state.uniform(-0.25, 0.25)
        for side, g in zip((1, -1), self._arena.divider):
            physics.bind(g).pos[1] = door_y + side * (spec.door_width / 2 + W / 2)
        start = np.array([0.3, random_state.uniform(-0.3, 0.3), h])
        goal = np.array([Lr - 0.3, random_state.uniform(-0.3, 0.3), h])
        door = np.array([Lr / 2, door_y, h])
        keep_out = [(start, 0.25), (goal, 0.2), (door, 0.3)]
        route = [start, door - np.array([self.approach, 0, 0]), door + np.array([self.approach, 0, 0]), goal]
        clear = spec.pillar_radius + self.half_span + self.route_clearance if self.route_clearance >= 0 else -1.0
        placed = []
        for g in self._arena.pillars:
            for _ in range(200):
                x = random_state.uniform(0.15, Lr - 0.15)
                y = random_state.uniform(-W / 2 + 0.12, W / 2 - 0.12)
                if abs(x - Lr / 2) < 0.15:
                    continue
                if clear > 0 and _polyline_distance(np.array([x, y]), route) < clear:
                    continue
                if all(math.hypot(x - c[0], y - c[1]) > r for c, r in keep_out) and \
                        all(math.hypot(x - px, y - py) > 0.2 for px, py in placed):
                    break
            placed.append((x, y))
            physics.bind(g).pos[:2] = (x, y)
        self._pillars = np.array(placed) if placed else np.zeros((0, 2))
        self.reset_vehicle(random_state, start, position_noise=0.25 * self.length)
        self._goal, self._door, self._start = goal, door, start
        # the route: a point before the doorway, one after it (square to the wall), the goal
        self._route = [door - np.array([self.approach, 0.0, 0.0]), door + np.array([self.approach, 0.0, 0.0]), goal]
        self._leg = 0
        self._target0 = self._route[0]
        self._d0 = float(np.linalg.norm(goal - start))

    def target(self) -> np.ndarray:
        """The current waypoint; passed when within one body length, or (door points) when crossed in x."""
        while self._leg < len(self._route) - 1:
            w = self._route[self._leg]
            if np.linalg.norm(self._com - w) < self.length or self._com[0] > w[0]:
                self._leg += 1
            else:
                break
        return self._route[self._leg]

    def _task_inputs(self) -> dict:
        out = super()._task_inputs()
        out["waypoint_body"] = out.pop("target_body")
        return out

    def reference_distance(self) -> float:
        c = self._com
        out = 0.0
        spec = self._arena.spec
        for lo, hi, v in ((0.0, spec.room_length, c[0]), (-spec.room_width / 2, spec.room_width / 2, c[1])):
            out = max(out, lo - v, v - hi)
        return max(out, abs(c[2] - self.start_height))

    def succeeded(self) -> bool:
        return bool(np.linalg.norm(self._com - self._goal) < self.length)

    def reward_terms(self, physics=None):
        L = self.length
        self._cast_rays()
        hits = self._ray_dist[self._ray_geom >= 0]
        nearest = float(hits.min()) if hits.size else 10.0
        reach = _tol(float(np.linalg.norm(self.position() - self._goal)), 0.0, L, self._d0, sigmoid="linear",
                     value_at_margin=0.0)
        return OrderedDict(reach=reach, clear=0.5 * (1.0 + _tol(nearest, 3 * L, np.inf, 2 * L)),
                           up=0.5 * (1.0 + self.upright()))


# ----------------------------------------------------------------------------------------------- factories
TASK_CLASSES = {
    "hover_still": HoverStill,
    "hover_gust": HoverGust,
    "step_position": StepPosition,
    "yaw_turn": YawTurn,
    "climb": Climb,
    "forward_flight": ForwardFlight,
    "corridor_centering": CorridorCentering,
    "room_obstacles": RoomObstacles,
}
TIME_LIMITS = {"hover_still": 2.0, "hover_gust": 3.0, "step_position": 3.0, "yaw_turn": 3.0, "climb": 2.0,
               "forward_flight": 3.0, "corridor_centering": 8.0, "room_obstacles": 16.0}
TAGS = {"hover_still": ("hover", "benchmarking"), "hover_gust": ("hover", "benchmarking"),
        "step_position": ("manoeuvre", "benchmarking"), "yaw_turn": ("manoeuvre", "benchmarking"),
        "climb": ("manoeuvre",), "forward_flight": ("manoeuvre",), "corridor_centering": ("manoeuvre", "indoor"),
        "room_obstacles": ("manoeuvre", "indoor")}

_ENV_DEFAULTS = dict(raise_exception_on_physics_error=False, recompile_mjcf_every_episode=False,
                    strip_singleton_obs_buffer_dim=True,
                    delayed_observation_padding=ObservationPadding.INITIAL_VALUE)


def accepted_task_kwargs(name: str) -> list[str]:
    """The task kwargs a task accepts (its own and :class:`FlightTask`'s)."""
    cls = TASK_CLASSES[name]
    out = []
    for klass in cls.__mro__:
        if klass in (object, composer.Task):
            continue
        for p in list(inspect.signature(klass.__init__).parameters.values())[1:]:
            if p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL) or p.name in out:
                continue
            if name in ("corridor_centering", "room_obstacles") and p.name == "arena":
                continue
            out.append(p.name)
    return sorted(out)


def make(name: str, time_limit: float | None = None, random=None, environment_kwargs: dict | None = None,
         **task_kwargs) -> composer.Environment:
    """Build the environment of task ``name`` (see :data:`TASK_CLASSES`) with the given kwargs."""
    if name not in TASK_CLASSES:
        raise ValueError(f"unknown fmav task {name!r}; available: {sorted(TASK_CLASSES)}")
    accepted = accepted_task_kwargs(name)
    unknown = sorted(set(task_kwargs) - set(accepted))
    if unknown:
        raise TypeError(f"fmav/{name}: unknown task kwarg(s) {unknown}; accepted: {accepted} "
                        f"(and time_limit, random, environment_kwargs)")
    env_kwargs = dict(_ENV_DEFAULTS)
    env_kwargs.update(environment_kwargs or {})
    if env_kwargs.get("legacy_step", True) is not True:
        raise ValueError("legacy_step=False is not supported: the force injection needs mj_step1 before each substep")
    if env_kwargs.get("recompile_mjcf_every_episode"):
        raise ValueError("recompile_mjcf_every_episode=True is not supported: the Simulator is bound to one compiled "
                         "model (episodes change geom poses only)")
    for key in ("time_limit", "random_state", "n_sub_steps"):
        if key in env_kwargs:
            raise TypeError(f"environment_kwargs may not set {key!r}; use the task's time_limit / random arguments "
                            f"(the control step follows from the action interface)")
    task = TASK_CLASSES[name](**task_kwargs)
    limit = TIME_LIMITS[name] if time_limit is None else float(time_limit)
    return FlightEnvironment(task, time_limit=limit, random_state=random, **env_kwargs)


def _factory(name: str, ci: bool):
    default_limit = _CI_TIME if ci else TIME_LIMITS[name]

    def factory(time_limit: float = default_limit, random=None, environment_kwargs: dict | None = None,
                **task_kwargs) -> composer.Environment:
        return make(name, time_limit=time_limit, random=random, environment_kwargs=environment_kwargs, **task_kwargs)

    factory.__name__ = name + ("_ci" if ci else "")
    factory.__doc__ = (f"The {name} task ({'5-wingbeat ci variant' if ci else f'{default_limit:g} s'}); "
                       f"see the fmav module docstring. task_kwargs: {accepted_task_kwargs(name)}")
    return factory


for _name in TASK_CLASSES:
    SUITE.add(*TAGS[_name])(_factory(_name, False))
    SUITE.add("ci")(_factory(_name, True))
