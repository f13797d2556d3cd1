"""Scenario files: a scripted free flight described in TOML, validated with line-accurate errors.

File format (degrees only here, and only in keys ending ``_deg``; everything else SI)::

    name = "gust_recovery"            # optional, default: the file name
    description = "..."               # optional
    vehicle = "fmav"                  # preset name or MJCF path (relative to the scenario file)
    aero = "quasi_steady"             # or "vortex" (slow: a few wingbeats per wall-second)
    duration = 2.0                    # simulated s
    sample_every = 4                  # physics steps between rows of states.csv / loads.csv

    [initial]                         # start relative to the trim (hover) pose
    offset = [0.0, 0.0, 0.0]          # m, world frame
    tilt_deg = 0.0                    # deg, about tilt_axis
    tilt_axis = [1.0, 1.0, 0.0]

    [controller]
    type = "hover"                    # the HoverController, or "none" (open loop at the trim)
    [controller.gains]                # optional HoverGains fields (rad/s, 1/s; max_tilt_deg in deg)
    altitude_omega = 6.0

    [ci]                              # overrides for the short test form (``fmav run --ci``)
    duration = 0.4

    [arena]                           # optional obstacles (positions relative to the start set point)
    kind = "corridor"                 # "open" (default: the floor only) or "corridor" (walls along +x)
    length = 1.6                      # m, corridor length along world +x (the task suite's corridor)
    half_width = 0.2                  # m, wall centre lines at y = centre_y +- half_width
    entrance = -0.1                   # m, x of the corridor's start relative to the start set point
    centre_y = 0.0                    # m
    height = 0.6                      # m, wall height from the floor
    wall_thickness = 0.01             # m

    [[obstacles]]                     # optional, any number, in any arena
    type = "box"                      # "box", "cylinder" or "sphere"
    position = [0.5, 0.1, 0.0]        # m, centre, relative to the start set point
    size = [0.02, 0.02, 0.3]          # m, MuJoCo half-sizes (box 3, cylinder radius and half-height, sphere 1)

    [output]
    rerun = false                     # also write flight.rrd (the rerun recording; ``fmav run --record``)
    parquet = true                    # states/loads also as .parquet when pyarrow is importable

    [[events]]                        # in non-decreasing time order
    time = 0.5                        # s
    type = "setpoint"                 # position (m, relative to the start set point), yaw_deg
    position = [0.0, 0.0, 0.02]
    yaw_deg = 0.0
    ramp = 0.0                        # s: 0 steps the set point; > 0 moves it linearly (position and
                                      # yaw) over ramp s, with the ramp's velocity fed forward. A
                                      # position set point also ends a velocity command (the hold)

    [[events]]
    time = 0.5
    type = "velocity"                 # velocity set point, m/s, world frame: the position set point
    velocity = [0.3, 0.0, 0.0]        # moves with it (and the controller feeds it forward); the
    ramp = 0.5                        # velocity changes linearly from its current value over ramp s

    [[events]]
    time = 0.1
    type = "gust"                     # force (N) and torque (N m), world frame, on the body, for duration s
    force = [0.0, 2e-4, 0.0]
    torque = [0.0, 0.0, 0.0]
    duration = 0.02

    [[events]]
    time = 0.2
    type = "kinematics"               # a change of one wingbeat parameter for a number of wingbeats
    wing = "left"                     # "left", "right" or "both"
    parameter = "stroke_amplitude"    # a WingStroke field (see KINEMATIC_PARAMETERS)
    change_deg = 5.0                  # angles: change_deg; fractions (split_cycle): change
    wingbeats = 3                     # from the first downstroke start at or after time (t = 0: the
                                      # first wingbeat); 0: for the rest of the flight. Amplitude and
                                      # offset are taken up by each wing at its next stroke reversal

Errors are :class:`ScenarioError` naming the file, the line and the key.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["ScenarioError", "Scenario", "Event", "Arena", "Obstacle", "load_scenario", "parse_scenario",
           "KINEMATIC_PARAMETERS", "shipped_scenarios"]

#: parameter -> (unit in the file, allowed in an event): angles are given as change_deg
KINEMATIC_PARAMETERS: dict[str, str] = {
    "stroke_amplitude": "deg",
    "stroke_offset": "deg",
    "split_cycle": "fraction",
    "pitch_amplitude": "deg",
    "pitch_phase": "deg",
    "pitch_offset": "deg",
}
AERO_TIERS = ("quasi_steady", "vortex")
CONTROLLERS = ("hover", "none")
GAIN_KEYS = ("altitude_omega", "altitude_zeta", "altitude_integral", "position_omega", "position_zeta",
             "position_integral", "attitude_omega", "yaw_omega", "max_tilt_deg")


class ScenarioError(ValueError):
    """A malformed scenario; ``path``, ``line`` (1-based, or None) and ``key`` (dotted) name the place."""

    def __init__(self, path: str, line: int | None, key: str | None, message: str) -> None:
        self.path, self.line, self.key = path, line, key
        where = f"{path}:{line}" if line else path
        super().__init__(f"{where}: {key + ': ' if key else ''}{message}")


@dataclass
class Event:
    """One timeline event (SI). kind: "setpoint", "velocity", "gust" or "kinematics"; line: its line in
    the file."""

    time: float
    kind: str
    line: int | None = None
    source: str = "<string>"
    key: str = ""                                       # e.g. "events[2]", for error messages
    position: tuple[float, float, float] | None = None  # setpoint, m relative to the start set point
    yaw: float | None = None                            # setpoint, rad
    ramp: float = 0.0                                   # setpoint / velocity: s to reach the new value
    velocity: tuple[float, float, float] | None = None  # velocity, m/s, world frame
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)   # gust, N, world
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)  # gust, N m, world
    duration: float = 0.0                               # gust, s
    wing: str = "both"                                  # kinematics
    parameter: str = ""
    change: float = 0.0                                 # kinematics, rad or fraction
    wingbeats: int = 0


@dataclass
class Scenario:
    """A validated scenario (SI units). ``source`` is the file (or "<string>")."""

    name: str
    source: str
    vehicle: str = "fmav"
    aero: str = "quasi_steady"
    duration: float = 1.0
    sample_every: int = 4
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tilt: float = 0.0
    tilt_axis: tuple[float, float, float] = (1.0, 1.0, 0.0)
    controller: str = "hover"
    gains: dict = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    description: str = ""
    ci: dict = field(default_factory=dict)
    arena: "Arena" = field(default_factory=lambda: Arena())
    obstacles: list["Obstacle"] = field(default_factory=list)
    rerun: bool = False
    parquet: bool = True

    def ci_form(self) -> "Scenario":
        """The short test form: the ``[ci]`` overrides applied, events after the end dropped."""
        from dataclasses import replace

        s = replace(self, **self.ci, ci={})
        s.events = [e for e in self.events if e.time < s.duration]
        return s


@dataclass(frozen=True)
class Arena:
    """Obstacles around the flight (m). kind "open": the floor only; "corridor": two walls along world
    +x from ``entrance`` (x relative to the start set point) for ``length``, wall centre lines at
    y = centre_y +- half_width (relative to the start set point), from the floor up to ``height``."""

    kind: str = "open"
    length: float = 1.6
    half_width: float = 0.2
    entrance: float = -0.1
    centre_y: float = 0.0
    height: float = 0.6
    wall_thickness: float = 0.01


@dataclass(frozen=True)
class Obstacle:
    """A fixed obstacle: shape "box" | "cylinder" | "sphere", centre (m, relative to the start set
    point) and MuJoCo half-sizes (m)."""

    shape: str
    position: tuple[float, float, float]
    size: tuple[float, ...]


OBSTACLE_SIZES = {"box": 3, "cylinder": 2, "sphere": 1}


# ------------------------------------------------------------------------------------ line finding
_TABLE = re.compile(r"^\s*\[\s*([^\[\]]+?)\s*\]\s*(#.*)?$")
_ARRAY_TABLE = re.compile(r"^\s*\[\[\s*([^\[\]]+?)\s*\]\]\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-\.\"' ]+?)\s*=")


def _split_key(k: str) -> list[str]:
    return [p.strip().strip("\"'") for p in k.split(".")]


_STRING = re.compile(r'"(?:[^"\\]|\\.)*"|\'[^\']*\'')


def _bracket_balance(value: str) -> int:
    """Open minus closed brackets and braces of a value, ignoring strings and the comment."""
    bare = _STRING.sub("", value).split("#")[0]
    return bare.count("[") - bare.count("]") + bare.count("{") - bare.count("}")


def key_lines(text: str) -> dict[tuple, int]:
    """Map key paths to 1-based lines: ("initial", "tilt_deg") -> 7, ("events", 0, "time") -> 21.

    Tables map to their header line; array-of-tables entries to their ``[[...]]`` line. Only the
    constructs this module's format uses are recognised (tables, arrays of tables, key = value,
    dotted keys); a value spanning several lines is attributed to its first line.
    """
    lines: dict[tuple, int] = {}
    counts: dict[tuple, int] = {}
    prefix: tuple = ()
    depth = 0  # open brackets of a multi-line value
    for no, raw in enumerate(text.splitlines(), start=1):
        if depth > 0:
            depth += _bracket_balance(raw)
            continue
        m = _ARRAY_TABLE.match(raw)
        if m:
            base = tuple(_split_key(m.group(1)))
            i = counts.get(base, 0)
            counts[base] = i + 1
            prefix = base + (i,)
            lines[prefix] = no
            continue
        m = _TABLE.match(raw)
        if m:
            parts = _split_key(m.group(1))
            # a sub-table of the last array entry, e.g. [events.gains] after [[events]]
            if tuple(parts[:1]) in counts and len(parts) > 1:
                prefix = (parts[0], counts[tuple(parts[:1])] - 1, *parts[1:])
            else:
                prefix = tuple(parts)
            lines[prefix] = no
            continue
        m = _KEY.match(raw)
        if m and not raw.lstrip().startswith("#"):
            path = prefix + tuple(_split_key(m.group(1)))
            lines.setdefault(path, no)
            depth = _bracket_balance(raw[m.end():])
    return lines


# ------------------------------------------------------------------------------------ validation
class _Checker:
    def __init__(self, path: str, text: str) -> None:
        self.path = path
        self.lines = key_lines(text)

    def line(self, path: tuple) -> int | None:
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return None

    @staticmethod
    def dotted(path: tuple) -> str:
        out = ""
        for p in path:
            out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
        return out

    def fail(self, path: tuple, message: str) -> ScenarioError:
        return ScenarioError(self.path, self.line(path), self.dotted(path) if path else None, message)

    def known(self, table: dict, path: tuple, allowed) -> None:
        for k in table:
            if k not in allowed:
                raise self.fail(path + (k,), f"unknown key; allowed here: {', '.join(sorted(allowed))}")

    def number(self, table: dict, path: tuple, key: str, default=None, lo: float | None = None,
               hi: float | None = None, positive: bool = False, integer: bool = False):
        if key not in table:
            if default is None:
                raise self.fail(path + (key,), "missing (required)")
            return default
        v = table[key]
        kind = "an integer" if integer else "a number"
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
            raise self.fail(path + (key,), f"must be {kind}, got {type(v).__name__} {v!r}")
        if not math.isfinite(v):
            raise self.fail(path + (key,), f"must be finite, got {v!r}")
        if positive and v <= 0:
            raise self.fail(path + (key,), f"must be positive, got {v!r}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise self.fail(path + (key,), f"= {v!r} is outside [{lo}, {hi}]")
        return int(v) if integer else float(v)

    def vector(self, table: dict, path: tuple, key: str, default, n: int = 3) -> tuple:
        if key not in table:
            return default
        v = table[key]
        if (not isinstance(v, list) or len(v) != n
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in v)):
            raise self.fail(path + (key,), f"must be a list of {n} finite numbers, got {v!r}")
        return tuple(float(x) for x in v)

    def string(self, table: dict, path: tuple, key: str, default: str | None = None, choices=None) -> str:
        if key not in table:
            if default is None:
                raise self.fail(path + (key,), "missing (required)")
            return default
        v = table[key]
        if not isinstance(v, str):
            raise self.fail(path + (key,), f"must be a string, got {type(v).__name__} {v!r}")
        if choices is not None and v not in choices:
            raise self.fail(path + (key,), f"= {v!r}; allowed: {', '.join(choices)}")
        return v

    def boolean(self, table: dict, path: tuple, key: str, default: bool) -> bool:
        if key not in table:
            return default
        v = table[key]
        if not isinstance(v, bool):
            raise self.fail(path + (key,), f"must be true or false, got {type(v).__name__} {v!r}")
        return v

    def table(self, data: dict, path: tuple, key: str) -> dict:
        v = data.get(key, {})
        if not isinstance(v, dict):
            raise self.fail(path + (key,), f"must be a table, got {type(v).__name__}")
        return v


TOP_KEYS = ("name", "description", "vehicle", "aero", "duration", "sample_every", "initial", "controller", "ci",
            "arena", "obstacles", "output", "events")
ARENA_KEYS = ("kind", "length", "half_width", "entrance", "centre_y", "height", "wall_thickness")
ARENA_KINDS = ("open", "corridor")
CI_KEYS = ("duration", "sample_every", "aero")
EVENT_KEYS = {
    "setpoint": ("time", "type", "position", "yaw_deg", "ramp"),
    "velocity": ("time", "type", "velocity", "ramp"),
    "gust": ("time", "type", "force", "torque", "duration"),
    "kinematics": ("time", "type", "wing", "parameter", "change_deg", "change", "wingbeats"),
}


def _parse_event(c: _Checker, ev: dict, path: tuple) -> Event:
    kind = c.string(ev, path, "type", choices=tuple(EVENT_KEYS))
    c.known(ev, path, EVENT_KEYS[kind])
    t = c.number(ev, path, "time", lo=0.0)
    e = Event(time=t, kind=kind, line=c.line(path), source=c.path, key=c.dotted(path))
    if kind == "setpoint":
        if "position" not in ev and "yaw_deg" not in ev:
            raise c.fail(path, "a setpoint event needs position and/or yaw_deg")
        e.position = c.vector(ev, path, "position", None)
        if "yaw_deg" in ev:
            e.yaw = math.radians(c.number(ev, path, "yaw_deg", lo=-360.0, hi=360.0))
        e.ramp = c.number(ev, path, "ramp", 0.0, lo=0.0)
    elif kind == "velocity":
        if "velocity" not in ev:
            raise c.fail(path + ("velocity",), "missing (required)")
        e.velocity = c.vector(ev, path, "velocity", None)
        if math.hypot(*e.velocity) > 5.0:
            raise c.fail(path + ("velocity",), f"= {list(e.velocity)} m/s: faster than 5 m/s")
        e.ramp = c.number(ev, path, "ramp", 0.0, lo=0.0)
    elif kind == "gust":
        e.force = c.vector(ev, path, "force", (0.0, 0.0, 0.0))
        e.torque = c.vector(ev, path, "torque", (0.0, 0.0, 0.0))
        e.duration = c.number(ev, path, "duration", positive=True)
    else:
        e.wing = c.string(ev, path, "wing", "both", choices=("left", "right", "both"))
        e.parameter = c.string(ev, path, "parameter", choices=tuple(KINEMATIC_PARAMETERS))
        unit = KINEMATIC_PARAMETERS[e.parameter]
        want, other = ("change_deg", "change") if unit == "deg" else ("change", "change_deg")
        if other in ev:
            raise c.fail(path + (other,), f"{e.parameter} is {'an angle' if unit == 'deg' else 'a fraction'}: "
                                          f"give {want}")
        v = c.number(ev, path, want)
        e.change = math.radians(v) if unit == "deg" else v
        e.wingbeats = c.number(ev, path, "wingbeats", 0, lo=0, integer=True)
    return e


def _parse_arena(c: _Checker, data: dict, s: Scenario) -> None:
    a = c.table(data, (), "arena")
    p = ("arena",)
    c.known(a, p, ARENA_KEYS)
    kind = c.string(a, p, "kind", "open", choices=ARENA_KINDS)
    if kind == "open":
        for k in a:
            if k != "kind":
                raise c.fail(p + (k,), "only a corridor arena has dimensions (arena.kind = \"open\")")
        s.arena = Arena()
    else:
        d = Arena()
        s.arena = Arena(kind=kind, length=c.number(a, p, "length", d.length, positive=True),
                        half_width=c.number(a, p, "half_width", d.half_width, positive=True),
                        entrance=c.number(a, p, "entrance", d.entrance),
                        centre_y=c.number(a, p, "centre_y", d.centre_y),
                        height=c.number(a, p, "height", d.height, positive=True),
                        wall_thickness=c.number(a, p, "wall_thickness", d.wall_thickness, positive=True))
        if s.arena.wall_thickness >= s.arena.half_width:
            raise c.fail(p + ("wall_thickness",), f"= {s.arena.wall_thickness} m is not below half_width")
    obs = data.get("obstacles", [])
    if not isinstance(obs, list) or not all(isinstance(o, dict) for o in obs):
        raise c.fail(("obstacles",), "must be an array of tables ([[obstacles]] blocks)")
    for i, o in enumerate(obs):
        p = ("obstacles", i)
        c.known(o, p, ("type", "position", "size"))
        shape = c.string(o, p, "type", choices=tuple(OBSTACLE_SIZES))
        if "position" not in o:
            raise c.fail(p + ("position",), "missing (required)")
        if "size" not in o:
            raise c.fail(p + ("size",), "missing (required)")
        size = c.vector(o, p, "size", None, n=OBSTACLE_SIZES[shape])
        if min(size) <= 0:
            raise c.fail(p + ("size",), f"= {list(size)}: half-sizes must be positive")
        s.obstacles.append(Obstacle(shape, c.vector(o, p, "position", None), size))


def load_toml(text: str, path: str) -> tuple[dict, "_Checker"]:
    """Parse TOML text; a syntax error becomes a :class:`ScenarioError` with its line. Returns the data
    and a checker that finds the lines of keys for later messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"\(at line (\d+), column \d+\)", str(exc))
        raise ScenarioError(path, int(m.group(1)) if m else None, None, f"not valid TOML: {exc}") from None
    return data, _Checker(path, text)


