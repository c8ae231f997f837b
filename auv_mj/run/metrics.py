"""Summary metrics of a run, computed from its logged time series.

Their time resolution is the log rate. :data:`METRICS` are the scenario's
expectation metrics; :data:`GUIDANCE_METRICS` those of guided missions. Both are
computed without holding the whole series: :class:`SeriesMetrics` is fed it chunk by
chunk (the run's :meth:`auv_mj.run.telemetry.Simulation.chunks`), and the guidance
log is read back in chunks too.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from auv_mj.base.frames import wrap_deg
from auv_mj.control import guidance as gd
from auv_mj.control.guidance.analysis import StepTracker


class _Acc:
    """A metric's state over the chunks of a window: ``add(a, m, first)`` with a
    chunk's columns ``a``, its samples in the window ``m`` (at least one) and the
    series' first sample ``first`` (column -> value); ``value()`` at the end."""

    def add(self, a, m, first) -> None:  # pragma: no cover - each kind has its own
        raise NotImplementedError

    def value(self) -> float:  # pragma: no cover
        raise NotImplementedError


def _nanmax(old, new):
    """The running largest value, NaN if any was (as ``np.max`` over the whole)."""
    return new if old is None else np.maximum(old, new)


class _Reduce(_Acc):
    """max / min of ``f(a)[m]`` over the window, NaN-propagating as ``np.max``."""

    def __init__(self, f, how=np.max):
        self.f, self.how, self.v = f, how, None

    def add(self, a, m, first):
        v = self.how(self.f(a, first)[m])
        if self.v is None:
            self.v = v
        elif self.how is np.min:
            self.v = np.minimum(self.v, v)
        else:
            self.v = np.maximum(self.v, v)

    def value(self):
        return float(self.v)


class _Final(_Acc):
    def __init__(self, f):
        self.f, self.v = f, None

    def add(self, a, m, first):
        self.v = self.f(a, first)[m][-1]

    def value(self):
        return float(self.v)


class _MeanOf(_Acc):
    """mean of ``f(a)[m]`` (``square``: rms); a window of one chunk gives exactly
    ``np.mean``'s figure (the same pairwise sum, divided once)."""

    def __init__(self, f, square=False):
        self.f, self.square, self.sum, self.n = f, square, None, 0

    def add(self, a, m, first):
        x = self.f(a, first)[m]
        if self.square:
            x = x ** 2
        part = np.add.reduce(x, dtype=np.float64)
        self.sum = part if self.sum is None else self.sum + part
        self.n += len(x)

    def value(self):
        mean = self.sum / self.n
        return float(np.sqrt(mean) if self.square else mean)


class _MaxOf3(_Acc):
    """max over the three wrist motors (or joints) of max |column|."""

    def __init__(self, pattern):
        self.cols = [pattern.format(i) for i in (1, 2, 3)]
        self.v = [None, None, None]

    def add(self, a, m, first):
        self.v = [_nanmax(old, np.abs(a[c][m]).max()) for old, c in zip(self.v, self.cols)]

    def value(self):
        return float(max(self.v))


class _Distance(_Acc):
    """Path length: the sum of the steps between consecutive samples of the window."""

    def __init__(self):
        self.last, self.sum, self.n = None, None, 0

    def add(self, a, m, first):
        p = np.stack([a["hull_x_m"], a["hull_y_m"], a["hull_z_m"]], axis=1)[m]
        self.n += len(p)
        q = p if self.last is None else np.vstack([self.last, p])
        if len(q) > 1:
            part = np.linalg.norm(np.diff(q, axis=0), axis=1).sum()
            self.sum = part if self.sum is None else self.sum + part
        self.last = p[-1:]

    def value(self):
        return float(self.sum) if self.n > 1 else 0.0


def _col(name):
    return lambda a, first: a[name]


def _abs(name):
    return lambda a, first: np.abs(a[name])


def _lateral(a, first):
    psi = math.radians(first["heading_deg"])
    return np.abs(-(a["hull_x_m"] - first["hull_x_m"]) * math.sin(psi)
                  + (a["hull_y_m"] - first["hull_y_m"]) * math.cos(psi))


