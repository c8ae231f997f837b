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
``mj_factorM``); see docs/mujoco.md section 3c. MuJoCo rebuilds ``d.M`` before
every call, so an edit is never applied twice.

Why a ``ctypes`` function and not a plain Python callable: with a Python callable in
the slot, *every* model compiled anywhere in the process fails ("engine error: Python
exception raised"), because compilation steps an internal ``mjData`` that has no Python
wrapper (google-deepmind/mujoco#1376). The ``ctypes`` dispatcher receives raw pointers,
serves only the models and data it knows, and ignores the rest. The price: the
``MjData`` objects a hook should act on must be known, :func:`track` them (the
:class:`~auv_mj.plant.simulator.Simulator` tracks its own; a ``mujoco.rollout`` or viewer user
tracks the data they pass). A registered model stepped with an untracked ``MjData``
gets no forces, and :func:`untracked_calls` counts such calls so that a test or a
caller can notice. Exceptions raised by a hook cannot cross the C boundary: they are
kept and re-raised by :func:`raise_pending` (the simulator calls it after each step).

Two dispatchers serve the same registry:

* the **C dispatcher** (``_hydro_c/dispatch.c``, built with the compiled hydrodynamics
  by :mod:`auv_mj.plant.native`), installed whenever that library is available. It
  holds a mirror of the registry: for a model whose hooks all expose a compiled entry
  (:meth:`auv_mj.plant.hydro_hook.HydroHook.native_entry`), it calls them itself, on
  tracked data, without entering Python (about 4 us less per call than the ctypes
  trampoline: ``benchmarks/step_cost.py``); for a model with any Python hook it calls
  the ctypes dispatcher below; for unknown models it does nothing. The arrays the
  table points at are kept alive here until the model is unregistered or its hooks
  change (a hook switching implementation with ``use_native`` updates the table);
* the **ctypes dispatcher** (:func:`_dispatch_raw`), alone when the library is
  unavailable (no compiler, ``AUV_MJ_NO_NATIVE=1``, ``AUV_MJ_HOOKS_DISPATCH=python``):
  every hook from Python.

Both give the same forces (they call the same functions with the same arguments) and
count untracked data alike. Compiled hooks raise no exceptions. Once the library is
loaded, its table mirrors the registry whichever dispatcher is installed, so that a
switch (:func:`_set_dispatcher`) is a single change of the slot, safe while other
threads step (``mujoco.rollout`` releases the GIL). Python edits the table under its
write lock, which waits for the compiled hook calls in flight.

A hook is any callable ``hook(model, data)``. Hooks run in registration order.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable

import mujoco

from auv_mj.plant import native as hydro_native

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
    "dispatcher_wanted",
]

Hook = Callable[[mujoco.MjModel, mujoco.MjData], None]

# The dispatcher: "python" (ctypes) or "native" (C; raises where it cannot be built);
# unset or "auto": C when available. AUV_MJ_NO_NATIVE=1 makes "auto" mean "python".
ENV_DISPATCH = "AUV_MJ_HOOKS_DISPATCH"

# model address -> (model, hooks); data address -> data. The references keep the
# addresses valid (a freed object's address could be reused by a new one).
_MODELS: dict[int, tuple[mujoco.MjModel, tuple[Hook, ...]]] = {}
_DATAS: dict[int, mujoco.MjData] = {}
_untracked = 0
_pending: BaseException | None = None
_previous: object = None
_slot: object = None  # the dispatcher we put into mjcb_control, while it is there

# _LIB: the compiled library whose table mirrors _MODELS/_DATAS (None until a C
# dispatcher was first chosen). _KEEP: model address -> the owners of the memory its
# C entries point at.
_LIB: ctypes.CDLL | None = None
_KEEP: dict[int, tuple] = {}
_forced: str | None = None  # _set_dispatcher()


def _dispatch_raw(m_ptr: int, d_ptr: int) -> None:
    global _untracked, _pending
    # The whole body under the try: an exception that leaves a ctypes callback is
    # printed and dropped, and a KeyboardInterrupt can arrive at any bytecode.
    try:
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
        for hook in entry[1]:
            hook(model, data)
    except BaseException as exc:  # re-raised by raise_pending() after the step
        _pending = exc
        if _LIB is not None:
            _LIB.auv_dispatch_set_pending(1)  # compiled hooks stop too


_CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(_dispatch_raw)


class _NativeHook(ctypes.Structure):
    """dispatch.c's ``auv_native_hook_t``."""

    _fields_ = [("fn", ctypes.c_void_p), ("prm", ctypes.c_void_p),
                ("iprm", ctypes.c_void_p), ("terms", ctypes.c_void_p)]


# --------------------------------------------------------------------------------------
# Choosing and installing the dispatcher
# --------------------------------------------------------------------------------------
def dispatcher_wanted() -> str:
    """"auto", "native" or "python": :func:`_set_dispatcher`'s choice, else
    ``AUV_MJ_HOOKS_DISPATCH``, else "python" under ``AUV_MJ_NO_NATIVE``, else "auto"."""
    choice = _forced or os.environ.get(ENV_DISPATCH, "").strip().lower() or "auto"
    if choice not in ("auto", "native", "python"):
        raise ValueError(f"{ENV_DISPATCH}={choice!r}: expected auto, native or python")
    if choice == "auto" and hydro_native.disabled():
        choice = "python"
    return choice


def _choose() -> ctypes.CDLL | None:
    """The library whose C dispatcher to install, or None for the ctypes one.

    Raises:
        NativeUnavailable: "native" was asked for and the library cannot be built.
    """
    wanted = dispatcher_wanted()
    if wanted == "python":
        return None
    try:
        return hydro_native.library()
    except hydro_native.NativeUnavailable:
        if wanted == "native":
            raise
        return None  # "auto": the compiled hooks warn about it themselves


def _ours(callback: object) -> bool:
    return callback is not None and (callback is _CALLBACK or callback is _slot)


def _address(fn) -> int:
    return ctypes.cast(fn, ctypes.c_void_p).value


def _mirror(lib: ctypes.CDLL):
    """Make ``lib``'s table the mirror of the registry. Returns what must outlive the
    replaced mirror until the slot no longer holds its dispatcher: (library, owners)."""
    global _LIB, _untracked
    old = _LIB
    if old is not None and _address(old.auv_dispatch) == _address(lib.auv_dispatch):
        _LIB = lib  # the same loaded library (perhaps wrapped twice): already mirrored
        return None
    stale = (old, dict(_KEEP)) if old is not None else None
    if old is not None:  # another build (tests only): its untracked count stays
        _untracked += old.auv_dispatch_untracked()
    _KEEP.clear()
    lib.auv_dispatch_clear()
    lib.auv_dispatch_set_fallback(_address(_CALLBACK))
    lib.auv_dispatch_set_pending(int(_pending is not None))
    _LIB = lib
    for address in _DATAS:
        _track_c(address)
    for address in list(_MODELS):
        _sync(address)
    return stale


def _use(lib: ctypes.CDLL | None) -> None:
    """Put the C dispatcher of ``lib`` (None: the ctypes one) into the slot."""
    global _slot
    stale = _mirror(lib) if lib is not None else None
    _slot = lib.auv_dispatch if lib is not None else _CALLBACK
    mujoco.set_mjcb_control(_slot)
    if stale is not None:
        stale[0].auv_dispatch_clear()  # after the slot changed; then the owners may go


def _install() -> None:
    global _previous
    current = mujoco.get_mjcb_control()
    if _ours(current):
        return
    if current is not None and _MODELS:
        raise RuntimeError(
            "another mjcb_control callback replaced auv_mj's dispatcher; "
            "restore it with mujoco.set_mjcb_control(None) first"
        )
    _previous = current
    _use(_choose())


def _track_c(address: int) -> None:
    if _LIB.auv_dispatch_track(address) != 0:
        raise MemoryError("auv_mj.plant.hooks: the C dispatcher's table is out of memory")


def _native_entry(hook: Hook) -> hydro_native.NativeEntry | None:
    get = getattr(hook, "native_entry", None)
    entry = get() if callable(get) else None
    return entry if isinstance(entry, hydro_native.NativeEntry) else None


def _sync(address: int) -> None:
    """Mirror the registration of the model at ``address`` into the C table."""
    lib = _LIB
    if lib is None:
        return
    registration = _MODELS.get(address)
    if registration is None:
        lib.auv_dispatch_remove_model(address)
        _KEEP.pop(address, None)  # after: no call in flight uses them now
        return
    entries = [_native_entry(h) for h in registration[1]]
    if all(e is not None for e in entries):
        table = (_NativeHook * max(len(entries), 1))(
            *[_NativeHook(e.fn, e.prm, e.iprm, e.terms) for e in entries]
        )
        rc = lib.auv_dispatch_set_model(address, len(entries), table)
        owners = tuple(e.owner for e in entries)
    else:  # any Python hook: the whole model goes through the ctypes dispatcher
        rc = lib.auv_dispatch_set_model(address, -1, None)
        owners = ()
    if rc != 0:
        lib.auv_dispatch_remove_model(address)
        _KEEP.pop(address, None)
        raise MemoryError("auv_mj.plant.hooks: the C dispatcher's table is out of memory")
    # Only now, the table no longer pointing at the old arrays, may they go.
    _KEEP[address] = owners


def _hook_changed(hook: Hook) -> None:
    """``hook`` switched implementation (``HydroHook.use_native``): update the table."""
    if _LIB is None:
        return
    for address, (_, hooks) in list(_MODELS.items()):
        if any(h is hook for h in hooks):
            _sync(address)


# --------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------
def register(model: mujoco.MjModel, *hooks: Hook) -> None:
    """Run ``hooks`` inside every physics step of ``model`` (replacing earlier ones)."""
    _install()
    _MODELS[model._address] = (model, tuple(hooks))
    _sync(model._address)


def unregister(model: mujoco.MjModel) -> None:
    """Stop running hooks for ``model``; uninstall the dispatcher when none are left."""
    global _previous, _slot
    address = model._address
    if _MODELS.pop(address, None) is not None:
        _sync(address)
    if not _MODELS and _ours(mujoco.get_mjcb_control()):
        mujoco.set_mjcb_control(_previous)
        _previous = _slot = None


def registered(model: mujoco.MjModel) -> tuple[Hook, ...]:
    """The hooks registered for ``model`` (empty if none)."""
    entry = _MODELS.get(model._address)
    return entry[1] if entry else ()


def track(data: mujoco.MjData) -> None:
    """Let the hooks act on ``data`` (any model's)."""
    _DATAS[data._address] = data
    if _LIB is not None:
        _track_c(data._address)


def untrack(data: mujoco.MjData) -> None:
    """Forget ``data``."""
    address = data._address
    if _LIB is not None:
        _LIB.auv_dispatch_untrack(address)  # first: the table stops pointing at it
    _DATAS.pop(address, None)


def installed() -> bool:
    """Whether the dispatcher currently occupies ``mjcb_control``."""
    return _ours(mujoco.get_mjcb_control())


def untracked_calls() -> int:
    """How many times a registered model was stepped with an untracked ``MjData``."""
    return _untracked + (_LIB.auv_dispatch_untracked() if _LIB is not None else 0)


def raise_pending() -> None:
    """Re-raise (once) an exception a hook raised inside a physics step."""
    global _pending
    if _pending is not None:
        exc, _pending = _pending, None
        if _LIB is not None:
            _LIB.auv_dispatch_set_pending(0)
        raise exc


# --------------------------------------------------------------------------------------
# Diagnostics and tests
# --------------------------------------------------------------------------------------
def _dispatcher() -> str | None:
    """The installed dispatcher: "native" (C), "python" (ctypes), or None."""
    current = mujoco.get_mjcb_control()
    if not _ours(current):
        return None
    return "python" if current is _CALLBACK else "native"


def _route(model: mujoco.MjModel) -> str | None:
    """How a step of ``model`` is served now: "native" (the C dispatcher calls its
    compiled hooks), "python" (its hooks run in Python), or None (not registered, or
    no dispatcher installed)."""
    kind = _dispatcher()
    if kind is None or model._address not in _MODELS:
        return None
    if kind == "python":
        return "python"
    n = _LIB.auv_dispatch_route(model._address)
    return None if n == -2 else "python" if n == -1 else "native"


def all_native(model: mujoco.MjModel) -> bool:
    """Whether a step of ``model`` runs no Python hook: it has none, or the C
    dispatcher serves all of them (so that compiled code may step it without entering
    Python: the compiled closed loop, ``auv_mj/control/_c/loop.c``)."""
    if not registered(model):
        return True
    return _route(model) == "native"


def _set_dispatcher(kind: str | None) -> str | None:
    """Choose the dispatcher: "native", "python", or None (``AUV_MJ_HOOKS_DISPATCH``,
    else automatic). Applies now if installed, else at the next install; safe while
    other threads step. "native" raises :class:`auv_mj.plant.native.NativeUnavailable`
    when the library cannot be built (nothing changes then). Returns
    :func:`_dispatcher`."""
    global _forced
    if kind not in (None, "native", "python"):
        raise ValueError(f"dispatcher {kind!r}: expected 'native', 'python' or None")
    previous = _forced
    _forced = kind
    try:
        if installed():
            _use(_choose())
    except BaseException:
        _forced = previous
        raise
    return _dispatcher()
