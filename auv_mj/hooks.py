"""The place where forces enter the physics step: one ``mjcb_control`` dispatcher.

MuJoCo's callbacks are process-global (one per slot, shared by every model), but a
process may hold several simulators. This module installs a single dispatcher on
``mjcb_control`` that looks up the hooks registered for the ``MjModel`` it is called
with (by the model's address) and does nothing for models it does not know.

Why ``mjcb_control``: ``mj_step``, ``mj_forward``, every RK4 stage, dm_control's
``Physics.step`` and ``mujoco.rollout`` call it after the position and velocity stages
(the mass matrix ``d.M`` is built and factored) and before the actuation, acceleration
and constraint stages. A hook there sees the current state (no lag) and may both add
generalized forces to ``d.qfrc_passive`` and edit ``d.M`` (added mass, then
``mj_factorM``); see ``mujoco-notes.md`` section 3c. MuJoCo rebuilds ``d.M`` before
every call, so an edit is never applied twice.

A hook is any callable ``hook(model, data)``. Hooks run in registration order.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco

__all__ = ["Hook", "register", "unregister", "registered", "installed"]

Hook = Callable[[mujoco.MjModel, mujoco.MjData], None]

# model address -> (model, hooks). The model reference keeps the address valid (the
# address of a freed model could be reused by a new one).
_REGISTRY: dict[int, tuple[mujoco.MjModel, tuple[Hook, ...]]] = {}
_previous: object = None  # a foreign callback found in the slot, restored at the end


def _dispatch(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    entry = _REGISTRY.get(m._address)
    if entry is not None:
        for hook in entry[1]:
            hook(m, d)


def register(model: mujoco.MjModel, *hooks: Hook) -> None:
    """Run ``hooks`` inside every physics step of ``model`` (replacing earlier ones)."""
    global _previous
    current = mujoco.get_mjcb_control()
    if current is not _dispatch:
        if current is not None and _REGISTRY:
            raise RuntimeError(
                "another mjcb_control callback replaced auv_mj's dispatcher; "
                "restore it with mujoco.set_mjcb_control(None) first"
            )
        _previous = current
        mujoco.set_mjcb_control(_dispatch)
    _REGISTRY[model._address] = (model, tuple(hooks))


def unregister(model: mujoco.MjModel) -> None:
    """Stop running hooks for ``model``; uninstall the dispatcher when none are left."""
    global _previous
    _REGISTRY.pop(model._address, None)
    if not _REGISTRY and mujoco.get_mjcb_control() is _dispatch:
        mujoco.set_mjcb_control(_previous)
        _previous = None


def registered(model: mujoco.MjModel) -> tuple[Hook, ...]:
    """The hooks registered for ``model`` (empty if none)."""
    entry = _REGISTRY.get(model._address)
    return entry[1] if entry else ()


def installed() -> bool:
    """Whether the dispatcher currently occupies ``mjcb_control``."""
    return mujoco.get_mjcb_control() is _dispatch