@dataclass(frozen=True)
class Metric:
    """A scalar computed from the logged time series over a window of samples.

    ``make()`` returns a fresh accumulator, fed the series chunk by chunk (see
    :class:`SeriesMetrics`); :meth:`func` is the metric of whole arrays.
    """

    doc: str
    make: Callable[[], _Acc]

    def func(self, series: dict[str, np.ndarray], mask: np.ndarray) -> float:
        """The metric of the samples ``mask`` of the whole series (column -> array)."""
        acc = self.make()
        acc.add(series, mask, {c: v[0] for c, v in series.items()})
        return acc.value()


def _max(col):
    return lambda: _Reduce(_col(col))


def _absmax(col):
    return lambda: _Reduce(_abs(col))


def _final(col):
    return lambda: _Final(_col(col))


def _rms(col):
    return lambda: _MeanOf(_col(col), square=True)


def _mean(col):
    return lambda: _MeanOf(_col(col))


def _fraction(col, test):
    return lambda: _MeanOf(lambda a, first: test(a[col]))


def _motors_absmax(suffix):
    return lambda: _MaxOf3("motor{}_" + suffix)


def _tracking():
    return _MaxOf3("theta{}_error_rad")


def _depth_change():
    return _Reduce(lambda a, first: np.abs(a["depth_m"] - first["depth_m"]))


class _HeadingChange(_Acc):
    def __init__(self):
        self.last = self.first = None

    def add(self, a, m, first):
        self.last, self.first = a["heading_deg"][m][-1], first["heading_deg"]

    def value(self):
        return float(wrap_deg(self.last - self.first))


def _heading_change():
    return _HeadingChange()


_M = Metric


METRICS: dict[str, Metric] = {
    "max_closure_wrist_rad": _M(
        "largest wrist loop-closure angle, legs 2 and 3 (rad)", _max("closure_wrist_rad")),
    "max_closure_drive_rad": _M(
        "largest Cardan drive closure angle (rad)", _max("closure_drive_rad")),
    "max_thrust_error_deg": _M(
        "largest angle between the (saturated) commanded and the achieved thrust axis (deg)",
        _max("thrust_error_deg")),
    "rms_thrust_error_deg": _M("rms of that angle (deg)", _rms("thrust_error_deg")),
    "max_tracking_error_rad": _M(
        "largest actuator tracking error |theta_ref - theta| (rad)", _tracking),
    "saturation_fraction": _M(
        "fraction of samples whose thrust command was tilt-saturated", _mean("saturated")),
    "final_depth_m": _M("depth at the last sample (m)", _final("depth_m")),
    "max_depth_m": _M("largest depth (m)", _max("depth_m")),
    "min_depth_m": _M("smallest depth (m)", lambda: _Reduce(_col("depth_m"), np.min)),
    "max_depth_change_m": _M("largest |depth - initial depth| (m)", _depth_change),
    "max_abs_roll_deg": _M("largest |roll| (deg)", _absmax("roll_deg")),
    "max_abs_pitch_deg": _M("largest |pitch| (deg)", _absmax("pitch_deg")),
    "final_heading_deg": _M("heading at the last sample (deg)", _final("heading_deg")),
    "heading_change_deg": _M(
        "heading change from t = 0 to the last sample, wrapped (deg)", _heading_change),
    "final_speed_m_s": _M("speed over ground at the last sample (m/s)", _final("speed_m_s")),
    "mean_speed_m_s": _M("mean speed over ground (m/s)", _mean("speed_m_s")),
    "max_lateral_offset_m": _M(
        "largest distance from the line through the initial position along the initial"
        " heading (m)", lambda: _Reduce(_lateral)),
    "distance_m": _M("path length travelled (m)", _Distance),
    "final_screw_speed_rad_s": _M(
        "shaft speed at the last sample (rad/s)", _final("screw_speed_rad_s")),
    "max_axis_error_deg": _M(
        "largest |propeller-axis error| out of the plane of the ideal trajectory (paper"
        " sec. 6.1; deg)", _absmax("axis_error_deg")),
    "rms_axis_error_deg": _M("rms of that error (deg)", _rms("axis_error_deg")),
    "max_desired_axis_error_deg": _M(
        "largest angle between the achieved axis and the thrust direction the mission"
        " asked for, before the limits and the paper spin mode's precession (deg)",
        _max("desired_axis_error_deg")),
    "max_condition_number": _M(
        "largest condition number of the commanded wrist pose",
        _max("condition_number")),
    "max_achieved_condition_number": _M(
        "largest condition number of the wrist pose actually reached",
        _max("achieved_condition_number")),
    "rate_limited_fraction": _M(
        "fraction of samples whose rate or acceleration feed-forward was clipped (the"
        " command asked more of the joints than they can do)", _mean("rate_limited")),
    "max_mission_lag_s": _M(
        "how far the wrist's command fell behind real time (s): the time-scaling"
        " governor slowed it where the joints could not follow (0 without)",
        _max("mission_lag_s")),
    "governed_fraction": _M(
        "fraction of samples with the wrist's command slowed by the governor",
        _fraction("wrist_pace", lambda x: x < 1.0)),
    "max_servo_current_a": _M(
        "largest |armature current| of the three wrist motors (A)", _motors_absmax("current_a")),
    "max_servo_voltage_v": _M(
        "largest |armature voltage| of the three wrist motors (V)", _motors_absmax("voltage_v")),
    "servo_saturation_fraction": _M(
        "fraction of samples with a wrist motor's voltage clamped (supply or current limit)",
        _fraction("servo_saturated", lambda x: x > 0)),
    "mean_roll_deg": _M("mean roll (deg)", _mean("roll_deg")),
    "mean_duct_rate_rpm": _M(
        "mean measured duct spin relative to the hull about its axis (rpm)",
        _mean("duct_rate_rpm")),
}
"""Metric name -> definition; the names ``[[expect]]`` accepts."""


