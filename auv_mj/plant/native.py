"""The compiled hydrodynamics hook: build, load and bind ``auv_mj/_hydro_c/hydro.c``.

:class:`auv_mj.plant.hydro_hook.HydroHook` computes the water's forces in Python (the
reference implementation, about 150 us per call, four calls per RK4 step). The same
computation in C costs about a microsecond. This module

* compiles ``hydro.c`` on first use with the system C compiler (``$CC``, else ``cc``,
  ``gcc`` or ``clang``) into a per-user cache, ``$XDG_CACHE_HOME/auv_mj`` (default
  ``~/.cache/auv_mj``), under a name keyed by a hash of the sources, the mujoco version,
  the library it links and the compile command; the file is written under a temporary
  name and renamed, so concurrent processes never see a partial library;
* links it against the very ``libmujoco`` file inside the installed ``mujoco`` wheel
  (with an rpath to it), so that the loaded library shares the Python module's
  libmujoco instance (:func:`library` checks that ``mj_version`` resolves to one
  address in both);
* binds it to one hook's packed parameters (:func:`bind`), and describes the binding
  as a :class:`NativeEntry` for the C ``mjcb_control`` dispatcher that the same library
  holds (``_hydro_c/dispatch.c``, driven by :mod:`auv_mj.plant.hooks`), which calls the hook
  without entering Python.

``AUV_MJ_NO_NATIVE=1`` in the environment makes hooks that did not ask for the native
code explicitly use Python, silently (it is a choice). When the library cannot be built
(no compiler, a compile error, an unsupported platform), :func:`native_for` warns once
per process and the hook falls back to Python.

:func:`library` builds and loads once per process, under a lock (concurrent first calls
from several threads all get the library). A file in the cache under the library's
name that does not load, or is not this library (a foreign file, a stale layout), is
replaced by a fresh build. With an unwritable cache the library is compiled into a
private temporary folder, loaded, and the folder removed.

The flat arrays' layout is defined once, in ``_hydro_c/layout.h``; :func:`layout`
reads it.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

__all__ = [
    "ENV_DISABLE",
    "Layout",
    "NativeEntry",
    "NativeUnavailable",
    "bind",
    "cache_dir",
    "disabled",
    "flatten",
    "layout",
    "library",
    "friction_entry",
    "native_for",
    "unavailable_reason",
]

ENV_DISABLE = "AUV_MJ_NO_NATIVE"
SOURCE_DIR = Path(__file__).resolve().parent / "_hydro_c"
# The compiled control loop (auv_mj/control/_c: the servo, the planner, the trim, the
# command channels and the loop that runs them between physics steps) is built into the
# same library: one libmujoco link, one cache entry, one load per process.
CONTROL_DIR = Path(__file__).resolve().parents[1] / "control" / "_c"
_SOURCE_DIRS = (SOURCE_DIR, CONTROL_DIR)


def _sources(suffixes: tuple[str, ...]) -> list[Path]:
    return sorted(p for folder in _SOURCE_DIRS for p in folder.iterdir()
                  if p.suffix in suffixes and p.is_file())


_SOURCES = tuple(_sources((".c", ".h")))  # hashed into the cache key
_COMPILED = tuple(_sources((".c",)))
# Measured by benchmarks/step_cost.py (RK4, 1 ms step, nv = 19); quoted in the warning.
_SLOWDOWN = (
    "the Python hook costs about 150 us per call (about 0.6 ms per RK4 step, a real-time "
    "factor near 1) against about 1 us for the compiled one"
)


class NativeUnavailable(RuntimeError):
    """The compiled hydrodynamics could not be built or loaded."""


# --------------------------------------------------------------------------------------
# Layout (single definition: _hydro_c/layout.h)
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Layout:
    """Offsets of the flat arrays: name -> (offset, count), in header order."""

    version: int
    prm: dict
    iprm: dict
    terms: dict

    @property
    def sizes(self) -> tuple[int, int, int]:
        return tuple(sum(n for _, n in part.values()) for part in (self.prm, self.iprm, self.terms))


_LAYOUT: Layout | None = None


def layout() -> Layout:
    """The layout of ``prm``, ``iprm`` and ``terms`` as ``layout.h`` defines it."""
    global _LAYOUT
    if _LAYOUT is None:
        text = (SOURCE_DIR / "layout.h").read_text()
        version = int(re.search(r"#define AUV_HYDRO_LAYOUT_VERSION (\d+)", text).group(1))
        parts = []
        for macro in ("AUV_PRM_LAYOUT", "AUV_IPRM_LAYOUT", "AUV_TERMS_LAYOUT"):
            block = re.search(rf"#define {macro}\(X\)((?:.*\\\n)*.*)", text).group(1)
            part, offset = {}, 0
            for name, count in re.findall(r"X\((\w+),\s*(\d+)\)", block):
                part[name] = (offset, int(count))
                offset += int(count)
            parts.append(part)
        _LAYOUT = Layout(version, *parts)
    return _LAYOUT


def flatten(values: dict, ints: dict, tail: dict) -> tuple[np.ndarray, np.ndarray]:
    """Place named values into the flat ``prm`` (float64) and ``iprm`` (int32) arrays.

    Args:
        values: every ``prm`` entry of the layout, name -> scalar or array of its count.
        ints: every ``iprm`` entry except ``NPRM`` and the ``OFF_<name>`` of ``tail``.
        tail: variable-length arrays appended after the fixed part of ``prm``, in
            order; their offsets go to ``iprm["OFF_<name>"]``.
    """
    lay = layout()
    n_fixed = lay.sizes[0]
    n_tail = sum(np.size(a) for a in tail.values())
    prm = np.zeros(n_fixed + n_tail, dtype=np.float64)
    if set(values) != set(lay.prm):
        raise KeyError(f"prm entries: missing {set(lay.prm) - set(values)}, "
                       f"unknown {set(values) - set(lay.prm)}")
    for name, (off, count) in lay.prm.items():
        prm[off:off + count] = np.asarray(values[name], dtype=np.float64).ravel()
    ints = dict(ints)
    off = n_fixed
    for name, arr in tail.items():
        arr = np.asarray(arr, dtype=np.float64).ravel()
        prm[off:off + arr.size] = arr
        ints[f"OFF_{name}"] = off
        off += arr.size
    ints["NPRM"] = prm.size
    if set(ints) != set(lay.iprm):
        raise KeyError(f"iprm entries: missing {set(lay.iprm) - set(ints)}, "
                       f"unknown {set(ints) - set(lay.iprm)}")
    iprm = np.zeros(lay.sizes[1], dtype=np.int32)
    for name, (o, count) in lay.iprm.items():
        iprm[o:o + count] = np.asarray(ints[name], dtype=np.int64).ravel()
    return prm, iprm


# --------------------------------------------------------------------------------------
# Build and load
# --------------------------------------------------------------------------------------
def disabled() -> bool:
    """Whether ``AUV_MJ_NO_NATIVE`` asks for the Python implementation."""
    return os.environ.get(ENV_DISABLE, "").strip().lower() not in ("", "0", "false", "no")


def cache_dir() -> Path:
    """The per-user cache of compiled libraries (``$XDG_CACHE_HOME/auv_mj``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "auv_mj"


def _mujoco_library() -> Path:
    """The libmujoco file of the installed ``mujoco`` package (the one Python uses)."""
    pkg = Path(mujoco.__file__).resolve().parent
    version = mujoco.__version__
    if sys.platform.startswith("linux"):
        candidates = [pkg / f"libmujoco.so.{version}", *sorted(pkg.glob("libmujoco.so*"))]
    elif sys.platform == "darwin":
        candidates = [pkg / f"libmujoco.{version}.dylib", *sorted(pkg.glob("libmujoco*.dylib"))]
    else:
        raise NativeUnavailable(f"unsupported platform {sys.platform!r}")
    for path in candidates:
        if path.is_file():
            return path
    raise NativeUnavailable(f"no libmujoco found in {pkg}")


def _compiler() -> str:
    cc = os.environ.get("CC")
    if cc:
        found = shutil.which(cc)
        if found:
            return found
        raise NativeUnavailable(f"CC={cc!r} is not an executable")
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return found
    raise NativeUnavailable("no C compiler found (looked for $CC, cc, gcc, clang)")


def _command(cc: str, mjlib: Path, output: Path) -> list[str]:
    include = Path(mujoco.__file__).resolve().parent / "include"
    return [
        cc, "-O2", "-shared", "-fPIC", "-std=c11",
        # IEEE semantics, one rounding per operation, as in Python (no fused
        # multiply-adds, no fast-math): the results then match the Python hook's.
        "-ffp-contract=off", "-fno-fast-math",
        "-I", str(include), "-I", str(SOURCE_DIR), "-I", str(CONTROL_DIR),
        "-pthread",  # dispatch.c's lock
        *(str(path) for path in _COMPILED),
        "-o", str(output),
        # The exact file of the wheel; the rpath lets the loader find it by itself.
        str(mjlib), f"-Wl,-rpath,{mjlib.parent}",
        "-lm",
    ]


def _build(cc: str, mjlib: Path, *, replace: bool = False) -> Path:
    """The cached library, compiled first if missing (atomic rename); with ``replace``,
    compiled again over a cached file that turned out bad.

    With an unwritable cache the library lands in a fresh private folder (outside
    :func:`cache_dir`); :func:`library` removes that folder once it has loaded it."""
    digest = hashlib.sha256()
    for path in _SOURCES:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    key_cmd = _command(cc, mjlib, Path("OUT"))
    digest.update("\0".join([mujoco.__version__, str(mjlib), *key_cmd, sys.platform]).encode())
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    name = f"hydro-{mujoco.__version__}-{digest.hexdigest()[:20]}{suffix}"
    target_dir = cache_dir()
    try:
        target_dir.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=target_dir, delete=True)
        probe.close()
    except OSError:
        # An unwritable home (some CI runners): a fresh private folder for this process
        # (never a predictable shared path, from which a planted library could load).
        target_dir = Path(tempfile.mkdtemp(prefix="auv_mj-"))
    target = target_dir / name
    if target.is_file() and not replace:
        return target
    fd, tmp = tempfile.mkstemp(prefix=name + ".", suffix=".tmp", dir=target_dir)
    os.close(fd)
    tmp = Path(tmp)
    try:
        proc = subprocess.run(_command(cc, mjlib, tmp), capture_output=True, text=True,
                              timeout=300)
        if proc.returncode != 0:
            msg = (proc.stderr or proc.stdout).strip().splitlines()
            raise NativeUnavailable(
                f"compiling {SOURCE_DIR / 'hydro.c'} failed: " + " | ".join(msg[:6])
            )
        if target.is_dir() and not target.is_symlink():  # something else squats the name
            shutil.rmtree(target)
        os.replace(tmp, target)
    except (OSError, subprocess.SubprocessError) as exc:
        raise NativeUnavailable(f"compiling {SOURCE_DIR / 'hydro.c'} failed: {exc}") from exc
    finally:
        if tmp.exists():
            tmp.unlink()
        if target_dir != cache_dir() and not target.exists():  # a failed private build
            shutil.rmtree(target_dir, ignore_errors=True)
    return target


