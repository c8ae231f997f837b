"""Metrics of guided runs: step responses, energy, rms and the per-period
:class:`MissionLog` with its summary; :class:`RowStore`, the bounded-memory row store
the log (and the run's time series, :class:`auv_mj.run.telemetry.SeriesStore`) keep
their rows in, and :class:`StepTracker`, :func:`step_metrics` fed in chunks."""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from auv_mj.control.guidance.types import _TWO_PI, ControlCommand, Measurement

__all__ = [
    "MissionLog",
    "RowStore",
    "StepResponse",
    "StepTracker",
    "energy",
    "rms",
    "step_metrics",
    "step_response",
]


@dataclass(frozen=True, slots=True)
class StepResponse:
    """Step-response figures (times in s from the step, overshoot in % of the step).

    Attributes:
        rise_time: 10 % to 90 % of the step (nan if 90 % is never reached).
        overshoot: peak beyond the final value, % of the step size (>= 0).
        settling_time: last time outside the band around the target (nan if it
            never settles within the record).
        final_error: target minus the last sample (same unit as the signal).
        peak: the extreme value reached in the step's direction.
    """

    rise_time: float
    overshoot: float
    settling_time: float
    final_error: float
    peak: float


def step_response(t, y, *, t_step: float, y0: float, y1: float,
                  band: float = 0.05) -> StepResponse:
    """Figures of a step from y0 to y1 at t_step, from samples (t, y) after it.

    Args:
        band: settling band, as a fraction of |y1 - y0| (default 5 %).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    keep = t >= t_step
    t, y = t[keep] - t_step, y[keep]
    h = y1 - y0
    if h == 0.0 or len(t) == 0:
        raise ValueError("step_response: expected a non-zero step and samples after it")
    f = (y - y0) / h  # normalized 0 -> 1
    def first(level):
        idx = np.flatnonzero(f >= level)
        return float(t[idx[0]]) if len(idx) else math.nan
    rise = first(0.9) - first(0.1)
    peak_f = float(f.max())
    over = max(0.0, peak_f - 1.0) * 100.0
    outside = np.flatnonzero(np.abs(f - 1.0) > band)
    if len(outside) == 0:
        settle = 0.0
    elif outside[-1] == len(f) - 1:
        settle = math.nan
    else:
        settle = float(t[outside[-1] + 1])
    return StepResponse(rise_time=rise, overshoot=over, settling_time=settle,
                        final_error=float(y1 - y[-1]), peak=float(y0 + peak_f * h))


def step_metrics(t, reference, y, *, min_step: float) -> dict[str, float]:
    """The worst figures over the steps of a piecewise-constant reference.

    A step is a sample where ``reference`` jumps by more than ``min_step``; its
    response (:func:`step_response`) runs until the next step or the end of the
    record. Angles must be unwrapped by the caller.

    Returns:
        ``rise_max_s``, ``overshoot_max_pct``, ``settling_max_s`` and ``count``; the
        first three are nan when there is no step, or when a step never reaches 90 %
        (rise) or never settles (settling) within its window, so that a bound on them
        fails instead of passing on the steps that did.
    """
    t = np.asarray(t, dtype=float)
    ref = np.asarray(reference, dtype=float)
    y = np.asarray(y, dtype=float)
    jumps = np.flatnonzero(np.abs(np.diff(ref)) > min_step) + 1
    out = {"rise_max_s": math.nan, "overshoot_max_pct": math.nan,
           "settling_max_s": math.nan, "count": float(len(jumps))}
    if len(jumps) == 0:
        return out
    ends = list(jumps[1:]) + [len(t)]
    figs = [step_response(t[i:e], y[i:e], t_step=float(t[i]), y0=float(ref[i - 1]),
                          y1=float(ref[i])) for i, e in zip(jumps, ends)]
    out["rise_max_s"] = max(f.rise_time for f in figs)  # nan if any is nan
    out["overshoot_max_pct"] = max(f.overshoot for f in figs)
    out["settling_max_s"] = max(f.settling_time for f in figs)
    if any(math.isnan(f.rise_time) for f in figs):
        out["rise_max_s"] = math.nan
    if any(math.isnan(f.settling_time) for f in figs):
        out["settling_max_s"] = math.nan
    return out


def energy(t, power, *, regenerative: bool = False) -> float:
    """Energy (J) of a sampled power (W) by the trapezoid rule.

    With ``regenerative`` False (the default) only the power drawn counts (a
    negative sample, a motor braking into a supply that cannot take it back, is
    zero). For the screw: power = motor torque x shaft speed; for the wrist motors:
    the sum of armature voltage x current.
    """
    t = np.asarray(t, dtype=float)
    p = np.asarray(power, dtype=float)
    if not regenerative:
        p = np.maximum(p, 0.0)
    if len(t) < 2:
        return 0.0
    return float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t)))


def rms(x) -> float:
    """Root mean square, ignoring NaNs (nan if empty)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if len(x) else math.nan


