"""The master's compiled communication step (``step_kernel.c``), built when golfsim is installed
(``setup.py``: the extension ``golfsim.cosim._step_kernel``) and loaded through ctypes.

``kernel()`` returns the loaded ``cs_step`` or None for the Python step (the same algorithm, slower);
``run_kernel()`` its ``cs_run``: many fixed-grid steps in one call (``Master.run_steps``).
Before the first call the library is checked: it must be compiled from the installed
``step_kernel.c`` (its SHA-256, built in) and its structures must have the layout of the ctypes
mirrors below (``cs_layout``); otherwise a warning and the Python step. ``GOLFSIM_STEP_KERNEL=python``
chooses the Python step, ``=c`` makes a missing or mismatched library an error.

``log_kernel()``: the MCAP logger's helpers (``log_kernel.c``: ``lk_gather``, ``lk_quaternions``, the
scene's and ``/tf``'s messages),
checked the same way (its source's SHA-256), or None for their Python references (the same
bytes, slower); ``GOLFSIM_STEP_KERNEL`` chooses for both.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import sys
import warnings
from pathlib import Path

from .errors import InputError

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "step_kernel.c"
ENV = "GOLFSIM_STEP_KERNEL"
CHOICES = ("auto", "c", "python")

# what failed (cs_plan.err_call)
C_NONE, C_GET, C_SET, C_SET_DER, C_DO_STEP, C_BAD_VALUE = range(6)
TYPE_CODE = {"Real": 0, "Integer": 1, "Boolean": 2}


class KernelError(InputError):
    """GOLFSIM_STEP_KERNEL is not a choice, or the compiled step was asked for (=c) and cannot be built."""


class CPort(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("n", ctypes.c_size_t), ("vr", ctypes.c_void_p),
                ("values", ctypes.c_void_p), ("ibuf", ctypes.c_void_p), ("derivatives", ctypes.c_void_p),
                ("order", ctypes.c_void_p), ("get", ctypes.c_void_p), ("set", ctypes.c_void_p),
                ("set_der", ctypes.c_void_p)]


class CSlot(ctypes.Structure):
    pass


class CInput(ctypes.Structure):
    _fields_ = [("src", ctypes.POINTER(CSlot)), ("idx", ctypes.c_void_p), ("interpolate", ctypes.c_int),
                ("port", CPort)]


CSlot._fields_ = [("component", ctypes.c_void_p), ("do_step", ctypes.c_void_p),
                  ("values", ctypes.c_void_p), ("start", ctypes.c_void_p), ("last", ctypes.c_void_p),
                  ("n_values", ctypes.c_size_t), ("inputs", ctypes.POINTER(CInput)), ("n_inputs", ctypes.c_int),
                  ("reads", ctypes.POINTER(CPort)), ("n_reads", ctypes.c_int), ("stepped", ctypes.c_int),
                  ("n_snap", ctypes.c_int)]


class CPlan(ctypes.Structure):
    _fields_ = [("slots", ctypes.POINTER(ctypes.POINTER(CSlot))), ("n_slots", ctypes.c_int),
                ("jacobi", ctypes.c_int), ("shift", ctypes.c_int), ("t", ctypes.c_double),
                ("h", ctypes.c_double), ("h_prev", ctypes.c_double), ("fmu_s", ctypes.c_double),
                ("err_slot", ctypes.c_int), ("err_call", ctypes.c_int), ("err_port", ctypes.c_int),
                ("err_element", ctypes.c_int), ("err_status", ctypes.c_int)]


def address(obj) -> int:
    """The address of a ctypes function pointer, array or object (0 for None)."""
    if obj is None:
        return 0
    return ctypes.cast(obj, ctypes.c_void_p).value or 0


def choice() -> str:
    c = os.environ.get(ENV, "auto").strip().lower() or "auto"
    if c not in CHOICES:
        raise KernelError(f"{ENV}={os.environ[ENV]!r}: choose one of {', '.join(CHOICES)}")
    return c


def _installed(name: str) -> Path | None:
    """The installed library ``<name><EXT_SUFFIX>`` beside this module, or None."""
    from importlib.machinery import EXTENSION_SUFFIXES
    for suffix in EXTENSION_SUFFIXES:
        p = HERE / f"{name}{suffix}"
        if p.is_file():
            return p
    return None


def library_path() -> Path | None:
    """The installed step kernel (``_step_kernel<EXT_SUFFIX>`` beside this module), or None."""
    return _installed("_step_kernel")


def log_library_path() -> Path | None:
    """The installed logger's helpers (``_log_kernel<EXT_SUFFIX>``), or None."""
    return _installed("_log_kernel")


