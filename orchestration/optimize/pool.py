"""Where the optimiser's evaluations run: persistent workers that each keep a ``DriveSession``.

- ``LocalPool``: one session in this process (``--workers 1``: no Dask, no worker processes).
- ``DaskPool``: a Dask distributed cluster — a ``LocalCluster`` of worker processes on this machine
  (the default for ``--workers N > 1``) or a remote scheduler (``--scheduler tcp://HOST:PORT``); both
  run the same code: ``SessionPlugin`` (a Dask worker plugin) gives every worker its own
  ``DriveSession`` (one per worker thread), created at the worker's first evaluation and reused with
  fmi2Reset for every evaluation after it — the FMUs are loaded once per worker, never per evaluation.

``pool.map(params_list, stop, on_result)`` evaluates a batch (``on_result(i, result)`` as each
arrives, so an interrupted batch keeps what it finished). An evaluation is ``{component: {name: value}} -> dict`` (``Evaluation.as_dict()`` plus ``models``,
the GUIDs of the FMUs that computed it, so a worker running other models is caught). Every
evaluation sets the same parameter names, so a session's earlier evaluations cannot leak into it.

Starting a pool is bounded and interruptible:

- **local workers**: at most ``LOCAL_WORKERS_PER_CORE`` × the cores (``local_worker_limit``; the
  environment's ``GOLFSIM_MAX_LOCAL_WORKERS`` raises it), checked before any process starts; the
  cluster is started with SIGINT/SIGTERM held (``cosim.interrupts.deferred``) so that it is either
  whole (and then closed whole) or not started;
- **a scheduler** (``connect_scheduler``): the address is parsed first (``tcp://HOST:PORT``,
  ``tls://HOST:PORT`` or ``HOST:PORT``; anything else is a ``PoolError``), then probed with a plain
  socket, all within ``connect_timeout_s``: the TCP connection, then the first bytes of Dask's
  handshake, which a Dask server sends as soon as it accepts (an 8-byte length, then a msgpack
  dict naming its ``pickle-protocol``). A server that accepts and says nothing, an HTTP server
  (it waits for a request), a length no handshake has, end as one ``PoolError`` line at the
  timeout; only then does Dask's client connect (its ``timeout`` the same bound). Signals are not
  held while connecting: Ctrl-C and SIGTERM stop a connection in progress at once. Dask's protocol
  unpickles what the scheduler sends: use ``--scheduler`` only with a scheduler on a network you
  trust. ``tls://`` uses Dask's own TLS configuration (``distributed.comm.tls.*``, e.g.
  ``DASK_DISTRIBUTED__COMM__TLS__CA_FILE``, ``..._TLS__CLIENT__CERT``, ``..._TLS__CLIENT__KEY``).
"""
from __future__ import annotations

import logging
import os
import socket
import struct
import sys
import threading
import time

from distributed.diagnostics.plugin import WorkerPlugin

from golfsim.orchestration.optimize.run import Interrupted

PLUGIN_NAME = "golfsim-drive-session"
#: local Dask workers allowed per core (each is a process holding the FMUs; more than a few per core
#: only queue for the CPU and cost memory and start-up time)
LOCAL_WORKERS_PER_CORE = 4
#: the environment variable that sets another limit of local workers (a whole number >= 1)
LOCAL_WORKERS_ENV = "GOLFSIM_MAX_LOCAL_WORKERS"
#: Dask's default scheduler port (an address without one)
DEFAULT_SCHEDULER_PORT = 8786
#: the largest first message a Dask server sends (its handshake is ~100 bytes of msgpack)
_MAX_HANDSHAKE_BYTES = 64 * 1024


class PoolError(RuntimeError):
    """The pool cannot run evaluations (unreachable scheduler, no workers, other models)."""


def local_worker_limit() -> int:
    """The most local workers a pool starts: LOCAL_WORKERS_PER_CORE x the cores, or $GOLFSIM_MAX_LOCAL_WORKERS."""
    text = os.environ.get(LOCAL_WORKERS_ENV, "").strip()
    if text:
        try:
            n = int(text)
        except ValueError:
            n = 0
        if n < 1:
            raise PoolError(f"{LOCAL_WORKERS_ENV}={text!r} is not a whole number >= 1")
        return n
    return LOCAL_WORKERS_PER_CORE * (os.cpu_count() or 1)


