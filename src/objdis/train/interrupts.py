"""Ctrl-C and SIGTERM held off for a few lines: a step that must not stop halfway (a training update and the
metrics row that records it) finishes first, then the interrupt is raised as it would have been.

``objdis.cli.main`` turns SIGTERM into KeyboardInterrupt as Python does Ctrl-C; inside
:func:`deferred_interrupts` both only set a flag, and the KeyboardInterrupt comes when the block ends. So a
trainer's interrupt handler always finds its weights and counters in step and can save them: a SIGTERM that
lands mid-update (e.g. a session's end, a job scheduler) loses nothing since the last update.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Run the block with SIGINT and SIGTERM held; raise KeyboardInterrupt after it when one came. Signals
    reach only the main thread: elsewhere this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {s: signal.signal(s, lambda signum, frame: caught.append(signum)) for s in SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
    if caught:
        raise KeyboardInterrupt
