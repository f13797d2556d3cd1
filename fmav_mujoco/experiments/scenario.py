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

    [[events]]                        # in non-decreasing time order
    time = 0.5                        # s
    type = "setpoint"                 # position (m, relative to the start set point), yaw_deg
    position = [0.0, 0.0, 0.02]
    yaw_deg = 0.0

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

__all__ = ["ScenarioError", "Scenario", "Event", "load_scenario", "parse_scenario", "KINEMATIC_PARAMETERS",
           "shipped_scenarios"]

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
    """One timeline event (SI). kind: "setpoint", "gust" or "kinematics"; line: its line in the file."""

    time: float
    kind: str
    line: int | None = None
    source: str = "<string>"
    key: str = ""                                       # e.g. "events[2]", for error messages
    position: tuple[float, float, float] | None = None  # setpoint, m relative to the start set point
    yaw: float | None = None                            # setpoint, rad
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

    def ci_form(self) -> "Scenario":
        """The short test form: the ``[ci]`` overrides applied, events after the end dropped."""
        from dataclasses import replace

        s = replace(self, **self.ci, ci={})
        s.events = [e for e in self.events if e.time < s.duration]
        return s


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

    def table(self, data: dict, path: tuple, key: str) -> dict:
        v = data.get(key, {})
        if not isinstance(v, dict):
            raise self.fail(path + (key,), f"must be a table, got {type(v).__name__}")
        return v


TOP_KEYS = ("name", "description", "vehicle", "aero", "duration", "sample_every", "initial", "controller", "ci",
            "events")
CI_KEYS = ("duration", "sample_every", "aero")
EVENT_KEYS = {
    "setpoint": ("time", "type", "position", "yaw_deg"),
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
            e.yaw = math.radians(c.number(ev, path, "yaw_deg"))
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
        if e.kind == "setpoint" and s.controller == "none":
            raise c.fail(("events", i), "a setpoint needs a controller (controller.type = \"none\")")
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
