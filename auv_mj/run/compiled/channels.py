"""ctypes glue for the command channels' C twin (``auv_mj/control/_c/channels.c``).

:func:`channel_segments` packs a :class:`~auv_mj.control.commands.MissionExecutor`'s
rows into the flat segments ``channels.h`` reads; :class:`CompiledTimedChannels` and
:class:`CompiledGuidedChannels` hold the C object (``auv_channels_t*``, freed by
:meth:`~_CompiledChannels.close` or on garbage collection) and answer ``value`` and
``advance_spin`` as the Python channels do, to the bit
(``tests/test_compiled_channels.py``). For a guided mission the guidance stays in
Python: after each :meth:`GuidedChannels.update
<auv_mj.control.guidance.GuidedChannels.update>`, :func:`push_guided_ramp` copies the
new ramp into the C channels.

Units: times in s, channel values in the channels' units (deg, rpm), spin in rad.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from auv_mj.control.commands import CHANNELS, MissionExecutor, Sine
from auv_mj.plant import native

__all__ = [
    "SEGMENT_WIDTH",
    "CompiledGuidedChannels",
    "CompiledTimedChannels",
    "channel_index",
    "channel_segments",
    "push_guided_ramp",
]

SEGMENT_WIDTH = 8
"""Doubles per segment: channel, t0 (s), ramp_s (s), kind (0 constant, 1 sine), value or
amplitude, frequency_hz, phase_deg, offset (channels.h)."""

_Quad = ctypes.c_double * len(CHANNELS)
_BOUND: set[int] = set()  # id()s of the library objects whose prototypes are set


def _library() -> ctypes.CDLL:
    """The native library with the channels' prototypes set (raises NativeUnavailable)."""
    lib = native.library()
    if id(lib) not in _BOUND:
        p, d, i = ctypes.c_void_p, ctypes.c_double, ctypes.c_int
        for name, argtypes, restype in (
            ("auv_channels_timed", [p, i], p),
            ("auv_channels_guided", [d], p),
            ("auv_channels_free", [p], None),
            ("auv_channels_set_ramp", [p, d, p, p, i], None),
            ("auv_channels_value", [p, i, d], d),
            ("auv_channels_advance_spin", [p, d], d),
        ):
            fn = getattr(lib, name)
            fn.argtypes, fn.restype = argtypes, restype
        _BOUND.add(id(lib))
    return lib


def channel_index(channel: str | int) -> int:
    """A channel's index in :data:`~auv_mj.control.commands.CHANNELS` (name or index)."""
    if isinstance(channel, str):
        return CHANNELS.index(channel)
    k = int(channel)
    if not 0 <= k < len(CHANNELS):
        raise IndexError(f"channel {channel!r}: expected 0..{len(CHANNELS) - 1}")
    return k


def channel_segments(executor: MissionExecutor) -> np.ndarray:
    """The executor's rows as ``(n, 8)`` float64 segments for ``auv_channels_timed``.

    Emitted channel by channel, each channel's rows in the executor's order
    (``MissionExecutor._segs``): the C code reads each channel's rows in the order
    given and never compares rows of different channels, so this is equivalent to the
    row-major order channels.h describes.
    """
    rows = []
    for ch, name in enumerate(CHANNELS):
        for t0, ramp, value in executor._segs[name]:
            if isinstance(value, Sine):
                rows.append((ch, t0, ramp, 1.0, value.amplitude, value.frequency_hz,
                             value.phase_deg, value.offset))
            else:
                rows.append((ch, t0, ramp, 0.0, float(value), 0.0, 0.0, 0.0))
    out = np.array(rows, dtype=np.float64).reshape(-1, SEGMENT_WIDTH)
    return np.ascontiguousarray(out)


class _CompiledChannels:
    """An ``auv_channels_t*`` and the calls of :class:`CommandChannels
    <auv_mj.control.commands.CommandChannels>` on it."""

    _ptr: int | None = None

    def __init__(self, lib: ctypes.CDLL, ptr: int | None, what: str):
        if not ptr:
            raise ValueError(f"{what}: the C channels refused the input")
        self._lib = lib
        self._ptr = ptr

    @property
    def handle(self) -> int:
        """The ``auv_channels_t*`` (for C code that reads these channels); valid until
        :meth:`close`, and only while this object is alive."""
        if self._ptr is None:
            raise ValueError("closed")
        return self._ptr

    def value(self, channel: str | int, t: float) -> float:
        """The channel's value at ``t`` (s), in its units (deg or rpm)."""
        return self._lib.auv_channels_value(self.handle, channel_index(channel), float(t))

    def advance_spin(self, t: float) -> float:
        """Integrate the duct spin rate up to ``t`` (s); returns the spin angle (rad)."""
        return self._lib.auv_channels_advance_spin(self.handle, float(t))

    def close(self) -> None:
        """Free the C object (idempotent)."""
        ptr, self._ptr = self._ptr, None
        if ptr:
            self._lib.auv_channels_free(ptr)

    def __del__(self):
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class CompiledTimedChannels(_CompiledChannels):
    """A :class:`~auv_mj.control.commands.MissionExecutor`'s channels in C.

    Starts with spin = 0 integrated to t = 0, as a fresh executor (the executor's own
    spin state is not copied)."""

    def __init__(self, executor: MissionExecutor):
        lib = _library()
        self.segments = channel_segments(executor)  # the C copies it; kept for reading
        ptr = lib.auv_channels_timed(self.segments.ctypes.data, len(self.segments))
        super().__init__(lib, ptr, "auv_channels_timed")


class CompiledGuidedChannels(_CompiledChannels):
    """The ramps of a :class:`~auv_mj.control.guidance.GuidedChannels` in C; the
    guidance runs in Python and sets each ramp (:meth:`set_ramp`,
    :func:`push_guided_ramp`)."""

    def __init__(self, period: float):
        lib = _library()
        super().__init__(lib, lib.auv_channels_guided(float(period)),
                         f"auv_channels_guided(period={period!r})")
        self.period = float(period)
        self.ramps = 0  # ramps set so far

    def set_ramp(self, t: float, from_, to, first: bool) -> None:
        """A new ramp from ``from_`` to ``to`` (4 values each, CHANNELS order) starting
        at ``t`` (s); ``first`` also starts the spin integral at ``t``."""
        a, b = _Quad(*map(float, from_)), _Quad(*map(float, to))
        self._lib.auv_channels_set_ramp(self.handle, float(t), a, b, int(bool(first)))
        self.ramps += 1


def push_guided_ramp(guided, compiled: CompiledGuidedChannels,
                     first: bool | None = None) -> None:
    """Copy the ramp that ``guided.update()`` (a GuidedChannels) just set into
    ``compiled``: ``_t``, ``_from`` and ``_to``. ``first`` (GuidedChannels' first
    update: the spin integral starts there) defaults to whether ``compiled`` has had no
    ramp yet, right when this is called after every update from the start."""
    if first is None:
        first = compiled.ramps == 0
    if not guided._t > -math.inf:
        raise ValueError("the GuidedChannels has not been updated")
    compiled.set_ramp(guided._t, [guided._from[c] for c in CHANNELS],
                      [guided._to[c] for c in CHANNELS], first)
