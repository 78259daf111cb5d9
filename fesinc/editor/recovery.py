"""The recovery file written in the background, so that an edit's answer does not wait for it.

Writing the whole animation out costs about 0.25 s at 1000 control points, more than
the edit itself. The editor hands each new unsaved animation (or "saved: remove the
file") to a :class:`RecoveryWriter`, which writes the latest one a short quiet moment
after the last change, in its own thread; a change made meanwhile replaces the one
waiting. Quiet means no request either (:meth:`RecoveryWriter.activity`): the write
holds the interpreter for its whole time, so during a drag's live previews it waits
for the drag to end (at most ``max_wait`` seconds after the change, 5 by default).
:meth:`RecoveryWriter.flush` waits until what was handed over is on disk (the server
calls it when it stops).
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

from fesinc.io.atomic import atomic_write
from fesinc.io.jsonformat import dumps
from fesinc.model.animation import Model

__all__ = ["RecoveryWriter"]


class RecoveryWriter:
    """Writes (or removes) one recovery file at a time, the latest handed over, in a thread.

    Parameters
    ----------
    delay
        Seconds without a new change or request before the file is written (a run of
        quick edits is written once, after the drag's previews).
    max_wait
        Seconds after a change by which it is written, requests or not.
    """

    def __init__(self, delay: float = 0.3, max_wait: float = 5.0) -> None:
        self.delay = delay
        self.max_wait = max_wait
        self._first = 0.0  # when the change waiting was first handed over
        self._seen = 0.0  # the last request (activity)
        self.error: str | None = None  # the last write that failed, said in the page's notice
        self._cond = threading.Condition()
        self._pending: tuple[Path, Model | None] | None = None
        self._last = 0.0
        self._busy = False
        self._hurry = 0
        self._thread: threading.Thread | None = None

    def put(self, path: Path, model: Model | None) -> None:
        """Have ``path`` hold ``model`` (``None``: have no file there), soon.

        Parameters
        ----------
        path
            The recovery file.
        model
            The unsaved animation, or ``None`` to remove the file.
        """
        with self._cond:
            if self._pending is None:
                self._first = time.monotonic()
            self._pending = (path, model)
            self._last = time.monotonic()
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="fesinc-recovery",
                                                daemon=True)
                self._thread.start()
            self._cond.notify_all()

    def activity(self) -> None:
        """Say that a request came: a write waiting waits for a quiet moment again."""
        with self._cond:
            self._seen = time.monotonic()

    def _wait_left(self) -> float:
        """Seconds until the change waiting is written (0: now), under the lock."""
        now = time.monotonic()
        if self._hurry:
            return 0.0
        return max(0.0, min(self.delay - (now - max(self._last, self._seen)),
                            self.max_wait - (now - self._first)))

    def flush(self, timeout: float = 30.0) -> bool:
        """Write what is waiting now, and wait until it is written.

        Parameters
        ----------
        timeout
            The longest wait, in seconds.

        Returns
        -------
        bool
            Whether everything handed over is on disk (or removed).
        """
        end = time.monotonic() + timeout
        with self._cond:
            self._hurry += 1
            self._cond.notify_all()
            try:
                while self._pending is not None or self._busy:
                    left = end - time.monotonic()
                    if left <= 0:
                        return False
                    self._cond.wait(left)
                return True
            finally:
                self._hurry -= 1

    def _run(self) -> None:
        while True:
            with self._cond:
                while self._pending is None:
                    self._cond.wait()
                while (left := self._wait_left()) > 0:
                    self._cond.wait(left)
                assert self._pending is not None
                (path, model), self._pending = self._pending, None
                self._busy = True
            try:
                if model is None:
                    path.unlink(missing_ok=True)
                else:
                    atomic_write(path, dumps(model))
                self.error = None
            except OSError as exc:
                self.error = f"the recovery file {path} cannot be written: {exc.strerror or exc}"
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()
