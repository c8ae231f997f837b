"""The place where forces enter the physics step: one ``mjcb_control`` dispatcher.

MuJoCo's callbacks are process-global (one per slot, shared by every model), but a
process may hold several simulators. This module installs a single dispatcher on
``mjcb_control`` that looks up the hooks registered for the model it is called with
and does nothing for models it does not know.

Why ``mjcb_control``: ``mj_step``, ``mj_forward``, every RK4 stage, dm_control's
``Physics.step`` and ``mujoco.rollout`` call it after the position and velocity stages
(the mass matrix ``d.M`` is built and factored) and before the actuation, acceleration
and constraint stages. A hook there sees the current state (no lag) and may both add
generalized forces to ``d.qfrc_passive`` and edit ``d.M`` (added mass, then
``mj_factorM``); see ``mujoco-notes.md`` section 3c. MuJoCo rebuilds ``d.M`` before
every call, so an edit is never applied twice.

Why a ``ctypes`` function and not a plain Python callable: with a Python callable in
the slot, *every* model compiled anywhere in the process fails ("engine error: Python
exception raised"), because compilation steps an internal ``mjData`` that has no Python
wrapper (google-deepmind/mujoco#1376). The ``ctypes`` dispatcher receives raw pointers,
serves only the models and data it knows, and ignores the rest. The price: the
``MjData`` objects a hook should act on must be known, :func:`track` them (the
:class:`~auv_mj.sim.Simulator` tracks its own; a ``mujoco.rollout`` or viewer user
tracks the data they pass). A registered model stepped with an untracked ``MjData``
gets no forces, and :func:`untracked_calls` counts such calls so that a test or a
caller can notice. Exceptions raised by a hook cannot cross the C boundary: they are
kept and re-raised by :func:`raise_pending` (the simulator calls it after each step).

A hook is any callable ``hook(model, data)``. Hooks run in registration order.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable

import mujoco

__all__ = [
    "Hook",
    "register",
    "unregister",
    "registered",
    "track",
    "untrack",
    "installed",
    "untracked_calls",
    "raise_pending",
]

Hook = Callable[[mujoco.MjModel, mujoco.MjData], None]

# model address -> (model, hooks); data address -> data. The references keep the
# addresses valid (a freed object's address could be reused by a new one).
_MODELS: dict[int, tuple[mujoco.MjModel, tuple[Hook, ...]]] = {}
_DATAS: dict[int, mujoco.MjData] = {}
_untracked = 0
_pending: BaseException | None = None
_previous: object = None


def _dispatch_raw(m_ptr: int, d_ptr: int) -> None:
    global _untracked, _pending
    entry = _MODELS.get(m_ptr)
    if entry is None:
        return
    data = _DATAS.get(d_ptr)
    if data is None:
        _untracked += 1
        return
    if _pending is not None:
        return  # a hook failed earlier in this step: stop adding forces
    model = entry[0]
    try:
        for hook in entry[1]:
            hook(model, data)
    except BaseException as exc:  # re-raised by raise_pending() after the step
        _pending = exc


_CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(_dispatch_raw)


def _install() -> None:
    global _previous
    current = mujoco.get_mjcb_control()
    if current is _CALLBACK:
        return
    if current is not None and _MODELS:
        raise RuntimeError(
            "another mjcb_control callback replaced auv_mj's dispatcher; "
            "restore it with mujoco.set_mjcb_control(None) first"
        )
    _previous = current
    mujoco.set_mjcb_control(_CALLBACK)


def register(model: mujoco.MjModel, *hooks: Hook) -> None:
    """Run ``hooks`` inside every physics step of ``model`` (replacing earlier ones)."""
    _install()
    _MODELS[model._address] = (model, tuple(hooks))


def unregister(model: mujoco.MjModel) -> None:
    """Stop running hooks for ``model``; uninstall the dispatcher when none are left."""
    global _previous
    _MODELS.pop(model._address, None)
    if not _MODELS and mujoco.get_mjcb_control() is _CALLBACK:
        mujoco.set_mjcb_control(_previous)
        _previous = None


def registered(model: mujoco.MjModel) -> tuple[Hook, ...]:
    """The hooks registered for ``model`` (empty if none)."""
    entry = _MODELS.get(model._address)
    return entry[1] if entry else ()


def track(data: mujoco.MjData) -> None:
    """Let the hooks act on ``data`` (any model's)."""
    _DATAS[data._address] = data


def untrack(data: mujoco.MjData) -> None:
    """Forget ``data``."""
    _DATAS.pop(data._address, None)


def installed() -> bool:
    """Whether the dispatcher currently occupies ``mjcb_control``."""
    return mujoco.get_mjcb_control() is _CALLBACK


def untracked_calls() -> int:
    """How many times a registered model was stepped with an untracked ``MjData``."""
    return _untracked


def raise_pending() -> None:
    """Re-raise (once) an exception a hook raised inside a physics step."""
    global _pending
    if _pending is not None:
        exc, _pending = _pending, None
        raise exc