class _NotOurs(NativeUnavailable):
    """The file loaded but is not this library (missing symbols, another layout)."""


def _load(path: Path, mjlib: Path) -> ctypes.CDLL:
    # PyDLL: calls keep the GIL. The C code never touches Python and runs for a few
    # microseconds from inside the step's callback, where releasing and retaking the
    # GIL around it would only add cost.
    lib = ctypes.PyDLL(str(path))
    try:
        lib.auv_hydro_layout  # noqa: B018 - a foreign library lacks it
        lib.auv_hydro_mj_version_address  # noqa: B018
    except AttributeError as exc:
        _unload(lib)
        raise _NotOurs(f"{path}: not the compiled hydrodynamics ({exc})") from None
    counts = (ctypes.c_int * 3)()
    lib.auv_hydro_layout.argtypes = [ctypes.c_void_p]
    lib.auv_hydro_layout.restype = ctypes.c_int
    version = lib.auv_hydro_layout(counts)
    lay = layout()
    if version != lay.version or tuple(counts) != lay.sizes:
        _unload(lib)
        raise _NotOurs(
            f"{path}: layout {version} {tuple(counts)} does not match layout.h "
            f"{lay.version} {lay.sizes}"
        )
    # One libmujoco instance: the symbol our library resolved is the Python module's.
    lib.auv_hydro_mj_version_address.restype = ctypes.c_void_p
    ours = lib.auv_hydro_mj_version_address()
    theirs = ctypes.cast(ctypes.CDLL(str(mjlib)).mj_version, ctypes.c_void_p).value
    if ours != theirs:
        raise NativeUnavailable(
            f"{path} resolved mj_version at {ours:#x}, the mujoco module at {theirs:#x}: "
            "two libmujoco instances"
        )
    lib.auv_hydro.argtypes = [ctypes.c_void_p] * 5
    lib.auv_hydro.restype = None
    lib.auv_hydro_bound.argtypes = [ctypes.c_void_p] * 2
    lib.auv_hydro_bound.restype = None
    # The same loaded file through ctypes.CDLL, whose calls release the GIL: for the
    # calls that step the physics for milliseconds (loop.c auv_loop_run, ramp.c
    # auv_ramp_run), so that threads stepping other models run meanwhile. What they
    # call back into is C (dispatch.c under its lock) or, through the ctypes fallback,
    # Python, which retakes the GIL itself.
    lib.nogil = ctypes.CDLL(str(path))
    # dispatch.c (used by auv_mj.plant.hooks)
    p = ctypes.c_void_p
    for name, argtypes, restype in (
        ("auv_dispatch", [p, p], None),
        ("auv_dispatch_set_fallback", [p], None),
        ("auv_dispatch_set_model", [p, ctypes.c_int, p], ctypes.c_int),
        ("auv_dispatch_remove_model", [p], None),
        ("auv_dispatch_track", [p], ctypes.c_int),
        ("auv_dispatch_untrack", [p], None),
        ("auv_dispatch_clear", [], None),
        ("auv_dispatch_untracked", [], ctypes.c_longlong),
        ("auv_dispatch_set_pending", [ctypes.c_int], None),
        ("auv_dispatch_route", [p], ctypes.c_int),
        ("auv_dispatch_counts", [p], None),
    ):
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = argtypes, restype
    return lib


