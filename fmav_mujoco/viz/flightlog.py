"""In-memory flight log: every k-th physics step of a Simulator, as arrays (SI, world frame).

Used by the plots and the rerun writer, so one run feeds both without touching the stepping loop.
"""

from __future__ import annotations

import numpy as np

from ..sim import Simulator, quat_to_euler

__all__ = ["FlightLog"]


class FlightLog:
    """Samples of a flight.

    Args:
        sim: the simulator to sample.
        every: keep every k-th call of :meth:`record` (decimation), k >= 1.

    Arrays (after :meth:`arrays`): ``time`` (n,) s; ``step`` (n,); ``wingbeat`` (n,);
    ``body_pos`` (n, 3) m and ``body_quat`` (n, 4) wxyz; ``euler`` (n, 3) rad; ``wing_pos`` (n, w, 3)
    and ``wing_quat`` (n, w, 4) wxyz of each wing frame; ``wing_force`` (n, w, 3) N; ``total_force``
    (n, 3) N; ``joint`` and ``joint_ref`` (n, w, 3) rad.
    """

    FIELDS = ("time", "step", "wingbeat", "body_pos", "body_quat", "euler", "wing_pos", "wing_quat", "wing_force",
              "total_force", "joint", "joint_ref")

    def __init__(self, sim: Simulator, every: int = 1) -> None:
        if int(every) != every or every < 1:
            raise ValueError(f"every = {every!r} must be a positive integer")
        self.sim = sim
        self.every = int(every)
        self._calls = 0
        self._rows: dict[str, list] = {k: [] for k in self.FIELDS}

    def record(self) -> None:
        """Sample the current state (kept on every ``every``-th call)."""
        self._calls += 1
        if (self._calls - 1) % self.every:
            return
        sim, d, r = self.sim, self.sim.data, self._rows
        root = sim.root_body_id
        r["time"].append(d.time)
        r["step"].append(self._calls - 1)
        r["wingbeat"].append(sim.wingbeat)
        r["body_pos"].append(d.xpos[root].copy())
        r["body_quat"].append(d.xquat[root].copy())
        r["euler"].append(quat_to_euler(d.xquat[root]))
        r["wing_pos"].append(d.xpos[sim.wing_body_ids].copy())
        r["wing_quat"].append(d.xquat[sim.wing_body_ids].copy())
        r["wing_force"].append(sim.loads.wing_array[:, 0:3].copy())
        r["total_force"].append(sim.loads.total_force_world.copy())
        r["joint"].append(sim.joint_angles)
        r["joint_ref"].append(sim.reference()[0])

    def __len__(self) -> int:
        return len(self._rows["time"])

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self._rows.items()}
