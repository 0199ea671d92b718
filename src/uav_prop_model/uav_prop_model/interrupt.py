"""Ctrl-C (SIGINT) and SIGTERM as a flag that the program checks, not an exception.

Python's own SIGINT handler raises KeyboardInterrupt wherever the main thread happens to be:
in the middle of an import (a traceback before ``main`` even runs), inside a subscription
callback that the executor's C++ code calls (rclpy logs ``[FATAL] ... Exception in
'subscriptions' callback`` and carries on), between two writes of a bag; rclpy's handler
(``rclpy.init``'s default) shuts the context down under a node being built
(``NotInitializedException``). :func:`caught` replaces both with a handler that only notes the
signal; the long loops (the node mains, bringup, the demo) look at the flag and stop where they
choose: the bag closed, the summary written. rclpy is then initialised with
``SignalHandlerOptions.NO``.

    with interrupt.caught() as stop:      # restores the previous handlers on exit
        while not stop:
            ...
    return stop.exit_code                  # 130 after SIGINT, 143 after SIGTERM, else 0

A signal the process was started with ignored (``nohup``, a background job of a
non-interactive shell) stays ignored. A third signal falls back to KeyboardInterrupt, for a
program stuck outside its loop.
"""
from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)
FORCE_AFTER = 3          # this many signals: KeyboardInterrupt after all


class Interrupt:
    """The first signal received (``signum``) and how many came."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.count = 0

    def __bool__(self) -> bool:
        return self.signum is not None

    @property
    def name(self) -> str | None:
        return None if self.signum is None else signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        """128 + the signal number (the shell's convention: 130 for Ctrl-C), 0 if none."""
        return 0 if self.signum is None else 128 + self.signum

    def handle(self, signum: int, frame=None) -> None:
        self.count += 1
        if self.signum is None:
            self.signum = signum
        if self.count >= FORCE_AFTER:
            raise KeyboardInterrupt


_active: Interrupt | None = None


def catch() -> Interrupt:
    """Install the flag handler for the rest of the process (a script's first statement, so
    a Ctrl-C during its imports is noted too); the same :class:`Interrupt` when already
    installed. Outside the main thread nothing is installed (signals go to the main thread)."""
    global _active
    if _active is None:
        _active = Interrupt()
        if threading.current_thread() is threading.main_thread():
            for s in SIGNALS:
                if signal.getsignal(s) is not signal.SIG_IGN:
                    signal.signal(s, _active.handle)
    return _active


@contextlib.contextmanager
def caught() -> Iterator[Interrupt]:
    """:func:`catch` for the duration of the block; the handlers found are restored after
    (an already active catch is used as it is and left in place)."""
    global _active
    if _active is not None:
        yield _active
        return
    main = threading.current_thread() is threading.main_thread()
    previous = {s: signal.getsignal(s) for s in SIGNALS} if main else {}
    stop = catch()
    try:
        yield stop
    finally:
        _active = None
        for s, h in previous.items():
            signal.signal(s, h)