class RowStore:
    """Append-only rows of ``width`` float64 values, held in bounded memory.

    Rows go into a block of ``block_rows``; a full block is kept in memory while the
    store holds at most ``spill_rows`` rows, and from then on every block (the ones
    held first) is written to an anonymous temporary file in ``directory`` (default:
    the system's temporary folder; the file has no name and disappears with the store
    or the process). So a store holds at most ``max(spill_rows, 0) + block_rows`` rows
    in memory however many it is given; :attr:`peak_held` says how many it held.

    Reading back is bounded too: :meth:`chunks` yields the rows in order, at most
    ``rows`` (default :attr:`CHUNK_ROWS`) at a time, each a fresh array read from the
    file. :meth:`array` is every row at once: an ordinary array while they are all in
    memory, else (once :meth:`seal` has written the last block) a read-only memory map
    of the file, which costs memory only for the parts that are read.

    The values are the rows' as float64 (``np.array(rows, dtype=float)`` gives the
    same array). A store pickles as the in-memory store of its rows.
    """

    BLOCK_ROWS = 1024
    SPILL_ROWS = 16384
    CHUNK_ROWS = 16384

    def __init__(self, width: int, *, directory: str | os.PathLike | None = None,
                 spill_rows: int | None = None, block_rows: int | None = None):
        self.width = int(width)
        self.block_rows = int(block_rows or type(self).BLOCK_ROWS)
        self.spill_rows = int(type(self).SPILL_ROWS if spill_rows is None else spill_rows)
        self.directory = directory
        self._block = np.empty((self.block_rows, self.width))
        self._n = 0  # rows in the current block
        self._held: list[np.ndarray] = []  # full blocks kept in memory (never spilled)
        self._held_rows = 0
        self._file = None  # the spill file, once the store has spilled
        self._on_disk = 0  # rows in it
        self._sealed = False
        self._map: np.ndarray | None = None
        self.peak_held = 0  # the most rows held in memory at once

    # -- writing --------------------------------------------------------------------
    def append(self, row) -> None:
        """Add one row (a sequence of ``width`` numbers)."""
        if self._sealed:
            raise ValueError("RowStore.append: the store is sealed")
        self._block[self._n] = row
        self._n += 1
        if self._n == self.block_rows:
            self._flush_block()

    def _emit(self, block: np.ndarray) -> None:
        """Called with each block of rows as it leaves the current block (for writers
        that stream the rows elsewhere too)."""

    def _flush_block(self) -> None:
        n = self._n
        if n == 0:
            return
        self.peak_held = max(self.peak_held, self._held_rows + n)
        full = n == self.block_rows
        block = self._block if full else self._block[:n].copy()
        self._emit(block)
        if self._file is None and self._held_rows + n <= self.spill_rows:
            self._held.append(block)
            self._held_rows += n
            if full:
                self._block = np.empty((self.block_rows, self.width))
        else:
            if self._file is None:
                # lives as long as the store (closed by close() or with it)
                self._file = tempfile.TemporaryFile(  # noqa: SIM115
                    dir=self.directory, prefix=".rows-")
                for b in self._held:
                    self._write(b)
                self._held, self._held_rows = [], 0
            self._write(block)
        self._n = 0

    def _write(self, block: np.ndarray) -> None:
        self._file.write(np.ascontiguousarray(block, dtype=float).data)
        self._on_disk += len(block)

    def seal(self) -> np.ndarray:
        """No more rows: write out the last block, and return :meth:`array`."""
        if not self._sealed:
            self._flush_block()
            if self._file is not None:
                self._file.flush()
            self._sealed = True
        return self.array()

    def close(self) -> None:
        """Let the spill file go (a memory map from :meth:`array` stays readable)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    # -- reading --------------------------------------------------------------------
    def __len__(self) -> int:
        return self._on_disk + self._held_rows + self._n

    @property
    def spilled(self) -> bool:
        """Whether rows went to the spill file."""
        return self._on_disk > 0

    def chunks(self, rows: int | None = None) -> Iterator[np.ndarray]:
        """The rows in order, at most ``rows`` at a time (fresh arrays)."""
        size = max(1, int(rows or self.CHUNK_ROWS))
        if self._on_disk:
            if self._file is None:
                raise ValueError("RowStore.chunks: the store is closed")
            self._file.flush()
            fd = self._file.fileno()
            done, step = 0, self.width * 8
            while done < self._on_disk:
                k = min(size, self._on_disk - done)
                buf = np.empty((k, self.width))
                view, at = memoryview(buf).cast("B"), done * step
                got = 0
                while got < len(view):
                    n = os.preadv(fd, [view[got:]], at + got)
                    if n <= 0:
                        raise OSError(f"RowStore: the spill file ended at row {done}")
                    got += n
                yield buf
                done += k
        parts = self._held + ([self._block[: self._n]] if self._n else [])
        while parts:
            take, k = [], 0
            while parts and k < size:
                p = parts[0]
                if k + len(p) <= size:
                    take.append(p)
                    k += len(p)
                    parts.pop(0)
                else:
                    take.append(p[: size - k])
                    parts[0] = p[size - k:]
                    k = size
            yield np.concatenate(take) if len(take) > 1 else take[0].copy()

    def array(self) -> np.ndarray:
        """Every row, shape (len, width): in memory while the store never spilled,
        else (sealed) a read-only memory map of the spill file."""
        if self._on_disk and self._sealed:
            if self._map is None:
                self._map = np.memmap(self._file, dtype=float, mode="r",
                                      shape=(self._on_disk, self.width))
            return self._map
        parts = list(self.chunks(len(self) or 1))
        if not parts:
            return np.empty((0, self.width))
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    # -- pickling: the rows, in memory ----------------------------------------------
    def __getstate__(self) -> dict:
        return {"width": self.width, "block_rows": self.block_rows,
                "spill_rows": self.spill_rows, "sealed": self._sealed,
                "rows": np.array(self.array()), "peak_held": self.peak_held}

    def __setstate__(self, state: dict) -> None:
        RowStore.__init__(self, state["width"], spill_rows=state["spill_rows"],
                          block_rows=state["block_rows"])
        rows = state["rows"]
        if len(rows):
            self._held, self._held_rows = [rows], len(rows)
        self._sealed = state["sealed"]
        self.peak_held = state["peak_held"]


class StepTracker:
    """:func:`step_metrics` over samples fed in chunks, in time order: the same
    figures, from a state of a few numbers per step (no samples kept).

    ``update(t, reference, y)`` with equal-length arrays; :meth:`result` the
    dictionary :func:`step_metrics` returns for the concatenated samples.
    """

    def __init__(self, *, min_step: float, band: float = 0.05):
        self.min_step = float(min_step)
        self.band = float(band)
        self.count = 0
        self.samples = 0
        self._prev_ref: float | None = None
        self._step: dict | None = None  # the step being followed
        self._rise_max = self._over_max = self._settle_max = None
        self._rise_nan = self._settle_nan = False

    def update(self, t, reference, y) -> None:
        t = np.asarray(t, dtype=float)
        ref = np.asarray(reference, dtype=float)
        y = np.asarray(y, dtype=float)
        if len(t) == 0:
            return
        self.samples += len(t)
        if self._prev_ref is None:
            jumps = np.flatnonzero(np.abs(np.diff(ref)) > self.min_step) + 1
        else:
            jumps = np.flatnonzero(np.abs(np.diff(np.r_[self._prev_ref, ref])) > self.min_step)
        prev = self._prev_ref
        bounds = list(jumps) + [len(t)]
        start = 0
        for j, end in zip([None] + list(jumps), bounds):
            if j is not None:  # a new step at sample j
                self._close()
                y0 = float(ref[j - 1]) if j > 0 else prev
                self._step = {"t": float(t[j]), "y0": y0, "y1": float(ref[j]),
                              "first10": None, "first90": None, "peak": None,
                              "outside": False, "pending": False, "settle": 0.0}
                self.count += 1
                start = j
            if self._step is not None and end > start:
                self._follow(t[start:end], y[start:end])
            start = end
        self._prev_ref = float(ref[-1])

    def _follow(self, t: np.ndarray, y: np.ndarray) -> None:
        s = self._step
        tt = t - s["t"]
        f = (y - s["y0"]) / (s["y1"] - s["y0"])  # as step_response normalizes
        for level, key in ((0.1, "first10"), (0.9, "first90")):
            if s[key] is None:
                idx = np.flatnonzero(f >= level)
                if len(idx):
                    s[key] = float(tt[idx[0]])
        peak = np.max(f)
        s["peak"] = peak if s["peak"] is None else np.maximum(s["peak"], peak)
        out = np.flatnonzero(np.abs(f - 1.0) > self.band)
        if len(out):
            s["outside"] = True
            if out[-1] == len(f) - 1:
                s["pending"] = True  # settled only if a later sample is inside
            else:
                s["settle"], s["pending"] = float(tt[out[-1] + 1]), False
        elif s["pending"]:
            s["settle"], s["pending"] = float(tt[0]), False

    def _close(self) -> None:
        s = self._step
        if s is None:
            return
        self._step = None
        first10 = math.nan if s["first10"] is None else s["first10"]
        first90 = math.nan if s["first90"] is None else s["first90"]
        rise = first90 - first10
        over = max(0.0, float(s["peak"]) - 1.0) * 100.0
        settle = (0.0 if not s["outside"] else math.nan if s["pending"] else s["settle"])
        self._rise_nan |= math.isnan(rise)
        self._settle_nan |= math.isnan(settle)
        self._rise_max = rise if self._rise_max is None else max(self._rise_max, rise)
        self._over_max = over if self._over_max is None else max(self._over_max, over)
        self._settle_max = (settle if self._settle_max is None
                            else max(self._settle_max, settle))

    def result(self) -> dict[str, float]:
        """:func:`step_metrics`'s dictionary for the samples so far (closes the last
        step: call it once, at the end)."""
        self._close()
        out = {"rise_max_s": math.nan, "overshoot_max_pct": math.nan,
               "settling_max_s": math.nan, "count": float(self.count)}
        if self.count:
            out["rise_max_s"] = math.nan if self._rise_nan else self._rise_max
            out["overshoot_max_pct"] = self._over_max
            out["settling_max_s"] = math.nan if self._settle_nan else self._settle_max
        return out


class _FiniteRms:
    """:func:`rms` (NaNs left out) over chunks."""

    def __init__(self):
        self.sum, self.n = None, 0

    def add(self, x: np.ndarray) -> None:
        x = x[np.isfinite(x)]
        if len(x):
            part = np.add.reduce(x * x)
            self.sum = part if self.sum is None else self.sum + part
            self.n += len(x)

    def value(self) -> float:
        return float(np.sqrt(self.sum / self.n)) if self.n else math.nan


class _FiniteMax:
    """The largest finite value over chunks (nan if none)."""

    def __init__(self):
        self.max = None

    def add(self, x: np.ndarray) -> None:
        x = x[np.isfinite(x)]
        if len(x):
            m = x.max()
            self.max = m if self.max is None else max(self.max, m)

    def value(self) -> float:
        return math.nan if self.max is None else float(self.max)


class _Mean:
    """The mean over chunks (nan if empty)."""

    def __init__(self):
        self.sum, self.n = None, 0

    def add(self, x: np.ndarray) -> None:
        if len(x):
            part = np.add.reduce(x)
            self.sum = part if self.sum is None else self.sum + part
            self.n += len(x)

    def value(self) -> float:
        return float(self.sum / self.n) if self.n else math.nan


class MissionLog:
    """Per-control-period record of a guided run and its summary metrics.

    ``record(m, cmd)`` after each :meth:`Guidance.update`; :meth:`summary` computes
    the metrics from the samples (optionally after a settling time), and
    :meth:`arrays` returns the columns. The rows are kept in a :class:`RowStore`
    (``store``; by default one that holds :attr:`RowStore.SPILL_ROWS` rows in memory
    and spills the rest to a temporary file), so a long mission's log does not grow in
    memory; :meth:`summary` and :meth:`chunks` read it back in bounded chunks.
    """

    COLUMNS = ("t", "x", "y", "depth", "roll", "pitch", "heading", "u",
               "delta_r", "delta_d", "screw_rpm", "heading_d", "depth_d", "speed_d",
               "pitch_d", "cross_track", "segment", "survey", "saturated",
               "cone_limited", "rate_limited", "speed_limited", "done")

    def __init__(self, store: RowStore | None = None):
        self.store = store if store is not None else RowStore(len(self.COLUMNS))

    def record(self, m: Measurement, cmd: ControlCommand) -> None:
        r = cmd.reference
        self.store.append((
            m.t, m.x, m.y, m.depth, m.roll, m.pitch, m.heading, m.u,
            cmd.delta_r, cmd.delta_d, cmd.screw_rpm, r.heading, r.depth, r.speed,
            cmd.pitch_d, r.cross_track, float(r.segment), float(r.survey),
            float(cmd.saturated), float(cmd.cone_limited), float(cmd.rate_limited),
            float(cmd.speed_limited), float(r.done),
        ))

    def __len__(self) -> int:
        return len(self.store)

    @property
    def rows(self) -> list[tuple]:
        """Every row as a tuple of floats (all of them in memory: for short logs)."""
        return [tuple(r) for r in self.store.array().tolist()]

    def chunks(self, rows: int | None = None) -> Iterator[dict[str, np.ndarray]]:
        """The columns, at most ``rows`` samples at a time, in time order."""
        for a in self.store.chunks(rows):
            yield {c: a[:, i] for i, c in enumerate(self.COLUMNS)}

    def arrays(self) -> dict[str, np.ndarray]:
        """Every column whole (in memory; :meth:`chunks` reads in bounded pieces)."""
        a = self.store.array()
        return {c: a[:, i] for i, c in enumerate(self.COLUMNS)}

    def summary(self, after_s: float = 0.0, *, chunk_rows: int | None = None
                ) -> dict[str, float]:
        """Metrics over the samples at t >= after_s.

        Keys: ``cross_track_rms_m``, ``cross_track_max_m`` (every sample with a
        path), ``line_cross_track_rms_m``, ``line_cross_track_max_m`` (survey
        segments only, turns left out), ``depth_error_rms_m``,
        ``depth_error_max_m``, ``heading_error_rms_deg``, ``heading_error_max_deg``,
        ``roll_rms_deg``, ``speed_error_rms_m_s``, ``time_to_complete_s`` (first time
        ``done``, nan if never), ``saturated_pct``, ``cone_limited_pct``,
        ``rate_limited_pct``, ``max_tilt_deg`` (largest commanded thrust tilt).

        Computed chunk by chunk (``chunk_rows`` samples at a time, default
        :attr:`RowStore.CHUNK_ROWS`): sums and maxima carried over, so a log of one
        chunk gives exactly the figures of the whole arrays, and a longer one the same
        up to the rounding of its sums.
        """
        if len(self.store) == 0:
            return {}
        xte_rms, xte_max = _FiniteRms(), _FiniteMax()
        line_rms, line_max = _FiniteRms(), _FiniteMax()
        dz_rms, dz_max = _FiniteRms(), _FiniteMax()
        dpsi_rms, dpsi_max = _FiniteRms(), _FiniteMax()
        roll_rms, speed_rms, tilt_max = _FiniteRms(), _FiniteRms(), _FiniteMax()
        sat, cone, rate = _Mean(), _Mean(), _Mean()
        completed = math.nan
        for a in self.chunks(chunk_rows):
            if math.isnan(completed):
                done = np.flatnonzero(a["done"] > 0.5)
                if len(done):
                    completed = float(a["t"][done[0]])
            k = a["t"] >= after_s
            if not k.any():
                continue
            s = {c: v[k] for c, v in a.items()}
            xte = np.abs(s["cross_track"])
            xte_rms.add(xte)
            xte_max.add(xte)
            line = xte[s["survey"] > 0.5]
            line_rms.add(line)
            line_max.add(line)
            dz = s["depth"] - s["depth_d"]
            dz_rms.add(dz)
            dz_max.add(np.abs(dz))
            dpsi = np.degrees((s["heading"] - s["heading_d"] + math.pi) % _TWO_PI - math.pi)
            dpsi_rms.add(dpsi)
            dpsi_max.add(np.abs(dpsi))
            roll_rms.add(np.degrees(s["roll"]))
            speed_rms.add(s["u"] - s["speed_d"])
            sat.add(s["saturated"])
            cone.add(s["cone_limited"])
            rate.add(s["rate_limited"])
            tilt_max.add(np.degrees(np.arccos(np.clip(np.cos(s["delta_d"])
                                                      * np.cos(s["delta_r"]), -1.0, 1.0))))
        return {
            "cross_track_rms_m": xte_rms.value(),
            "cross_track_max_m": xte_max.value(),
            "line_cross_track_rms_m": line_rms.value(),
            "line_cross_track_max_m": line_max.value(),
            "depth_error_rms_m": dz_rms.value(),
            "depth_error_max_m": dz_max.value(),
            "heading_error_rms_deg": dpsi_rms.value(),
            "heading_error_max_deg": dpsi_max.value(),
            "roll_rms_deg": roll_rms.value(),
            "speed_error_rms_m_s": speed_rms.value(),
            "time_to_complete_s": completed,
            "saturated_pct": 100.0 * sat.value(),
            "cone_limited_pct": 100.0 * cone.value(),
            "rate_limited_pct": 100.0 * rate.value(),
            "max_tilt_deg": tilt_max.value(),
        }