def _unload(lib: ctypes.CDLL) -> None:
    """dlclose a library we will not use, so that the same path can load a rebuilt file
    (the dynamic loader would otherwise hand back the loaded one by its name)."""
    import _ctypes

    close = getattr(_ctypes, "dlclose", None)
    if close is not None:
        try:
            close(lib._handle)
        except OSError:  # pragma: no cover - already closed
            pass


_LIBRARY: ctypes.CDLL | None = None
_REASON: str | None = None
_TRIED = False
_WARNED = False
_LOCK = threading.Lock()


def _build_and_load() -> ctypes.CDLL:
    mjlib = _mujoco_library()
    cc = _compiler()
    built = [_build(cc, mjlib)]
    try:
        try:
            return _load(built[0], mjlib)
        except (OSError, _NotOurs):
            # A corrupt or foreign file under our name: compile it again, once.
            built.append(_build(cc, mjlib, replace=True))
            return _load(built[-1], mjlib)
    finally:
        for path in built:
            if path.parent != cache_dir():  # a private build folder: loaded, not needed
                shutil.rmtree(path.parent, ignore_errors=True)


def library() -> ctypes.CDLL:
    """The compiled hook library (built and loaded once per process, under a lock:
    threads that ask at once wait for the one that builds).

    Raises:
        NativeUnavailable: no compiler, a failed compile, or a failed load check.
    """
    global _LIBRARY, _REASON, _TRIED
    if not _TRIED:
        with _LOCK:
            if not _TRIED:
                try:
                    _LIBRARY = _build_and_load()
                except (NativeUnavailable, OSError) as exc:
                    _REASON = str(exc)
                _TRIED = True  # last: others read _LIBRARY only after it
    if _LIBRARY is None:
        raise NativeUnavailable(_REASON)
    return _LIBRARY


