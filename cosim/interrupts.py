"""SIGINT and SIGTERM: one way to stop a run, and critical sections they cannot tear.

``sigterm_as_interrupt()`` makes SIGTERM raise :class:`golfsim.cosim.errors.Terminated` (a
KeyboardInterrupt), so a terminated run stops like a Ctrl-C one: the master records an
``interrupted`` error and the log is closed readable. ``deferred()`` holds either signal while a
record is half written and delivers it afterwards.
"""
from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from .errors import Terminated

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _raise_terminated(signum, frame):
    raise Terminated()


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises Terminated (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


_depth = 0          # deferred blocks open in the main thread (a nested one is inside the outer one's hold)


@contextmanager
def deferred(deliver: bool = True) -> Iterator[None]:
    """Hold SIGINT/SIGTERM that arrive inside the block; deliver them (in arrival order) after it
    (``deliver=False``: drop them, for a block that is already the answer to a first signal, e.g.
    waiting for the threads that still run FMUs before they are freed). A block inside another
    one (the logger's chunk close inside its flush) delivers to the outer one's hold, so it holds
    nothing itself and costs nothing (one with ``deliver=False`` still drops what it catches)."""
    global _depth
    if (_depth and deliver) or threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {}
    try:
        for s in SIGNALS:
            previous[s] = signal.signal(s, lambda signum, frame: caught.append(signum))
    except (ValueError, OSError):       # no signal support here: nothing to defer
        for s, h in previous.items():
            signal.signal(s, h)
        yield
        return
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        for s, h in previous.items():
            signal.signal(s, h)
        for s in caught[:1] if deliver else ():
            handler = previous[s]
            if callable(handler):
                handler(s, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(s)
