"""Cost of a rerun recording: a vortex-tier flight recorded at the default decimation vs not recorded.

Cases, interleaved in one process (best of several repeats, after a warm-up that compiles the numba
kernels): the default FMAV flapping with its body clamped (the vortex tier's reliable regime), two
wings x 16 strips, the wake at its managed size after the first wingbeat;

* ``unrecorded``: ``Simulator.step`` in a loop;
* ``recorded (default decimation)``: the same plus :class:`~fmav_mujoco.viz.recorder.FlightRecorder`
  at its defaults (state ~50, wake ~10 frames per wingbeat, every vortex), including writing and
  closing the .rrd file;
* ``recorded (every step, full wake)``: for scale, everything on every step.

The ratio recorded / unrecorded is the logging overhead (DESIGN 9 target: <= 1.3 at the defaults).
On a shared machine the side-by-side ratio is noisy, so the time spent inside the recorder is
measured too and the recorded run is also compared with its own simulation time (wall minus
recorder). The file size per wingbeat is printed too.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from fmav_mujoco import Simulator
from fmav_mujoco.viz.recorder import FlightRecorder

TARGET_RATIO = 1.3


def _fly(sim: Simulator, n: int, path: Path | None, **kwargs) -> tuple[float, float]:
    """(wall time of the flight, of which inside the recorder), s."""
    sim.reset()
    t0 = time.perf_counter()
    inside = 0.0
    if path is None:
        sim.step(n)
    else:
        clock = time.perf_counter
        rec = FlightRecorder(sim, path, **kwargs)
        rec.record()
        for _ in range(n):
            sim.step()
            t1 = clock()
            rec.record()
            inside += clock() - t1
        t1 = clock()
        rec.close()
        inside += clock() - t1
    return time.perf_counter() - t0, inside


def run(quick: bool = False) -> dict[str, float]:
    # short flights, many interleaved repeats, best of each: on a shared 2-core machine the load of
    # other processes changes on the scale of seconds
    wingbeats = 1 if quick else 2
    repeats = 2 if quick else 6
    sim = Simulator("fmav", aero="vortex", clamp_body=True)
    spw = sim.steps_per_wingbeat
    n = wingbeats * spw
    with tempfile.TemporaryDirectory() as tmp:
        paths = {"recorded (default decimation)": Path(tmp) / "default.rrd",
                 "recorded (every step, full wake)": Path(tmp) / "full.rrd"}
        cases = {"unrecorded": lambda: _fly(sim, n, None),
                 "recorded (default decimation)": lambda: _fly(sim, n, paths["recorded (default decimation)"]),
                 "recorded (every step, full wake)": lambda: _fly(sim, n, paths["recorded (every step, full wake)"],
                                                                   every=1, wake_every=1)}
        if quick:
            del cases["recorded (every step, full wake)"]
        _fly(sim, 4, None)  # warm-up: numba compilation
        times = {k: float("inf") for k in cases}
        inside = {k: 0.0 for k in cases}
        for _ in range(repeats):
            for k, fn in cases.items():
                t, t_in = fn()
                if t < times[k]:
                    times[k], inside[k] = t, t_in
        sizes = {k: os.path.getsize(p) for k, p in paths.items() if p.exists()}
    base = times["unrecorded"]
    print(f"\nrecording benchmark: fmav, vortex tier, body clamped, {spw} steps per wingbeat, {sim.strips.n} strips "
          f"per wing, {wingbeats} wingbeats per case, best of {repeats}")
    print(f"{'case':<34} {'wall s':>8} {'wingbeats/s':>12} {'x unrecorded':>13} {'recorder s':>11} "
          f"{'x own sim':>10} {'MB/wingbeat':>12}")
    result = {}
    for k, t in times.items():
        mb = sizes.get(k, 0) / 1e6 / wingbeats
        own = t / (t - inside[k])  # the run against its own simulation time: insensitive to machine noise
        print(f"{k:<34} {t:8.3f} {wingbeats / t:12.2f} {t / base:13.3f} {inside[k]:11.3f} {own:10.3f} {mb:12.3f}")
        result[k] = t
    ratio = times["recorded (default decimation)"] / base
    k = "recorded (default decimation)"
    own = times[k] / (times[k] - inside[k])
    verdict = "meets" if max(ratio, own) <= TARGET_RATIO else "misses"
    print(f"recorded / unrecorded at the default decimation: {ratio:.3f}x side by side, {own:.3f}x against the "
          f"recorded run's own simulation time ({verdict} the <= {TARGET_RATIO}x target)")
    result["ratio"] = ratio
    result["ratio_own"] = own
    return result


if __name__ == "__main__":
    run()