def unavailable_reason() -> str | None:
    """Why the compiled hook cannot be used (None if it can), ignoring the env variable."""
    try:
        library()
    except NativeUnavailable as exc:
        return str(exc)
    return None


# --------------------------------------------------------------------------------------
# Binding
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class NativeEntry:
    """A compiled hook as the C dispatcher calls it: ``fn(m, d, prm, iprm, terms)``.

    Attributes:
        fn: address of the C function (``void fn(const mjModel*, mjData*, const double*
            prm, const int* iprm, double* terms)``).
        prm, iprm, terms: addresses of its arrays.
        owner: the objects that own that memory; whoever stores the addresses keeps
            ``owner`` alive as long as it may use them.
    """

    fn: int
    prm: int
    iprm: int
    terms: int
    owner: object


class _Bound(ctypes.Structure):
    _fields_ = [("m", ctypes.c_void_p), ("prm", ctypes.c_void_p),
                ("iprm", ctypes.c_void_p), ("terms", ctypes.c_void_p)]


def bind(prm: np.ndarray, iprm: np.ndarray, model: mujoco.MjModel | None = None):
    """A callable ``native(m, d)`` running the compiled hook on these parameters.

    The callable keeps the arrays alive; its ``terms`` attribute is the raw terms
    array (layout.h, ``AUV_TERMS_LAYOUT``) it fills on every call. With ``model``, calls
    with that model take a cheaper path (model and arrays bound in C; the address of
    the last ``MjData`` remembered); any other model goes through the general entry.
    """
    lib = library()
    lay = layout()
    prm = np.ascontiguousarray(prm, dtype=np.float64)
    iprm = np.ascontiguousarray(iprm, dtype=np.int32)
    if prm.size != int(iprm[lay.iprm["NPRM"][0]]):
        raise ValueError("prm and iprm do not belong together (NPRM)")
    terms = np.zeros(lay.sizes[2], dtype=np.float64)
    general = lib.auv_hydro
    p_prm, p_iprm, p_terms = prm.ctypes.data, iprm.ctypes.data, terms.ctypes.data
    if model is None:
        def native(m, d):
            general(m._address, d._address, p_prm, p_iprm, p_terms)
        bound = None
    else:
        bound = _Bound(model._address, p_prm, p_iprm, p_terms)
        fast = lib.auv_hydro_bound
        p_bound = ctypes.addressof(bound)
        # (data object, its address), one tuple read and replaced whole: threads (a
        # multi-threaded mujoco.rollout through the ctypes dispatcher) may interleave
        # here, and each must use its own data's address. The object is held, so the
        # address stays valid.
        last = [(None, 0)]

        def native(m, d):
            if m is not model:
                general(m._address, d._address, p_prm, p_iprm, p_terms)
                return
            obj, address = last[0]
            if d is not obj:
                address = d._address
                last[0] = (d, address)
            fast(address, p_bound)

    # Keep everything the C side points at alive with the callable.
    native.prm, native.iprm, native.terms, native.bound = prm, iprm, terms, bound
    native.model = model
    # The same computation for the C dispatcher (auv_mj.plant.hooks): no Python per call.
    native.entry = NativeEntry(
        fn=ctypes.cast(general, ctypes.c_void_p).value, prm=p_prm, iprm=p_iprm,
        terms=p_terms, owner=(prm, iprm, terms),
    )
    return native