def check_local_workers(n_workers: int, option: str = "--workers") -> None:
    """PoolError, naming the limit and how to lift it, when n_workers local workers are too many."""
    limit = local_worker_limit()
    if n_workers > limit:
        why = (f"{LOCAL_WORKERS_PER_CORE} per core, {os.cpu_count() or 1} cores here"
               if not os.environ.get(LOCAL_WORKERS_ENV, "").strip() else f"{LOCAL_WORKERS_ENV}")
        raise PoolError(f"{option} {n_workers}: at most {limit} local workers ({why}); give fewer, run them on a "
                        f"cluster with --scheduler, or set {LOCAL_WORKERS_ENV}=N to allow more")


def parse_scheduler_address(address: str) -> tuple[str, str, int]:
    """(scheme, host, port) of ``tcp://HOST:PORT``, ``tls://HOST:PORT`` or ``HOST:PORT`` (port default
    8786); anything else is a PoolError naming the forms."""
    forms = "give tcp://HOST:PORT (or tls://HOST:PORT), e.g. tcp://127.0.0.1:8786"
    text = address.strip()
    scheme, sep, loc = text.partition("://")
    if not sep:
        scheme, loc = "tcp", text
    if scheme not in ("tcp", "tls"):
        raise PoolError(f"--scheduler {address}: {scheme!r} is not a Dask scheduler scheme golfsim connects to; {forms}")
    if loc.startswith("["):                       # [IPv6]:PORT
        host, close, rest = loc[1:].partition("]")
        if not close or (rest and not rest.startswith(":")):
            raise PoolError(f"--scheduler {address}: not a HOST:PORT address; {forms}")
        port_s = rest[1:]
    else:
        host, _, port_s = loc.rpartition(":") if ":" in loc else (loc, "", "")
        if ":" in host:
            raise PoolError(f"--scheduler {address}: not a HOST:PORT address (an IPv6 host goes in brackets, "
                            f"tcp://[::1]:8786); {forms}")
    if not host or "/" in host or any(c.isspace() for c in host):
        raise PoolError(f"--scheduler {address}: no host; {forms}")
    if port_s == "":
        port = DEFAULT_SCHEDULER_PORT
    else:
        try:
            port = int(port_s)
        except ValueError:
            port = -1
        if not 1 <= port <= 65535:
            raise PoolError(f"--scheduler {address}: the port {port_s!r} is not a TCP port (1..65535); {forms}")
    return scheme, host, port


def _recv_exactly(sock: socket.socket, n: int, deadline: float) -> bytes:
    buf = b""
    while len(buf) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionResetError("the server closed the connection")
        buf += chunk
    return buf


def probe_scheduler(address: str, timeout_s: float, security=None) -> str:
    """Check within timeout_s that a Dask server answers at address (see the module docstring);
    returns the address in Dask's form. Every failure is a PoolError of one line; a signal
    (SIGINT, SIGTERM as Terminated) interrupts it at once."""
    scheme, host, port = parse_scheduler_address(address)
    where = f"--scheduler {address}"
    deadline = time.monotonic() + timeout_s
    try:
        sock = socket.create_connection((host, port), timeout=timeout_s)
    except socket.gaierror as e:
        raise PoolError(f"{where}: the host {host!r} is not known ({e.strerror or e})") from None
    except TimeoutError:
        raise PoolError(f"{where}: cannot reach the Dask scheduler within {timeout_s:g} s (--connect-timeout); is "
                        "one running there ('dask scheduler')?") from None
    except OSError as e:
        raise PoolError(f"{where}: cannot reach the Dask scheduler ({e.strerror or e}); start one with 'dask "
                        "scheduler' and workers with 'dask worker ADDRESS' (README)") from None
    try:
        if scheme == "tls":
            ctx = None
            if security is not None:
                ctx = security.get_connection_args("client").get("ssl_context")
            if ctx is None:
                raise PoolError(f"{where}: tls:// needs Dask's TLS configuration (distributed.comm.tls.ca-file, "
                                "client.cert, client.key: e.g. DASK_DISTRIBUTED__COMM__TLS__CA_FILE)")
            sock.settimeout(max(0.001, deadline - time.monotonic()))
            try:
                sock = ctx.wrap_socket(sock, server_hostname=host)
            except TimeoutError:
                raise
            except OSError as e:
                raise PoolError(f"{where}: the TLS handshake failed ({e})") from None
        try:
            head = _recv_exactly(sock, 8, deadline)
            (n,) = struct.unpack("<Q", head)
            if not 0 < n <= _MAX_HANDSHAKE_BYTES:
                raise PoolError(f"{where}: the server there is not a Dask scheduler (its first bytes {head!r} are no "
                                "Dask handshake); give the address 'dask scheduler' prints")
            body = _recv_exactly(sock, n, deadline)
        except TimeoutError:
            raise PoolError(f"{where}: the server accepted the connection but sent no Dask handshake within "
                            f"{timeout_s:g} s (--connect-timeout): it is not a Dask scheduler (an HTTP server, "
                            "another service), or it hangs") from None
        except OSError as e:
            raise PoolError(f"{where}: the connection failed during Dask's handshake ({e.strerror or e})") from None
        if b"pickle-protocol" not in body:
            raise PoolError(f"{where}: the server there is not a Dask scheduler (its first message is no Dask "
                            "handshake); give the address 'dask scheduler' prints")
    finally:
        sock.close()
    return f"{scheme}://[{host}]:{port}" if ":" in host else f"{scheme}://{host}:{port}"


