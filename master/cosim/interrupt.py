"""Ctrl-C (and SIGTERM) during a run: stop at the next step boundary, keep what was computed.

During set-up a Ctrl-C raises KeyboardInterrupt at once (there is nothing to save yet; inside an
FMU that settles it comes back as a refused call); while the loop steps, the first Ctrl-C asks
it to stop at the next step boundary and a second raises KeyboardInterrupt inside the step,
which the FMUs undo.
"""

import signal
import sys
import threading
from contextlib import contextmanager


class Interrupt:
    """Ctrl-C state of the current run: ``requested`` after the first Ctrl-C, ``stepping``
    while the loop steps (then the loop stops at the next step boundary)."""

    requested = False
    stepping = False


@contextmanager
def interruptible(announce=True):
    """SIGINT handling for a run: during set-up Ctrl-C raises KeyboardInterrupt at once (there
    is nothing to save yet; inside an FMU that settles it comes back as a refused call); while
    stepping, the first Ctrl-C asks the loop to stop at the next step boundary and a second
    raises KeyboardInterrupt. Only in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    Interrupt.requested = Interrupt.stepping = False

    def handler(signum, frame):
        first = not Interrupt.requested
        Interrupt.requested = True
        if Interrupt.stepping and first:
            if announce:
                sys.stderr.write(
                    "\nsandframe: stopping at the next step boundary (Ctrl-C again to stop now)\n"
                )
            return
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        Interrupt.requested = Interrupt.stepping = False
