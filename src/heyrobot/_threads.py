"""Background threads that never hold up the program: a small daemon pool and query futures.

:class:`DaemonPool` is a minimal :class:`~concurrent.futures.ThreadPoolExecutor` whose threads
are daemons. The standard pool's threads are joined when the interpreter exits, so a language
model call in flight (an HTTP request with a long timeout) would keep a program that was
interrupted with Ctrl-C alive until the call returns; a daemon thread does not. A call that
raises anything, :class:`BaseException` included, fails its future and the thread goes on.

:class:`CallbackFuture` is a :class:`~concurrent.futures.Future` whose done-callbacks run on
a :class:`DaemonPool` of one thread instead of the thread that resolves it: the navigator's
worker resolves query futures, and a callback that waits for a follow-up query must not
block the worker that is to process it.
"""

from __future__ import annotations

import logging
import queue
import threading
import weakref
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any, TypeVar

__all__ = ["CallbackFuture", "DaemonPool"]

logger = logging.getLogger(__name__)

_T = TypeVar("_T")

JOIN_IDLE_S = 1.0
"""How long :meth:`DaemonPool.shutdown` waits for an idle thread to exit [s] (it exits at once;
this only bounds a scheduler hiccup). A thread still busy with a call is not waited for."""


@dataclass
class _Item:
    future: Future[Any]
    call: Callable[[], Any]


@dataclass
class _Worker:
    thread: threading.Thread | None = None
    busy: bool = False
    done: threading.Event = field(default_factory=threading.Event)


@dataclass
class _Shared:
    """What a pool's threads share with it; they hold no reference to the pool itself, so a
    pool nobody shut down is still collected, and its finalizer ends its threads."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    idle: int = 0


class DaemonPool:
    """Run calls on up to ``max_workers`` daemon threads, in submission order.

    Args:
        max_workers: Most threads (started on demand).
        name: Thread names are ``{name}_0``, ``{name}_1``, ...
    """

    def __init__(self, max_workers: int, name: str) -> None:
        self._max_workers = max_workers
        self._name = name
        self._queue: queue.SimpleQueue[_Item | None] = queue.SimpleQueue()
        self._shared = _Shared()
        self._lock = self._shared.lock
        self._workers: list[_Worker] = []
        self._closed = False
        # A pool dropped without shutdown() (an owner never closed) still ends its threads.
        weakref.finalize(self, _wake_all, self._queue, self._workers)

    @property
    def closed(self) -> bool:
        """Whether :meth:`shutdown` was called."""
        return self._closed

    def submit(self, fn: Callable[..., _T], /, *args: Any, **kwargs: Any) -> Future[_T]:
        """Queue ``fn(*args, **kwargs)``; its future holds the result or whatever it raised.

        Raises:
            RuntimeError: If the pool is shut down (like the standard pool).
        """
        future: Future[_T] = Future()
        with self._lock:
            if self._closed:
                raise RuntimeError("cannot schedule new calls after shutdown")
            self._queue.put(_Item(future=future, call=lambda: fn(*args, **kwargs)))
            if self._shared.idle > 0:
                self._shared.idle -= 1
            elif len(self._workers) < self._max_workers:
                self._start_worker()
        return future

    def _start_worker(self) -> None:
        worker = _Worker()
        worker.thread = threading.Thread(
            target=_work,
            args=(self._queue, self._shared, worker),
            name=f"{self._name}_{len(self._workers)}",
            daemon=True,
        )
        self._workers.append(worker)
        worker.thread.start()

    def shutdown(self, *, cancel_futures: bool = True) -> None:
        """Stop the threads: queued calls are cancelled, a call in flight finishes on its own.

        Idle threads have exited when this returns; a thread still inside a call is not
        waited for (it is a daemon, and exits when the call returns). Safe to call twice.
        """
        with self._lock:
            if self._closed:
                return
            self._closed = True
            workers = list(self._workers)
            if cancel_futures:
                while True:
                    try:
                        item = self._queue.get_nowait()
                    except queue.Empty:
                        break
                    if item is not None:
                        item.future.cancel()
            for _ in workers:
                self._queue.put(None)
        for worker in workers:
            if worker.thread is not threading.current_thread() and not worker.busy:
                worker.done.wait(JOIN_IDLE_S)


def _work(jobs: queue.SimpleQueue[_Item | None], shared: _Shared, worker: _Worker) -> None:
    """A pool thread: run queued calls until a ``None`` arrives."""
    try:
        while True:
            item = jobs.get()
            if item is None:
                return
            worker.busy = True
            try:
                _run_item(item)
            finally:
                worker.busy = False
                del item
                with shared.lock:
                    shared.idle += 1
    finally:
        worker.done.set()


def _wake_all(jobs: queue.SimpleQueue[_Item | None], workers: list[_Worker]) -> None:
    """Finalizer of a collected pool: one ``None`` per thread, so each exits."""
    for _ in workers:
        jobs.put(None)


def _run_item(item: _Item) -> None:
    if not item.future.set_running_or_notify_cancel():
        return
    try:
        result = item.call()
    except BaseException as exc:  # the thread must never die, whatever the call raised
        item.future.set_exception(exc)
    else:
        item.future.set_result(result)


class CallbackFuture(Future[_T]):
    """A future whose done-callbacks run on ``runner``, never on the thread resolving it.

    Callbacks run one at a time, in the order their futures resolved (or, for a future that
    is already done, in the order they were added). One that raises is logged and the next
    runs; one that blocks holds up only the callbacks behind it. Once ``runner`` is shut
    down, a callback runs in the thread that adds it or resolves the future, as with a plain
    :class:`~concurrent.futures.Future`.
    """

    def __init__(self, runner: DaemonPool) -> None:
        super().__init__()
        self._runner = runner

    def add_done_callback(self, fn: Callable[[Future[_T]], object]) -> None:
        """Call ``fn(future)`` on the callback thread once the future is done."""
        runner = self._runner

        def dispatch(future: Future[_T]) -> None:
            try:
                runner.submit(_call_logged, fn, future)
            except RuntimeError:  # the runner is shut down: call it here
                _call_logged(fn, future)

        super().add_done_callback(dispatch)


def _call_logged(fn: Callable[[Future[Any]], object], future: Future[Any]) -> None:
    try:
        fn(future)
    except BaseException:
        logger.exception("exception calling callback for %r", future)
