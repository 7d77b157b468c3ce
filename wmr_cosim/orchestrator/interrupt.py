"""Stopping a run on a signal at the next macro step, never inside an FMU call.

The project's FMUs are Python (pythonfmu): a ``KeyboardInterrupt`` raised by Python's
signal handler lands in whatever Python code runs at that moment, usually an FMU's
``do_step``, which pythonfmu turns into a failed FMI call; the run would then be
reported as a component failure.  So while FMUs run, :class:`StopSignals` only notes
the signal; the master checks the note once per macro step and stops with
:class:`RunInterrupted`, carrying the results so far.  Outside that stretch (reading the
SSP, writing results) a signal raises :class:`RunInterrupted` at once, so ``with``
blocks and ``finally`` clauses clean up as for Ctrl-C.  A second signal while the note
is pending raises at once as well (for an FMU that hangs in a call).

Exit statuses follow the shell's convention, 128 + the signal number: 130 for SIGINT,
143 for SIGTERM, 129 for SIGHUP.
"""

import contextlib
import signal
import threading

__all__ = ["RunInterrupted", "StopSignals", "deferring"]


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by a signal.

    Attributes
    ----------
    signum : int
        The signal (``signal.SIGINT`` for Ctrl-C or a stop requested through an Event).
    time : float or None
        Simulation time the run reached, if it had started stepping.
    partial : RunResult or None
        The rows computed so far.
    """

    def __init__(self, signum=signal.SIGINT, time=None, partial=None):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)
        self.time = time
        self.partial = partial

    @property
    def exit_status(self):
        return 128 + self.signum

    @property
    def signal_name(self):
        return signal.Signals(self.signum).name


class StopSignals:
    """While entered (in the main thread): the given signals stop a run instead of killing the process.

    Has ``is_set()`` like a :class:`threading.Event`, so the master can poll it; elsewhere
    (another thread) entering installs nothing and the object is a plain stop request,
    set by :meth:`set`.
    """

    def __init__(self, signums=(signal.SIGINT,)):
        self.signums = tuple(signums)
        self.signum = None
        self._event = threading.Event()
        self._deferring = 0
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in self.signums:
                self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def __exit__(self, *exc):
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous.clear()

    def _handler(self, signum, frame):
        if self._deferring and not self._event.is_set():
            self.set(signum)
            return
        raise RunInterrupted(signum)

    def set(self, signum=signal.SIGINT):
        """Ask the run to stop at the next macro step."""
        self.signum = signum
        self._event.set()

    def is_set(self):
        return self._event.is_set()

    @contextlib.contextmanager
    def deferred(self):
        """Within this block a signal only sets the stop request (FMU calls run here)."""
        self._deferring += 1
        try:
            yield
        finally:
            self._deferring -= 1


def deferring(stop):
    """``stop.deferred()`` for a :class:`StopSignals`, nothing for a plain Event or None."""
    deferred = getattr(stop, "deferred", None)
    return deferred() if deferred is not None else contextlib.nullcontext()
