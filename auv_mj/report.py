"""The run report (``report.png``): the plots a person looks at first.

Nine panels, one unit on each axis (the unit is in its label):

* **plan view** (m, equal scales, seen from above: world x to the right, y up): the
  hull's path, its start and end, and for a guided mission the planned path through its
  waypoints (or the point a station is kept at);
* against time (s), each with its target where the run has one (a guided run's
  ``heading_d_deg``, ``depth_d_m``, ``speed_d_m_s``, ``pitch_d_deg``: the guidance
  columns of :data:`auv_mj.run.metrics.GUIDANCE_COLUMNS`): **depth** (m, down is down),
  **heading** (deg, unwrapped, so that a turn through 180 deg is a curve and not a
  jump), **roll and pitch** (deg), **speed** (m/s), **thrust angles** commanded (after
  saturation, dashed) versus achieved (solid) with tilt-saturated spans shaded (deg),
  the **screw speed** commanded versus the shaft's (rpm), the **actuator angles** and
  their references (rad), and the **loop-closure errors** (rad, log scale).

Each plotted line carries its unit as its ``gid``, and :func:`write_report` returns the
figure, so that a test can hold every axis to one unit. Uses matplotlib's object API
with the Agg canvas (no pyplot, no display, no global state); imported only when a
report is written.

A run's report is drawn from a bounded number of points (:class:`Decimator`, fed the
series in chunks): every sample up to :data:`MAX_POINTS`, else, per bucket of k
samples, the first and last values of the path and heading columns and the smallest
and largest of every other (in the order they came), so that peaks and saturated spans
stay visible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from auv_mj.base.frames import wrap_deg
from auv_mj.base.units import RPM

__all__ = ["COLUMNS", "MAX_POINTS", "Decimator", "write_report"]

MAX_POINTS = 12000
"""The most points a report line gets (a run with more samples is decimated)."""

COLUMNS = (
    "t_s", "hull_x_m", "hull_y_m", "depth_m", "depth_d_m", "heading_deg", "heading_d_deg",
    "roll_deg", "pitch_deg", "pitch_d_deg", "speed_m_s", "hull_u_m_s", "speed_d_m_s",
    "ref_delta_r_deg", "delta_r_deg", "ref_delta_d_deg", "delta_d_deg", "saturated",
    "cmd_screw_rpm", "screw_speed_rad_s",
    *(f"theta{i}_{q}" for q in ("rad", "ref_rad") for i in (1, 2, 3)),
    "closure_leg2_rad", "closure_leg3_rad", "closure_drive_rad",
)
"""The time-series columns :func:`write_report` reads (those a run has)."""

_EXACT = ("t_s", "hull_x_m", "hull_y_m", "heading_deg", "heading_d_deg")
"""Columns decimated to their first and last value in each bucket: the path and the
heading (an envelope would draw a path the vehicle did not take)."""


class Decimator:
    """A time series, fed in chunks, reduced to at most ``max_points`` samples per
    column for the report (:data:`COLUMNS` only; ``max_points`` default
    :data:`MAX_POINTS`).

    With ``rows <= max_points`` (the run's number of samples) :meth:`series` is the
    series itself. Else the samples go into buckets of ``k = ceil(rows / (max_points /
    2))``, and each bucket gives two points: at its first and last time, the first and
    last values of the path and heading columns, and of every other column its minimum
    and maximum in the order they occurred (NaN where the bucket has only NaN).
    """

    def __init__(self, rows: int, max_points: int | None = None, columns=COLUMNS):
        max_points = MAX_POINTS if max_points is None else int(max_points)
        self.rows = int(rows)
        self.columns = tuple(columns)
        self.k = 1 if self.rows <= max_points else math.ceil(self.rows / (max_points // 2))
        self._out: dict[str, list[np.ndarray]] = {}
        self._rest: dict[str, np.ndarray] | None = None

    def update(self, chunk: dict[str, np.ndarray]) -> None:
        a = {c: np.asarray(chunk[c], dtype=float) for c in self.columns if c in chunk}
        if self.k == 1:
            for c, v in a.items():
                self._out.setdefault(c, []).append(v.copy())
            return
        if self._rest is not None:
            a = {c: np.concatenate([self._rest[c], v]) for c, v in a.items()}
        n = len(a["t_s"]) // self.k * self.k
        self._rest = {c: v[n:].copy() for c, v in a.items()}
        if n:
            self._buckets({c: v[:n] for c, v in a.items()})

    def _buckets(self, a: dict[str, np.ndarray]) -> None:
        k = min(self.k, len(a["t_s"]))
        for c, v in a.items():
            b = v.reshape(-1, k)
            if c in _EXACT:
                pair = (b[:, 0], b[:, -1])
            else:
                lo = np.argmin(np.where(np.isnan(b), np.inf, b), axis=1)
                hi = np.argmax(np.where(np.isnan(b), -np.inf, b), axis=1)
                rows = np.arange(len(b))
                first = np.minimum(lo, hi)
                second = np.maximum(lo, hi)
                pair = (b[rows, first], b[rows, second])
            self._out.setdefault(c, []).append(np.column_stack(pair).reshape(-1))

    def series(self) -> dict[str, np.ndarray]:
        """Column name -> the points to draw."""
        if self._rest is not None and len(self._rest.get("t_s", ())):
            rest, self._rest = self._rest, None
            self._buckets(rest)
        return {c: np.concatenate(v) for c, v in self._out.items()}


_TARGET = {"ls": "--", "color": "black", "lw": 1.0, "alpha": 0.7}


def _shade(ax, t: np.ndarray, mask: np.ndarray) -> None:
    """Shade the spans where ``mask`` holds."""
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="tab:red", alpha=0.12, lw=0)


def _line(ax, x, y, unit: str, *args, **kwargs):
    """``ax.plot`` of one line whose values are in ``unit`` (kept as the line's gid)."""
    (line,) = ax.plot(x, y, *args, **kwargs)
    line.set_gid(unit)
    return line


def _panel(ax, title: str, quantity: str, unit: str) -> None:
    ax.set_title(title)
    ax.set_ylabel(f"{quantity} ({unit})")


def _unwrapped_heading(s: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray | None]:
    """The heading unwrapped (deg), and its target on the same branch (or None)."""
    h = s["heading_deg"]
    hu = np.degrees(np.unwrap(np.radians(h)))
    if "heading_d_deg" not in s:
        return hu, None
    return hu, hu + wrap_deg(s["heading_d_deg"] - h)


def write_report(path: str | Path, s: dict[str, np.ndarray], *, title: str = "",
                 waypoints: Sequence[tuple[float, float]] | None = None):
    """Write the report PNG from the time series (column name -> array).

    Args:
        path: the PNG to write.
        s: the time series, column name -> array.
        title: the figure's title.
        waypoints: a guided mission's planned path, (x, y) or (x, y, depth) in m in
            the world frame (the first is where it starts); one point for a station
            kept.

    Returns:
        The matplotlib ``Figure`` (Agg canvas), for inspection.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t = s["t_s"]
    guided = "depth_d_m" in s
    fig = Figure(figsize=(12, 15), dpi=80)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.04, top=0.95, wspace=0.2,
                        hspace=0.35)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(5, 2)
    if title:
        fig.suptitle(title, fontsize=11)

    # Plan view: the path over ground and the planned one.
    ax = fig.add_subplot(grid[0:2, 0])
    x, y = s["hull_x_m"], s["hull_y_m"]
    if waypoints is not None and len(waypoints):
        wp = np.asarray(waypoints, dtype=float).reshape(len(waypoints), -1)[:, :2]
        if len(wp) > 1:
            _line(ax, wp[:, 0], wp[:, 1], "m", "--", color="tab:gray", lw=1.0,
                  label="planned path")
        _line(ax, wp[:, 0], wp[:, 1], "m", "o", ms=4, color="tab:gray",
              label="waypoints" if len(wp) > 1 else "station")
    _line(ax, x, y, "m", color="tab:blue", lw=1.5, label="hull")
    _line(ax, x[:1], y[:1], "m", "^", color="tab:green", ms=8, label="start")
    _line(ax, x[-1:], y[-1:], "m", "s", color="tab:red", ms=7, label="end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("plan view (from above)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize=8)

    time_axes = []

    def timed(row: int, col: int):
        a = fig.add_subplot(grid[row, col], sharex=time_axes[0] if time_axes else None)
        time_axes.append(a)
        return a

    ax = timed(0, 1)
    if guided:
        _line(ax, t, s["depth_d_m"], "m", **_TARGET, label="target")
    _line(ax, t, s["depth_m"], "m", color="tab:blue", label="depth")
    ax.invert_yaxis()
    _panel(ax, "depth" + (" against its target" if guided else ""), "depth", "m")

    ax = timed(1, 1)
    heading, target = _unwrapped_heading(s)
    if target is not None:
        _line(ax, t, target, "deg", **_TARGET, label="target")
    _line(ax, t, heading, "deg", color="tab:green", label="heading")
    _panel(ax, "heading (unwrapped)" + (" against its target" if guided else ""),
           "heading", "deg")

    ax = timed(2, 0)
    _line(ax, t, s["roll_deg"], "deg", color="tab:blue", label="roll")
    _line(ax, t, s["pitch_deg"], "deg", color="tab:orange", label="pitch")
    if guided:
        _line(ax, t, s["pitch_d_deg"], "deg", ls="--", color="tab:orange", lw=1.0,
              label="pitch target")
    _panel(ax, "roll and pitch", "angle", "deg")

    ax = timed(2, 1)
    if guided:
        _line(ax, t, s["speed_d_m_s"], "m/s", **_TARGET, label="target (through water)")
    _line(ax, t, s["speed_m_s"], "m/s", color="tab:purple", label="over ground")
    _line(ax, t, s["hull_u_m_s"], "m/s", color="tab:cyan", lw=1.0, label="surge u")
    _panel(ax, "speed", "speed", "m/s")

    ax = timed(3, 0)
    for name, color in (("delta_r", "tab:blue"), ("delta_d", "tab:orange")):
        _line(ax, t, s[f"ref_{name}_deg"], "deg", "--", color=color,
              label=f"{name} commanded")
        _line(ax, t, s[f"{name}_deg"], "deg", color=color, label=f"{name} achieved")
    _shade(ax, t, s["saturated"] > 0.5)
    _panel(ax, "thrust angles (shaded: tilt-saturated)", "angle", "deg")

    ax = timed(3, 1)
    _line(ax, t, s["cmd_screw_rpm"], "rpm", "--", color="tab:gray", label="commanded")
    _line(ax, t, s["screw_speed_rad_s"] / RPM, "rpm", color="tab:purple", label="shaft")
    _panel(ax, "screw speed", "speed", "rpm")

    ax = timed(4, 0)
    for i, color in zip((1, 2, 3), ("tab:blue", "tab:orange", "tab:green")):
        _line(ax, t, s[f"theta{i}_ref_rad"], "rad", "--", color=color, lw=1)
        _line(ax, t, s[f"theta{i}_rad"], "rad", color=color, label=f"theta{i}")
    _panel(ax, "actuator angles (dashed: reference)", "angle", "rad")

    ax = timed(4, 1)
    floor = 1e-10  # the assembled start is exact; keep the axis on the run
    for col, label in (("closure_leg2_rad", "wrist leg 2"), ("closure_leg3_rad", "wrist leg 3"),
                       ("closure_drive_rad", "Cardan drive")):
        _line(ax, t, np.maximum(s[col], floor), "rad", label=label)
    ax.set_yscale("log")
    _panel(ax, "loop-closure error", "error", "rad")

    for a in time_axes:
        a.legend(loc="best", fontsize=8)
        if a in (time_axes[-1], time_axes[-2]):
            a.set_xlabel("t (s)")
        else:
            a.tick_params(labelbottom=False)
    for a in fig.axes:
        a.grid(True, alpha=0.3)
    fig.savefig(str(path))
    return fig
