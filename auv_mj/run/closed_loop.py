"""The closed loop: a plant stepped with its controllers, each at its own rate.

Every stepping loop of the project is a configuration of :class:`ClosedLoop`: the
scenario runs (:func:`auv_mj.run.loop.simulate`: the control period, the log period,
progress), guided flights (:func:`auv_mj.run.flight.fly`), the wrist bench
(:func:`auv_mj.studies.wrist_bench.run_coning`), the servo rig
(:mod:`auv_mj.studies.servo_bench`) and the environments' control steps
(:mod:`auv_mj.envs.actuation`). The plant is anything with ``step(n)`` (a
:class:`auv_mj.plant.simulator.Plant`), which is where ``mj_step`` is called.

Timing: a :class:`Task` with period ``every`` (physics steps) runs *before* step ``k``
when ``k % every == 0``, seeing the state at ``t_k``; one with ``after_step=True`` runs
*after* step ``k`` for those ``k``, seeing ``t_{k+1}``. Tasks run in the order given.
Between two task times the plant advances in one ``step(n)`` call (MuJoCo's step
with ``nstep = n``, in :mod:`auv_mj.plant.simulator`), which is the same arithmetic as
``n`` single steps.

A task marked ``inline`` is one the plant runs itself between the stops (a compiled
controller: :class:`auv_mj.run.compiled.loop.CompiledLoop`'s plant runs the control
period inside its ``step(n)``): the loop does not stop for it, and runs it only at the
stops the other tasks make, in its place in the order, so that every due period runs
exactly once and in the same order as without ``inline``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

__all__ = ["Task", "ClosedLoop"]


@dataclass(frozen=True)
class Task:
    """One periodic piece of the loop.

    Attributes:
        every: period in physics steps (>= 1).
        run: called as ``run(k)`` with the step index ``k``; a task that returns True
            ends the loop there (before step ``k`` for a before-step task).
        after_step: run after step ``k`` instead of before it.
        inline: the plant runs it inside ``step(n)`` at the due steps strictly
            between two stops; the loop runs it at the stops (before-step tasks only).
    """

    every: int
    run: Callable[[int], object]
    after_step: bool = False
    inline: bool = False

    def __post_init__(self):
        if int(self.every) != self.every or self.every < 1:
            raise ValueError(f"Task.every = {self.every!r}: expected a whole number >= 1")
        if self.inline and self.after_step:
            raise ValueError("Task: an inline task runs before the step (after_step=False)")


class ClosedLoop:
    """Steps ``plant`` and runs ``tasks`` at their rates.

    Args:
        plant: anything with ``step(n)``.
        tasks: the controllers, loggers and observers, in the order they run at a
            shared step.
        on_batch: called as ``on_batch(k)`` after each call of ``plant.step`` that
            reached step index ``k`` (the state at ``t_k``): divergence checks.
    """

    def __init__(self, plant, tasks: Sequence[Task],
                 on_batch: Callable[[int], None] | None = None):
        self.plant = plant
        self.before = [t for t in tasks if not t.after_step]
        self.after = [t for t in tasks if t.after_step]
        self.on_batch = on_batch
        self.steps = 0
        """Steps taken by the last :meth:`run`."""
        self.stopped = False
        """Whether a task ended the last :meth:`run` early."""

    def _next_stop(self, k: int, n: int) -> int:
        """The first step index after ``k`` at which the stepping must pause."""
        stop = n
        for t in self.before:  # due before step j: step up to j
            if not t.inline:
                stop = min(stop, (k // t.every + 1) * t.every)
        for t in self.after:  # due after step j (j >= k): step up to j + 1
            j = -(-k // t.every) * t.every
            stop = min(stop, j + 1)
        return stop

    def run(self, n_steps: int) -> int:
        """Take up to ``n_steps`` physics steps; the number taken."""
        self.stopped = False
        k = 0
        while k < n_steps:
            for t in self.before:
                if k % t.every == 0 and t.run(k):
                    self.stopped = True
                    self.steps = k
                    return k
            stop = self._next_stop(k, n_steps)
            self.plant.step(stop - k)
            k = stop
            if self.on_batch is not None:
                self.on_batch(k)
            for t in self.after:
                if (k - 1) % t.every == 0 and t.run(k - 1):
                    self.stopped = True
                    self.steps = k
                    return k
        self.steps = k
        return k