def connect_scheduler(address: str, timeout_s: float):
    """A ``distributed.Client`` of the scheduler at address, probed first (``probe_scheduler``), the
    whole connection bounded by timeout_s and interruptible; a failure is a PoolError of one line."""
    from distributed import Client
    from distributed.security import Security
    security = Security()                         # Dask's configuration (its TLS settings for tls://)
    url = probe_scheduler(address, timeout_s, security)
    try:
        return Client(url, timeout=timeout_s, security=security)
    except BaseException as e:
        # the connection is abandoned (a failure, Ctrl-C, SIGTERM): its one line says so, not Dask's
        # log lines about the half-open stream it collects afterwards
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        if not isinstance(e, (OSError, TimeoutError)):
            raise
        why = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
        raise PoolError(f"--scheduler {address}: the server sent a Dask handshake, but Dask's client could not "
                        f"connect within {timeout_s:g} s (--connect-timeout; {why})") from None


#: the warning filter the resource tracker gets (module field: where its warnings.warn is called)
RESOURCE_TRACKER_QUIET = "ignore::UserWarning:multiprocessing.resource_tracker"


def _quiet_resource_tracker() -> None:
    """The local cluster's worker processes have multiprocessing start the resource tracker, a process
    that outlives golfsim and, when golfsim ends by os._exit after SIGTERM or Ctrl-C (cli/main.py),
    frees the workers' semaphores itself with a two-line UserWarning ("There appear to be N leaked
    semaphore objects") after golfsim's one line. It receives the interpreter's -W options when it
    starts (multiprocessing.util._args_from_interpreter_flags): this filter, added before it starts,
    keeps it to its cleaning. Nothing else is filtered."""
    if RESOURCE_TRACKER_QUIET not in sys.warnoptions:
        sys.warnoptions.append(RESOURCE_TRACKER_QUIET)


def models_of(session) -> dict[str, str]:
    """Component -> GUID of the FMU the session runs (the GUID digests the model's sources)."""
    return {name: f.guid for name, f in session.fmus.items()}


def rebuilt(old: dict | None, new: dict | None) -> str:
    """The components whose FMU build differs between two ``models_of`` maps, in words ("" if none):
    "golfer {GUID} -> {GUID}, ..." (a GUID digests the model's sources)."""
    old, new = old or {}, new or {}
    return ", ".join(f"{c} {old.get(c, 'none')} -> {new.get(c, 'none')}"
                     for c in sorted(set(old) | set(new)) if old.get(c) != new.get(c))


def evaluate_in(session, params: dict) -> dict:
    out = session.evaluate(params).as_dict()
    out["models"] = models_of(session)
    return out


class SessionPlugin(WorkerPlugin):
    """A ``DriveSession`` per worker thread, built from the problem's fixed parameter overrides."""

    idempotent = False

    def __init__(self, overrides: dict, fmu_sources: dict | None = None):
        self.overrides = overrides
        self.fmu_sources = fmu_sources or {}
        self._local = threading.local()
        self._sessions: list = []

    def __getstate__(self):
        return {"overrides": self.overrides, "fmu_sources": self.fmu_sources}

    def __setstate__(self, state):
        self.__init__(state["overrides"], state["fmu_sources"])

    def setup(self, worker) -> None:
        pass

    def session(self):
        s = getattr(self._local, "session", None)
        if s is None:
            from golfsim.orchestration.drive.session import DriveSession
            s = self._local.session = DriveSession(self.overrides, fmu_sources=self.fmu_sources)
            self._sessions.append(s)
        return s

    def teardown(self, worker) -> None:
        for s in self._sessions:
            s.close()
        self._sessions = []


def _evaluate_on_worker(params: dict) -> dict:
    from distributed import get_worker
    return evaluate_in(get_worker().plugins[PLUGIN_NAME].session(), params)


