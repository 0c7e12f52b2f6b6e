"""Progress of a run on stderr: simulated time and ETA, and the start-up phases apart."""

import sys
import time
from contextlib import contextmanager


class Progress:
    """Simulated time and ETA on stderr: a live bar on a terminal, a line every ``every_s``
    seconds otherwise (log files get no carriage-return frames). Its clock starts with the
    stepping loop, so FMU start-up (settling, compiling) is reported apart. ``enabled`` may be
    a callable ``report(t_s, total_s)``, called instead (at most every 0.25 s, and at the end)."""

    def __init__(self, total_s: float, enabled, stream=None, every_s: float = 5.0):
        self.stream = stream or sys.stderr
        self.total, self.enabled = total_s, bool(enabled)
        self.report = enabled if callable(enabled) else None
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every = 0.25 if self.tty or self.report else every_s
        self.t0 = self.last = time.perf_counter()

    def start(self) -> None:
        """Restart the clock: the stepping starts now (start-up was reported apart)."""
        self.t0 = self.last = time.perf_counter()

    def __call__(self, t_s: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        done = t_s >= self.total
        if now - self.last < self.every and not done:
            return
        self.last = now
        if self.report is not None:
            self.report(t_s, self.total)
            return
        frac = min(1.0, t_s / self.total)
        el = now - self.t0
        eta = el / frac - el if frac > 0 else float("nan")
        text = f"t = {t_s:8.4f} / {self.total:.4f} s  elapsed {el:6.1f} s  ETA {eta:6.1f} s"
        if self.tty:
            bar = "#" * int(30 * frac)
            self.stream.write(f"\r[{bar:<30}] {text}" + ("\n" if done else ""))
        else:
            self.stream.write(f"{100 * frac:5.1f} %  {text}\n")
        self.stream.flush()


def phase(message: str, enabled: bool):
    """Print a start-up phase and, on leaving, how long it took."""

    @contextmanager
    def _phase():
        t0 = time.perf_counter()
        if enabled:
            sys.stderr.write(f"{message} ...\n")
            sys.stderr.flush()
        yield
        if enabled:
            sys.stderr.write(f"{message}: done in {time.perf_counter() - t0:.1f} s\n")
            sys.stderr.flush()

    return _phase()