def expected_layout() -> list[int]:
    """Size and field offsets of CPort, CInput, CSlot, CPlan, as step_kernel.c's cs_layout lists them."""
    out: list[int] = []
    for struct in (CPort, CInput, CSlot, CPlan):
        out.append(ctypes.sizeof(struct))
        out += [getattr(struct, name).offset for name, _ in struct._fields_]
    return out


def _check(dll: ctypes.CDLL) -> None:
    """Raise KernelError unless the library is this source's build with the ctypes mirrors' layout."""
    sha = ctypes.CFUNCTYPE(ctypes.c_char_p)(("cs_source_sha256", dll))().decode()
    want = hashlib.sha256(SOURCE.read_bytes()).hexdigest()
    if sha != want:
        raise KernelError(f"the compiled step was built from another step_kernel.c (built {sha[:12]}, installed "
                          f"source {want[:12]}): reinstall golfsim (pip install -e . in a checkout)")
    expected = expected_layout()
    buf = (ctypes.c_size_t * (len(expected) + 8))()
    layout = ctypes.CFUNCTYPE(ctypes.c_size_t, ctypes.c_void_p, ctypes.c_size_t)(("cs_layout", dll))
    n = layout(ctypes.addressof(buf), len(buf))
    if list(buf[:n]) != expected:
        raise KernelError(f"the compiled step's structures do not match cosim/native.py's ctypes mirrors "
                          f"(C {list(buf[:n])}, ctypes {expected})")


_loaded: dict[str, object] = {}

#: cs_run's C signature (step_kernel.c): plan, n, origin, grid step, in/out previous step start,
#: recorded slot, its positions, their count, rows, times, the triggers (count, columns, kinds,
#: distances, in/out extrema), out steps made, out trigger that fired, the active slots' sample blocks
#: (an array of pointers, or NULL)
RUN_ARGTYPES = (ctypes.POINTER(CPlan), ctypes.c_int, ctypes.c_double, ctypes.c_double,
                ctypes.POINTER(ctypes.c_double), ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p,
                ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int), ctypes.c_void_p)
MAX_TRIGGERS = 4                 # triggers of one run (Master.run_steps)


def _load_or_fall_back(key: str, what: str, fallback: str, load):
    """``_loaded[key]``: ``load()``'s result, loaded once; None with ``GOLFSIM_STEP_KERNEL`` = python. A
    library that cannot be loaded raises with ``c``, else warns once (``what`` ... not available;
    ``fallback``) and gives None: the caller's Python reference."""
    c = choice()
    if c == "python":
        return None
    if key not in _loaded:
        try:
            _loaded[key] = load()
        except (KernelError, OSError, AttributeError) as e:
            if c == "c":
                raise KernelError(f"{ENV}=c: {what} not available: {e}") from None
            warnings.warn(f"{what} not available ({e}); {fallback}. {ENV}=python silences this.",
                          RuntimeWarning, stacklevel=4)
            _loaded[key] = None
    return _loaded[key]


def _load_step():
    path = library_path()
    if path is None:
        raise KernelError("it was not built when golfsim was installed (no C compiler then?); "
                          "reinstall golfsim with a C compiler")
    dll = ctypes.CDLL(str(path))
    _check(dll)
    fn = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(CPlan))(("cs_step", dll))
    _loaded["run"] = ctypes.CFUNCTYPE(ctypes.c_int, *RUN_ARGTYPES)(("cs_run", dll))
    _loaded["dll"] = dll
    return fn


def kernel():
    """The compiled ``cs_step`` (ctypes function, one pointer argument), or None for the Python step."""
    return _load_or_fall_back("fn", "the master's compiled step is",
                              "stepping in Python (the same algorithm, slower)", _load_step)


def run_kernel():
    """The compiled ``cs_run`` (n fixed-grid steps in one call), or None with the Python step."""
    return _loaded.get("run") if kernel() is not None else None



LOG_SOURCE = HERE / "log_kernel.c"