class LocalPool:
    """Evaluations in this process, one at a time (callers in several threads take turns)."""

    n_workers = 1
    description = "1 worker (in process)"

    def __init__(self, overrides: dict, fmu_sources: dict | None = None):
        from golfsim.cosim.interrupts import deferred
        from golfsim.orchestration.drive.session import DriveSession
        with deferred():        # the session is loaded whole (then closed whole) or not at all
            self.session = DriveSession(overrides, fmu_sources=fmu_sources)
        self._lock = threading.Lock()

    def map(self, params_list: list[dict], stop: threading.Event, on_result=None) -> list[dict]:
        out = []
        for i, p in enumerate(params_list):
            if stop.is_set():
                raise Interrupted()
            with self._lock:
                out.append(evaluate_in(self.session, p))
            if on_result is not None:
                on_result(i, out[-1])
        return out

    def close(self) -> None:
        self.session.close()


class DaskPool:
    """Evaluations on Dask workers (a LocalCluster of ``n_workers`` processes, or ``address``)."""

    def __init__(self, overrides: dict, fmu_sources: dict | None = None, n_workers: int = 2,
                 address: str | None = None, connect_timeout_s: float = 10.0):
        import dask
        from distributed import Client, LocalCluster

        from golfsim.cosim.interrupts import deferred
        self.cluster = None
        self.client = None
        dask.config.set({"distributed.worker.daemon": False, "distributed.admin.tick.limit": "1h"})
        if address is None:
            check_local_workers(n_workers)
            # the local cluster's workers run one evaluation after another: no statistical profiler
            # sampling their stacks every 10 ms, no work stealing, a slower system monitor (together
            # 83 -> 80 ms per evaluation through the pool, one worker busy; the in-process
            # evaluation was 66 ms)
            dask.config.set({"distributed.worker.profile.enabled": False, "distributed.scheduler.work-stealing": False,
                             "distributed.admin.system-monitor.interval": "10s"})
            _quiet_resource_tracker()
            with deferred():    # a signal while the cluster starts is answered once it is whole (then closed whole)
                self.cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                            dashboard_address=":0", silence_logs=logging.ERROR)
                try:
                    self.client = Client(self.cluster)
                    self._register(overrides, fmu_sources)
                except BaseException:
                    self.close()
                    raise
        else:                   # not deferred: Ctrl-C and SIGTERM end a connection in progress at once
            self.client = connect_scheduler(address, connect_timeout_s)
            try:
                try:
                    self.client.wait_for_workers(max(1, n_workers or 1), timeout=connect_timeout_s)
                except (OSError, TimeoutError):
                    raise PoolError(f"the Dask scheduler at {address} has no workers after {connect_timeout_s:g} s; "
                                    f"start them with 'dask worker {address} --nthreads 1 --nworkers N'") from None
                self._register(overrides, fmu_sources)
            except BaseException:
                self._close_client()
                raise
        where = f"on {address}" if address else "local Dask cluster"
        self.description = f"{self.n_workers} worker{'s' if self.n_workers != 1 else ''} ({where})"

    def _register(self, overrides: dict, fmu_sources: dict | None) -> None:
        self.client.register_plugin(SessionPlugin(overrides, fmu_sources), name=PLUGIN_NAME)
        self.n_workers = sum(w["nthreads"] for w in self.client.scheduler_info(n_workers=-1)["workers"].values())

    def _close_client(self) -> None:
        try:
            self.client.close(timeout=2)
        except Exception:  # noqa: BLE001 - closing after a failure: the failure is what is reported
            pass

    def map(self, params_list: list[dict], stop: threading.Event, on_result=None) -> list[dict]:
        """Evaluate on the workers; ``on_result(i, result)`` as each one arrives (in any order)."""
        from distributed import wait
        futures = [self.client.submit(_evaluate_on_worker, p, pure=False) for p in params_list]
        out: list = [None] * len(futures)
        waiting = set(range(len(futures)))
        try:
            while waiting:
                if stop.is_set():
                    raise Interrupted()
                try:                      # block until one is done (no polling: the client shares this process)
                    wait([futures[i] for i in waiting], timeout=0.25, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    continue
                for i in [i for i in waiting if futures[i].done()]:
                    waiting.discard(i)
                    try:
                        out[i] = futures[i].result()
                    except Exception as e:    # a worker died (a failed swing is a result, not an exception)
                        raise PoolError(f"a Dask worker failed: {type(e).__name__}: {e}") from e
                    if on_result is not None:
                        on_result(i, out[i])
            return out
        except BaseException:
            for f in futures:
                f.cancel()
            raise

    def close(self) -> None:
        try:
            if self.client is not None:
                self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