GUIDANCE_METRICS: dict[str, str] = {
    "cross_track_rms_m": "rms distance from the path, every guidance period with a path"
                         " (m; station keeping: the distance from the point)",
    "cross_track_max_m": "largest of that distance (m)",
    "step_rise_max_s": "largest 10-90 % rise time over the mission's steps (s;"
                       " depth_steps and heading_steps; none if a step never gets to"
                       " 90 %)",
    "step_overshoot_max_pct": "largest overshoot over the mission's steps (% of the step)",
    "step_settling_max_s": "longest settling time into 5 % of the step (s; none if a"
                           " step never settles before the next)",
    "line_cross_track_rms_m": "rms cross-track error on the survey lines only, turns left"
                              " out (m)",
    "line_cross_track_max_m": "largest cross-track error on the survey lines (m)",
    "depth_error_rms_m": "rms of depth - desired depth (m)",
    "depth_error_max_m": "largest |depth - desired depth| (m)",
    "heading_error_rms_deg": "rms of heading - desired heading, wrapped (deg)",
    "heading_error_max_deg": "largest |heading - desired heading| (deg)",
    "roll_rms_deg": "rms roll over the guidance periods (deg)",
    "speed_error_rms_m_s": "rms of surge through the water - desired speed (m/s)",
    "time_to_complete_s": "first time the mission is complete (s; none if never)",
    "saturated_pct": "% of guidance periods whose thrust command was cone- or rate-limited",
    "cone_limited_pct": "% of guidance periods limited to the wrist's cone",
    "rate_limited_pct": "% of guidance periods whose thrust angles were rate limited",
    "max_tilt_deg": "largest commanded thrust tilt (deg)",
    "screw_energy_j": "energy drawn by the screw motor, motor torque x shaft speed (J)",
    "servo_energy_j": "energy drawn by the three wrist motors, sum of voltage x current (J)",
}
"""Guided missions' metric name -> description (``summary.json``'s ``guidance_metrics``,
from :meth:`auv_mj.control.guidance.MissionLog.summary` and the logged motor powers); names
``[[expect]]`` accepts with a ``[mission] type``."""


GUIDANCE_COLUMNS = (
    "heading_d_deg", "depth_d_m", "speed_d_m_s", "pitch_d_deg", "cross_track_m",
    "segment", "survey", "guid_saturated", "guid_cone_limited", "guid_rate_limited",
    "guid_speed_limited", "mission_done",
)
"""The time-series columns of a guided run (group ``guidance``): the guidance's last
set-points and flags (cross_track_m is NaN without a path, segment -1)."""


STEP_CHANNELS = {"depth_steps": "depth", "heading_steps": "heading"}
"""The guided mission types whose summary gets step-response figures, and the channel."""