def parse_scenario(text: str, path: str = "<string>", base_dir: Path | None = None) -> Scenario:
    """Validate scenario text (TOML); ``path`` names it in errors. Raises :class:`ScenarioError`."""
    data, c = load_toml(text, path)
    c.known(data, (), TOP_KEYS)
    name = c.string(data, (), "name", Path(path).stem)
    vehicle = c.string(data, (), "vehicle", "fmav")
    if base_dir is not None and vehicle.endswith(".xml") and not Path(vehicle).is_absolute():
        vehicle = str(base_dir / vehicle)
    s = Scenario(name=name, source=path, vehicle=vehicle,
                 description=c.string(data, (), "description", ""),
                 aero=c.string(data, (), "aero", "quasi_steady", choices=AERO_TIERS),
                 duration=c.number(data, (), "duration", positive=True),
                 sample_every=c.number(data, (), "sample_every", 4, lo=1, integer=True))
    ini = c.table(data, (), "initial")
    p = ("initial",)
    c.known(ini, p, ("offset", "tilt_deg", "tilt_axis"))
    s.offset = c.vector(ini, p, "offset", (0.0, 0.0, 0.0))
    s.tilt = math.radians(c.number(ini, p, "tilt_deg", 0.0, lo=-90.0, hi=90.0))
    s.tilt_axis = c.vector(ini, p, "tilt_axis", (1.0, 1.0, 0.0))
    if math.hypot(*s.tilt_axis) == 0:
        raise c.fail(p + ("tilt_axis",), "must not be zero")
    ctl = c.table(data, (), "controller")
    p = ("controller",)
    c.known(ctl, p, ("type", "gains"))
    s.controller = c.string(ctl, p, "type", "hover", choices=CONTROLLERS)
    gains = c.table(ctl, p, "gains")
    c.known(gains, p + ("gains",), GAIN_KEYS)
    for k in gains:
        v = c.number(gains, p + ("gains",), k, positive=True)
        s.gains[k.removesuffix("_deg")] = math.radians(v) if k.endswith("_deg") else v
    ci = c.table(data, (), "ci")
    c.known(ci, ("ci",), CI_KEYS)
    if "duration" in ci:
        s.ci["duration"] = c.number(ci, ("ci",), "duration", positive=True)
    if "sample_every" in ci:
        s.ci["sample_every"] = c.number(ci, ("ci",), "sample_every", lo=1, integer=True)
    if "aero" in ci:
        s.ci["aero"] = c.string(ci, ("ci",), "aero", choices=AERO_TIERS)
    _parse_arena(c, data, s)
    out = c.table(data, (), "output")
    c.known(out, ("output",), ("rerun", "parquet"))
    s.rerun = c.boolean(out, ("output",), "rerun", False)
    s.parquet = c.boolean(out, ("output",), "parquet", True)
    events = data.get("events", [])
    if not isinstance(events, list) or not all(isinstance(e, dict) for e in events):
        raise c.fail(("events",), "must be an array of tables ([[events]] blocks)")
    last = -math.inf
    for i, ev in enumerate(events):
        e = _parse_event(c, ev, ("events", i))
        if e.time < last:
            raise c.fail(("events", i, "time"), f"= {e.time} s goes backwards (the previous event is at {last} s); "
                                                "events must be in time order")
        if e.time >= s.duration:
            raise c.fail(("events", i, "time"), f"= {e.time} s is not before the end of the flight "
                                                f"(duration {s.duration} s)")
        if e.kind in ("setpoint", "velocity") and s.controller == "none":
            raise c.fail(("events", i), f"a {e.kind} event needs a controller (controller.type = \"none\")")
        if e.time + e.ramp > s.duration + 1e-9:
            raise c.fail(("events", i, "ramp"), f"= {e.ramp} s ends after the flight (time {e.time} s + ramp > "
                                                f"duration {s.duration} s)")
        last = e.time
        s.events.append(e)
    return s


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(str(path), None, None, f"cannot read: {exc.strerror}") from None
    return parse_scenario(text, str(path), base_dir=path.parent)


def shipped_scenarios() -> list[Path]:
    """The example scenario files shipped with the package."""
    return sorted((Path(__file__).parent / "scenarios").glob("*.toml"))
