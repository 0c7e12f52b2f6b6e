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

SIGNALS = (signal.SIGINT, signal.SIGTERM)  # Ctrl-C, and what kill, timeout and schedulers send


class Interrupt:
    """Ctrl-C / SIGTERM state of the current run: ``requested`` after the first one,
    ``stepping`` while the loop steps (then the loop stops at the next step boundary),
    ``signum`` the signal that asked (kept after the run, for the message and exit code)."""

    requested = False
    stepping = False
    signum: int | None = None

    @classmethod
    def why(cls) -> str:
        """What stopped the run, in the words of a message."""
        return "terminated (SIGTERM)" if cls.signum == signal.SIGTERM else "interrupted by the user (Ctrl-C)"

    @classmethod
    def exit_code(cls) -> int:
        """128 + the signal: 130 for Ctrl-C, 143 for SIGTERM."""
        return 128 + int(cls.signum or signal.SIGINT)


def raise_keyboard_interrupt(signum, frame):
    """A SIGTERM handler outside a run's loop: stop like Ctrl-C (what was computed is kept)."""
    Interrupt.signum = signum
    raise KeyboardInterrupt


@contextmanager
def interruptible(announce=True):
    """SIGINT and SIGTERM handling for a run, both the same way: during set-up a signal raises
    KeyboardInterrupt at once (there is nothing to save yet; inside an FMU that settles it comes
    back as a refused call); while stepping, the first asks the loop to stop at the next step
    boundary and a second raises KeyboardInterrupt. Only in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    Interrupt.requested = Interrupt.stepping = False
    Interrupt.signum = None

    def handler(signum, frame):
        first = not Interrupt.requested
        Interrupt.requested = True
        Interrupt.signum = signum
        if Interrupt.stepping and first:
            if announce:
                sys.stderr.write(
                    f"\nsandframe: {Interrupt.why()}: stopping at the next step boundary "
                    "(again to stop now)\n"
                )
            return
        raise KeyboardInterrupt

    previous = {s: signal.signal(s, handler) for s in SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        Interrupt.requested = Interrupt.stepping = False