class _Energy:
    """:func:`auv_mj.control.guidance.energy` of a power fed in chunks (the trapezoid
    across each chunk boundary included)."""

    def __init__(self):
        self.t = self.p = None
        self.sum = None
        self.n = 0

    def add(self, t: np.ndarray, power: np.ndarray) -> None:
        if len(t) == 0:
            return
        p = np.maximum(np.asarray(power, dtype=float), 0.0)
        self.n += len(t)
        if self.t is not None:
            t, p = np.r_[self.t, t], np.r_[self.p, p]
        if len(t) > 1:
            part = np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t))
            self.sum = part if self.sum is None else self.sum + part
        self.t, self.p = t[-1:], p[-1:]

    def value(self) -> float:
        return float(self.sum) if self.n > 1 else 0.0


class SeriesMetrics:
    """Every :data:`METRICS` entry, and the guided runs' motor energies, over a time
    series fed in chunks, for several windows at once; memory does not grow with the
    series.

    ``update(chunk)`` with column name -> 1-D array (equal lengths, in time order,
    e.g. :meth:`auv_mj.run.telemetry.Simulation.chunks`); then :meth:`metrics` and
    :meth:`energies` for any of ``windows`` (a window ``after_s`` holds the samples
    with ``t >= after_s``). Maxima, minima and last values are exact; sums (means, rms,
    path length, energy) are carried over from chunk to chunk, so a series of one chunk
    gives exactly the figures of its whole arrays and a longer one the same up to the
    rounding of the sums.
    """

    def __init__(self, windows=(0.0,)):
        self.windows = tuple(sorted({float(w) for w in windows} | {0.0}))
        self._acc = {w: {k: m.make() for k, m in METRICS.items()} for w in self.windows}
        self._seen = dict.fromkeys(self.windows, False)
        self._energy: dict[float, dict[str, _Energy]] = {w: {} for w in self.windows}
        self._first: dict[str, float] | None = None
        self.columns: set[str] = set()
        self.rows = 0

    def update(self, a: dict[str, np.ndarray]) -> None:
        t = a["t_s"]
        if len(t) == 0:
            return
        if self._first is None:
            self._first = {c: v[0] for c, v in a.items()}
            self.columns = set(a)
        self.rows += len(t)
        power = {}
        if {"screw_motor_torque_nm", "screw_speed_rad_s"} <= self.columns:
            power["screw"] = lambda: a["screw_motor_torque_nm"] * a["screw_speed_rad_s"]
        for i in (1, 2, 3):
            if {f"motor{i}_voltage_v", f"motor{i}_current_a"} <= self.columns:
                power[f"motor{i}"] = (lambda i=i: a[f"motor{i}_voltage_v"]
                                      * a[f"motor{i}_current_a"])
        with np.errstate(all="ignore"):
            computed = {k: f() for k, f in power.items()}
            for w in self.windows:
                m = t >= w - 1e-12
                if not m.any():
                    continue
                self._seen[w] = True
                for acc in self._acc[w].values():
                    acc.add(a, m, self._first)
                energy = self._energy[w]
                for k, p in computed.items():
                    energy.setdefault(k, _Energy()).add(t[m], p[m])

    def _window(self, after_s: float) -> float:
        w = float(after_s)
        if w not in self._acc:
            raise KeyError(f"SeriesMetrics: no window after_s = {after_s!r} (it has"
                           f" {list(self.windows)})")
        return w

    def metrics(self, after_s: float = 0.0) -> dict[str, float]:
        """Every metric over the window (NaN when it has no samples)."""
        w = self._window(after_s)
        if not self._seen[w]:
            return dict.fromkeys(METRICS, math.nan)
        with np.errstate(all="ignore"):
            return {k: acc.value() for k, acc in self._acc[w].items()}

    def energies(self, after_s: float = 0.0) -> dict[str, float]:
        """``screw_energy_j`` and ``servo_energy_j`` over the window, where the series
        has the columns (:func:`auv_mj.control.guidance.energy`: the power drawn)."""
        e = self._energy[self._window(after_s)]
        out = {}
        if {"screw_motor_torque_nm", "screw_speed_rad_s"} <= self.columns:
            out["screw_energy_j"] = e["screw"].value() if "screw" in e else 0.0
        if all({f"motor{i}_voltage_v", f"motor{i}_current_a"} <= self.columns
               for i in (1, 2, 3)):
            out["servo_energy_j"] = sum(e[f"motor{i}"].value() if f"motor{i}" in e else 0.0
                                        for i in (1, 2, 3))
        return out