def native_for(prm: np.ndarray, iprm: np.ndarray, *, required: bool,
               model: mujoco.MjModel | None = None):
    """The bound native callable, or None for the Python path.

    ``required``: raise :class:`NativeUnavailable` instead of returning None. Otherwise
    ``AUV_MJ_NO_NATIVE`` gives None silently and a build failure gives None with one
    warning per process.
    """
    global _WARNED
    if disabled():
        if required:
            raise NativeUnavailable(f"native hydrodynamics required but {ENV_DISABLE} is set")
        return None
    try:
        return bind(prm, iprm, model)
    except NativeUnavailable as exc:
        if required:
            raise
        if not _WARNED:
            _WARNED = True
            warnings.warn(
                f"auv_mj: compiled hydrodynamics unavailable ({exc}); using the Python "
                f"implementation, which is much slower: {_SLOWDOWN}. Set "
                f"{ENV_DISABLE}=1 to choose Python without this warning.",
                RuntimeWarning,
                stacklevel=3,
            )
        return None


def friction_entry(amplitude: float, inv_ws: float, dofs) -> NativeEntry | None:
    """The compiled Stribeck drop (``_hydro_c/friction.c``) on these dofs, as the C
    dispatcher calls it; None when the library is unavailable or disabled
    (:class:`auv_mj.plant.friction.StribeckFriction` then runs in Python).

    Args:
        amplitude: i_r (Q_s - Q_c), N m at the joint.
        inv_ws: i_r / w_s, s/rad at the joint.
        dofs: the dof addresses.
    """
    if disabled():
        return None
    try:
        lib = library()
    except NativeUnavailable:
        return None
    prm = np.array([amplitude, inv_ws], dtype=np.float64)
    iprm = np.array([len(dofs), *dofs], dtype=np.int32)
    terms = np.zeros(1, dtype=np.float64)
    fn = ctypes.cast(lib.auv_stribeck, ctypes.c_void_p).value
    return NativeEntry(fn, prm.ctypes.data, iprm.ctypes.data, terms.ctypes.data,
                       owner=(prm, iprm, terms))