class LogKernel:
    """The loaded ``log_kernel.c``: ``gather(dst, n, addr, len)``, ``quaternions(R, n, stride, q)``,
    ``compose(...)``, ``compose_stamped(...)``, ``compose_rows(...)``, ``scene_batch(...)``, ``tf_merge(...)``, ``select(...)``, ``select_sorted(...)``, ``values(...)``
    and ``trail(...)`` (ctypes functions taking addresses; cosim/mcap_file.py, cosim/mcap_layout.py and
    cosim/foxglove_scene.py call them)."""

    def __init__(self, dll: ctypes.CDLL):
        sha = ctypes.CFUNCTYPE(ctypes.c_char_p)(("lk_source_sha256", dll))().decode()
        want = hashlib.sha256(LOG_SOURCE.read_bytes()).hexdigest()
        if sha != want:
            raise KernelError(f"the logger's compiled helpers were built from another log_kernel.c (built "
                              f"{sha[:12]}, installed source {want[:12]}): reinstall golfsim (pip install -e . in a checkout)")
        u64, p = ctypes.c_uint64, ctypes.c_void_p
        self.dll = dll
        self.gather = ctypes.CFUNCTYPE(u64, p, u64, p, p)(("lk_gather", dll))
        self.quaternions = ctypes.CFUNCTYPE(None, p, u64, u64, p)(("lk_quaternions", dll))
        self.compose = ctypes.CFUNCTYPE(u64, u64, p, p, p, p, u64, u64, u64, p, p, p, p, p, p)(("lk_compose", dll))
        i64, f8 = ctypes.c_int64, ctypes.c_double
        self.select = ctypes.CFUNCTYPE(u64, p, u64, i64, p, f8, f8, p)(("lk_select", dll))
        self.select_sorted = ctypes.CFUNCTYPE(u64, p, u64, i64, p, f8, p)(("lk_select_sorted", dll))
        s = ctypes.c_char_p                  # bytes (their buffer), or None
        self.compose_stamped = ctypes.CFUNCTYPE(u64, u64, p, u64, s, u64, p, u64, u64, u64, p, p, p, p, p, u64, p)(
            ("lk_compose_stamped", dll))
        # with the GIL held (PYFUNCTYPE): it may call the interpreter's repr of a double (below)
        self.compose_rows = ctypes.PYFUNCTYPE(u64, u64, p, u64, s, u64, p, u64, i64, p, p, u64, p, u64, u64, p, p, p,
                                              p, p, u64, p, p, p, p)(("lk_compose_rows", dll))
        self.scene_batch = ctypes.PYFUNCTYPE(u64, p, p, u64, i64, u64, p, i64, p, f8, p, p, u64, p)(
            ("lk_scene_batch", dll))
        self.tf_merge = ctypes.CFUNCTYPE(u64, u64, p, p, p, p, p, u64, u64, u64, p, p, p, p, p, u64, p, p, u64)(
            ("lk_tf_merge", dll))
        self.sim_time_fields = ctypes.PYFUNCTYPE(u64, u64, p, p, u64, p, p, p)(("lk_sim_time_fields", dll))
        # Python's repr of a float is PyOS_double_to_string(x, 'r', 0, Py_DTSF_ADD_DOT_0, NULL) and
        # PyMem_Free of the string (Objects/floatobject.c float_repr): their addresses, for the helpers
        # that write a sample time's repr (0: the texts are made in Python)
        try:
            api = ctypes.pythonapi
            self.repr_fns = (ctypes.cast(api.PyOS_double_to_string, p).value or 0,
                             ctypes.cast(api.PyMem_Free, p).value or 0)
        except (AttributeError, OSError):
            self.repr_fns = (0, 0)
        # the helpers keep the texts by the doubles' bits with the GIL held: not on a build without one
        if not all(self.repr_fns) or not getattr(sys, "_is_gil_enabled", lambda: True)():
            self.repr_fns = (0, 0)
        self.values = ctypes.CFUNCTYPE(u64, p, u64, i64, p, p, u64, p, p, u64)(("lk_values", dll))
        self.trail = ctypes.PYFUNCTYPE(u64, u64, p, p, s, u64, u64, s, u64, s, u64, p, u64, p, u64, p, p, i64, p, p)(
            ("lk_trail", dll))


def _load_log() -> LogKernel:
    path = log_library_path()
    if sys.byteorder != "little":      # it writes the doubles of protobuf's little-endian wire format as they are
        raise KernelError("it writes doubles in the host's byte order, and this host is big-endian")
    if path is None:
        raise KernelError("they were not built when golfsim was installed (no C compiler then?); "
                          "reinstall golfsim with a C compiler")
    return LogKernel(ctypes.CDLL(str(path)))


#: the environment as CPython keeps it (os.environ's bytes mapping, updated by every os.environ
#: change): a missing key looked up without os.environ.get's KeyError (≈ 2 µs, the logger asks ≈ 50
#: times a drive); None elsewhere (os.environ then)
_ENV_DATA = getattr(os.environ, "_data", None) if os.name == "posix" else None
_ENV_KEY = ENV.encode()


def log_kernel() -> LogKernel | None:
    """The logger's compiled helpers, or None for their Python references (``GOLFSIM_STEP_KERNEL``
    = python, or not built: a warning, as for the step). Without ``GOLFSIM_STEP_KERNEL`` ("auto")
    and once loaded, the loaded helpers at once (what :func:`_load_or_fall_back` returns then)."""
    if _ENV_DATA is not None and _ENV_KEY not in _ENV_DATA and "log" in _loaded:
        return _loaded["log"]
    return _load_or_fall_back("log", "the logger's compiled helpers are",
                              "the logger's Python path (the same log, slower)", _load_log)