def _one_chunk(series: dict[str, np.ndarray], after_s: float) -> SeriesMetrics:
    acc = SeriesMetrics((after_s,))
    acc.update(series)
    return acc


class _Unwrap:
    """``np.unwrap`` of a series fed in chunks: the same values (the corrections'
    running sum carried over in the same order)."""

    def __init__(self):
        self.last = None
        self.correction = 0.0

    def __call__(self, p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        if len(p) == 0:
            return p.copy()
        q = p if self.last is None else np.r_[self.last, p]
        dd = np.diff(q)
        period = 2 * np.pi
        high = period / 2
        low = -high
        ddmod = np.mod(dd - low, period) + low
        np.copyto(ddmod, high, where=(ddmod == low) & (dd > 0))
        ph = ddmod - dd
        np.copyto(ph, 0, where=abs(dd) < period / 2)
        cum = np.cumsum(np.r_[self.correction, ph])[1:]
        up = p.copy()
        if self.last is None:
            up[1:] = p[1:] + cum
        else:
            up[:] = p + cum
        if len(cum):
            self.correction = cum[-1]
        self.last = p[-1]
        return up


def _step_figures(log: gd.MissionLog, after_s: float, steps: str,
                  chunk_rows: int | None = None) -> dict[str, float] | None:
    """The worst step response of the channel over the log's periods at
    ``t >= after_s`` (:class:`auv_mj.control.guidance.analysis.StepTracker`: the figures
    of :func:`auv_mj.control.guidance.step_metrics` on the whole log, read in chunks);
    None with fewer than two periods."""
    tracker = StepTracker(min_step=0.1 if steps == "depth" else 1.0)
    unwrap_ref, unwrap_y = _Unwrap(), _Unwrap()
    offset = None
    for a in log.chunks(chunk_rows):
        w = a["t"] >= after_s - 1e-12
        if not w.any():
            continue
        if steps == "depth":
            ref, y = a["depth_d"][w], a["depth"][w]
        else:
            ref = np.degrees(unwrap_ref(a["heading_d"][w]))
            y = np.degrees(unwrap_y(a["heading"][w]))
            if offset is None:  # the heading on the reference's branch at the start
                offset = 360.0 * np.round((ref[:1] - y[:1]) / 360.0)
            y += offset
        tracker.update(a["t"][w], ref, y)
    return tracker.result() if tracker.samples > 1 else None


def guidance_metrics(log: gd.MissionLog, series: dict[str, np.ndarray] | SeriesMetrics,
                     after_s: float = 0.0, steps: str | None = None) -> dict[str, float]:
    """Every :data:`GUIDANCE_METRICS` entry over the samples with ``t >= after_s``.

    ``series``: the time series (column -> array), or a :class:`SeriesMetrics` that has
    been fed it with this window (the motor energies come from it). ``steps``
    (``"depth"`` or ``"heading"``, :data:`STEP_CHANNELS`): also the worst step response
    of that channel (:func:`auv_mj.control.guidance.step_metrics` on the guidance log,
    read back in chunks; steps above 0.1 m or 1 deg); otherwise those entries are nan.
    """
    out = dict.fromkeys(GUIDANCE_METRICS, math.nan)
    with np.errstate(all="ignore"):
        out.update({k: v for k, v in log.summary(after_s).items() if k in out})
        if steps is not None:
            st = _step_figures(log, after_s, steps)
            if st is not None:
                out["step_rise_max_s"] = st["rise_max_s"]
                out["step_overshoot_max_pct"] = st["overshoot_max_pct"]
                out["step_settling_max_s"] = st["settling_max_s"]
        acc = series if isinstance(series, SeriesMetrics) else _one_chunk(series, after_s)
        out.update(acc.energies(after_s))
    return out


def compute_metrics(series: dict[str, np.ndarray] | SeriesMetrics,
                    after_s: float = 0.0) -> dict[str, float]:
    """Every metric over the samples with ``t >= after_s`` (NaN when there are none).

    ``series``: the time series (column -> array), or a :class:`SeriesMetrics` that has
    been fed it in chunks with this window."""
    if isinstance(series, SeriesMetrics):
        return series.metrics(after_s)
    return _one_chunk(series, after_s).metrics(after_s)
