"""When a run's state stops meaning anything, the run ends as failed, with the reason.

MuJoCo carries on through states that are numerically fine and physically meaningless:
a model so heavy or stiff that its constraint solver makes no iteration (every state
then stays constant, and every expectation "passes"), a capsized hull, a wrist whose
loops have come apart. :class:`Health` checks for them as the loop runs; its
failures are :class:`UnphysicalState` errors, which the run folder records as
``X.failed/error.txt``.

The bounds, and why:

* **frozen solver**: ``solver_niter == 0`` while constraints are active, for
  :data:`FROZEN_STEPS` steps in a row. A working model makes at least one iteration
  per step (one at the default vehicle's home pose, a still hull included); zero means
  the solver's tolerance is met trivially, which happens when the mean inertia is so
  large (``m.stat.meaninertia`` 1.6e13 with ``servo.gear_ratio = 1e9``; 24.9 for the
  default vehicle) that no constraint force moves anything.
* **capsized**: |roll| or |pitch| beyond :data:`MAX_ATTITUDE_DEG` on a free hull. The
  vehicle is trimmed by its weight below its buoyancy (restoring moment W BG sin
  phi); past 90 deg it has turned over, and no controller of this project is meant
  to fly it there (a 20-40 m/s current rolls it 135-179 deg).
* **open loop closure**: the wrist's legs (``closure_wrist_rad``) beyond
  :data:`MAX_WRIST_CLOSURE_RAD`, the Cardan drive (``closure_drive_rad``) beyond
  :data:`MAX_DRIVE_CLOSURE_RAD`. The model holds them to about 1e-5 and 8e-5 rad
  (docs/model.md, "The mechanism"); errors of degrees mean the mechanism has come apart.
"""

from __future__ import annotations

import math

__all__ = ["Health", "UnphysicalState", "FROZEN_STEPS", "MAX_ATTITUDE_DEG",
           "MAX_WRIST_CLOSURE_RAD", "MAX_DRIVE_CLOSURE_RAD"]

FROZEN_STEPS = 50
"""Consecutive physics steps without a solver iteration that count as frozen."""
MAX_ATTITUDE_DEG = 90.0
"""|roll| and |pitch| (deg) beyond which the hull has turned over."""
MAX_WRIST_CLOSURE_RAD = 0.02
"""Largest wrist loop-closure error (rad, about 1.1 deg) of a meaningful state."""
MAX_DRIVE_CLOSURE_RAD = 0.05
"""Largest Cardan-drive closure error (rad, about 2.9 deg) of a meaningful state."""


class UnphysicalState(RuntimeError):
    """The state means nothing physically (frozen solver, capsized hull, open loops)."""


class Health:
    """The checks of one run.

    Args:
        sim: the simulator (``model``, ``data``, ``timestep``).
        columns: the time series' column names (for :meth:`check_row`).
        free: whether the hull is free (the attitude bound applies).
    """

    def __init__(self, sim, columns: list[str], *, free: bool):
        self.sim = sim
        self.free = free
        self._frozen = 0
        self._roll = columns.index("roll_deg")
        self._pitch = columns.index("pitch_deg")
        self._wrist = columns.index("closure_wrist_rad")
        self._drive = columns.index("closure_drive_rad")

    def after_steps(self, steps: int, frozen: int | None = None) -> None:
        """After ``steps`` physics steps: the solver check.

        Args:
            steps: the steps taken since the last call.
            frozen: the number of consecutive steps up to now in which the solver made
                no iteration, when the stepper counted them step by step (the compiled
                loop does); otherwise the last step's data decides for the whole batch.
        """
        d = self.sim.data
        if frozen is not None:
            self._frozen = int(frozen)
        elif d.nefc > 0 and int(d.solver_niter[0]) == 0:
            self._frozen += steps
        else:
            self._frozen = 0
        if self._frozen >= FROZEN_STEPS:
            m = self.sim.model
            raise UnphysicalState(
                f"the constraint solver made no iteration for {self._frozen} steps"
                f" (t = {d.time:.6g} s): nothing can move (the model's mean inertia"
                f" is {m.stat.meaninertia:.3g}; a vehicle parameter is probably far"
                " out of scale)")

    def check_row(self, row) -> None:
        """A logged row's attitude and loop closures (``row``: a list of floats, or
        the compiled row's float array)."""
        t = row[0]
        if self.free:
            for i, what in ((self._roll, "roll"), (self._pitch, "pitch")):
                if abs(row[i]) > MAX_ATTITUDE_DEG:
                    raise UnphysicalState(
                        f"the hull capsized: {what} {row[i]:.1f} deg at t = {t:.6g} s"
                        f" (beyond +/-{MAX_ATTITUDE_DEG:g} deg)")
        for i, what, bound in ((self._wrist, "wrist", MAX_WRIST_CLOSURE_RAD),
                               (self._drive, "drive", MAX_DRIVE_CLOSURE_RAD)):
            if not row[i] <= bound:  # NaN fails too
                raise UnphysicalState(
                    f"the {what} loop closure opened to {row[i]:.3g} rad at t = {t:.6g} s"
                    f" (beyond {bound:g} rad: the mechanism came apart)")
        if not math.isfinite(t):  # pragma: no cover - rows are checked finite first
            raise UnphysicalState("non-finite time")
