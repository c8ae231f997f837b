"""The run report (``report.png``): the plots a person looks at first.

Six panels against time: depth, attitude (roll, pitch, heading), thrust angles
commanded (after saturation, dashed) versus achieved (solid) with saturated spans
shaded, actuator angles and their references, screw speed commanded versus achieved,
and the loop-closure errors (log scale). Uses matplotlib's object API with the Agg
canvas (no pyplot, no display, no global state); imported only when a report is
written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_report"]


def _shade(ax, t: np.ndarray, mask: np.ndarray) -> None:
    """Shade the spans where ``mask`` holds."""
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="tab:red", alpha=0.12, lw=0)


def write_report(path: str | Path, s: dict[str, np.ndarray], *, title: str = "") -> None:
    """Write the report PNG from the time series (column name -> array)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t = s["t_s"]
    fig = Figure(figsize=(12, 9), dpi=80)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.06, top=0.93, wspace=0.18, hspace=0.25)
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 2, sharex=True)
    if title:
        fig.suptitle(title, fontsize=11)

    ax = axes[0, 0]
    ax.plot(t, s["depth_m"], color="tab:blue")
    ax.invert_yaxis()
    ax.set_ylabel("depth (m)")
    ax.set_title("depth")

    ax = axes[0, 1]
    for col, label in (("roll_deg", "roll"), ("pitch_deg", "pitch"), ("heading_deg", "heading")):
        ax.plot(t, s[col], label=label)
    ax.set_ylabel("deg")
    ax.set_title("attitude")
    ax.legend(loc="best", fontsize=8)

    ax = axes[1, 0]
    for name, color in (("delta_r", "tab:blue"), ("delta_d", "tab:orange")):
        ax.plot(t, s[f"ref_{name}_deg"], "--", color=color, label=f"{name} commanded")
        ax.plot(t, s[f"{name}_deg"], color=color, label=f"{name} achieved")
    _shade(ax, t, s["saturated"] > 0.5)
    ax.set_ylabel("deg")
    ax.set_title("thrust angles (shaded: tilt-saturated)")
    ax.legend(loc="best", fontsize=8)

    ax = axes[1, 1]
    for i, color in zip((1, 2, 3), ("tab:blue", "tab:orange", "tab:green")):
        ax.plot(t, s[f"theta{i}_ref_rad"], "--", color=color, lw=1)
        ax.plot(t, s[f"theta{i}_rad"], color=color, label=f"theta{i}")
    ax.set_ylabel("rad")
    ax.set_title("actuator angles (dashed: reference)")
    ax.legend(loc="best", fontsize=8)

    ax = axes[2, 0]
    ax.plot(t, s["screw_cmd_rad_s"], "--", color="tab:gray", label="commanded")
    ax.plot(t, s["screw_speed_rad_s"], color="tab:purple", label="shaft")
    ax.set_ylabel("rad/s")
    ax.set_xlabel("t (s)")
    ax.set_title("screw speed")
    ax.legend(loc="best", fontsize=8)

    ax = axes[2, 1]
    floor = 1e-10  # the assembled start is exact; keep the axis on the run
    for col, label in (("closure_leg2_rad", "wrist leg 2"), ("closure_leg3_rad", "wrist leg 3"),
                       ("closure_drive_rad", "Cardan drive")):
        ax.semilogy(t, np.maximum(s[col], floor), label=label)
    ax.set_ylabel("rad")
    ax.set_xlabel("t (s)")
    ax.set_title("loop-closure error")
    ax.legend(loc="best", fontsize=8)

    for a in axes.flat:
        a.grid(True, alpha=0.3)
    fig.savefig(str(path))
