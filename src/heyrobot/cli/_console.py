"""The terminal of ``heyrobot chat``: one line to type in, a live status line, messages above.

On a terminal the input line has readline's editing and history (arrows, Ctrl-R, Ctrl-A/E,
Tab completes the built-in commands). The status line above it is redrawn every half second,
and messages from other threads (answers, the end of an episode, log lines) are printed
above the status line without breaking what is being typed.

How: Python's ``input()`` runs GNU readline in callback mode and, while an input hook is set
(``PyOS_InputHook``), calls it about ten times a second on the main thread between keys. The
hook drains the message queue and redraws the status line through readline's own
``rl_set_prompt`` and ``rl_forced_update_display`` (reached with ctypes), so the screen is
only ever written by the thread that owns readline. Where that is not possible (libedit,
``TERM=dumb``, no ctypes) the line still has readline's editing and a message is printed over
the line and the line drawn again; on a pipe (not a terminal) there is no prompt and every
message is a plain line.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import queue
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from types import FrameType
from typing import Any, Literal, TextIO

__all__ = ["Console", "ConsoleMode"]

logger = logging.getLogger(__name__)

ConsoleMode = Literal["live", "line", "plain"]
"""``live``: status line redrawn while typing; ``line``: readline editing, a status line
printed before each prompt; ``plain``: no prompt (standard input is not a terminal)."""

PROMPT = "> "
REFRESH_S = 0.5
"""How often the status line is redrawn while the user types [s]."""
MAX_LINE_CHARS = 4000
"""Longest input line taken (longer ones are cut; a request is far shorter)."""

_HOOK = ctypes.CFUNCTYPE(ctypes.c_int)


def _readline() -> Any:
    try:
        import readline
    except ImportError:  # Windows without pyreadline: input() without editing
        return None
    return readline


def _live_library(readline: Any) -> Any:
    """GNU readline's shared library with the calls the live mode needs, or ``None``."""
    if readline is None or "libedit" in (getattr(readline, "__doc__", "") or ""):
        return None
    if getattr(readline, "backend", "readline") != "readline":
        return None
    try:
        lib = ctypes.CDLL(readline.__file__)
        for name in ("rl_set_prompt", "rl_forced_update_display"):
            getattr(lib, name)
        ctypes.c_int.in_dll(lib, "rl_point")
        ctypes.c_void_p.in_dll(ctypes.pythonapi, "PyOS_InputHook")
    except (OSError, AttributeError, ValueError):
        return None
    lib.rl_set_prompt.argtypes = [ctypes.c_char_p]
    lib.rl_set_prompt.restype = ctypes.c_int
    lib.rl_forced_update_display.argtypes = []
    lib.rl_forced_update_display.restype = ctypes.c_int
    return lib


def _fit(text: str, width: int) -> str:
    """``text`` on one line of at most ``width`` characters (a status line never wraps)."""
    line = text.replace("\n", " ").replace("\r", " ")
    return line if len(line) <= width else line[: max(width - 3, 1)] + "..."


class Console:
    """The chat's terminal (see the module docs).

    Args:
        status: Returns the status line (called on the main thread, twice a second).
        commands: Words Tab completes at the start of the line.
        stdin: Where lines are read from.
        stdout: Where everything is written.
        mode: Force a mode (default: chosen from the streams and the terminal).
    """

    def __init__(
        self,
        status: Callable[[], str],
        *,
        commands: Sequence[str] = (),
        stdin: TextIO | None = None,
        stdout: TextIO | None = None,
        mode: ConsoleMode | None = None,
    ) -> None:
        self._status = status
        self._stdin = stdin if stdin is not None else sys.stdin
        self._out = stdout if stdout is not None else sys.stdout
        self._messages: queue.SimpleQueue[str] = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._reading = False
        self._shown = ""
        self._last_draw = 0.0
        self._hook: Any = None
        self._interrupted = False
        self._saved_hook: int | None = None
        self._lib: Any = None
        self._readline: Any = None
        self.mode: ConsoleMode = mode if mode is not None else self._choose_mode()
        if self.mode != "plain":
            self._readline = _readline()
        if self.mode == "live":
            self._lib = _live_library(self._readline)
            if self._lib is None:
                self.mode = "line"
        if self._readline is not None and commands:
            self._complete(list(commands))

    def _choose_mode(self) -> ConsoleMode:
        try:
            tty = self._stdin.isatty() and self._out.isatty()
        except (AttributeError, ValueError):
            tty = False
        if not tty:
            return "plain"
        if os.environ.get("TERM", "") in ("", "dumb"):
            return "line"
        return "live"

    def _complete(self, words: list[str]) -> None:
        rl = self._readline

        def complete(text: str, state: int) -> str | None:
            if rl.get_begidx() != 0:
                return None
            options = [w for w in words if w.startswith(text)]
            return options[state] + " " if state < len(options) else None

        rl.set_completer(complete)
        rl.set_completer_delims(" \t")
        rl.parse_and_bind("tab: complete")

    # ---- writing (any thread) -------------------------------------------------------------
    def say(self, text: str) -> None:
        """Show ``text`` above the input line (any thread; never waits for the user)."""
        if self.mode == "live":
            self._messages.put(text)
            return
        with self._lock:
            if self.mode == "line" and self._reading:
                buffer = self._readline.get_line_buffer() if self._readline else ""
                clear = "\n" if os.environ.get("TERM", "") in ("", "dumb") else "\r\x1b[K"
                self._write(f"{clear}{text}\n{PROMPT}{buffer}")
            else:
                self._write(text + "\n")

    def _write(self, text: str) -> None:
        try:
            self._out.write(text)
            self._out.flush()
        except (OSError, ValueError):  # the terminal went away: nothing more to show
            pass

    @contextlib.contextmanager
    def log_lines(self) -> Iterator[None]:
        """While inside, log lines that would go to standard error are shown with :meth:`say`
        (so they do not break the input line either)."""
        if self.mode == "plain":
            yield
            return
        moved: list[tuple[logging.StreamHandler[Any], Any]] = []
        for handler in logging.getLogger().handlers:
            if isinstance(handler, logging.StreamHandler) and handler.stream in (
                sys.stderr,
                sys.stdout,
            ):
                moved.append((handler, handler.setStream(_SayStream(self))))
        try:
            yield
        finally:
            for handler, stream in moved:
                handler.setStream(stream)

    # ---- reading (main thread) ------------------------------------------------------------
    def read(self) -> str | None:
        """The next line typed (stripped), or ``None`` at the end of input (Ctrl-D).

        Raises:
            KeyboardInterrupt: On Ctrl-C (the line typed so far is dropped).
        """
        if self.mode == "plain":
            line = self._stdin.readline(MAX_LINE_CHARS)
            return None if not line else line.strip()
        self._flush_messages()
        status = self._status_line()
        prompt = PROMPT if self.mode == "line" else f"{status}\n{PROMPT}"
        if self.mode == "line":
            self._write(status + "\n")
        self._reading = True
        previous = self._install_hook()
        try:
            line = input(prompt)
        except (EOFError, KeyboardInterrupt) as exc:
            self._write("\n")  # the next output starts on a line of its own
            if isinstance(exc, KeyboardInterrupt):
                raise
            return None
        finally:
            self._reading = False
            self._remove_hook()
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        return line[:MAX_LINE_CHARS].strip()

    def close(self) -> None:
        """Show what is still queued (safe to call twice)."""
        self._remove_hook()
        self._flush_messages()

    def _status_line(self) -> str:
        try:
            text = self._status()
        except Exception as exc:  # a status that cannot be computed must not end the chat
            text = f"(no status: {type(exc).__name__})"
        width = shutil.get_terminal_size((100, 24)).columns - 1
        self._shown = _fit(text, max(width, 20))
        return self._shown

    def _flush_messages(self) -> None:
        while True:
            try:
                message = self._messages.get_nowait()
            except queue.Empty:
                return
            self._write(message + "\n")

    # ---- the input hook (main thread, between keys) ---------------------------------------
    def _install_hook(self) -> Any:
        """Set the input hook and, for Ctrl-C, a SIGINT handler; returns the handler it
        replaced (``None`` when nothing was installed)."""
        if self.mode != "live" or self._hook is not None:
            return None
        slot = ctypes.c_void_p.in_dll(ctypes.pythonapi, "PyOS_InputHook")
        self._saved_hook = slot.value
        self._hook = _HOOK(self._on_hook)
        self._interrupted = False
        slot.value = ctypes.cast(self._hook, ctypes.c_void_p).value
        self._last_draw = time.monotonic()
        return signal.signal(signal.SIGINT, self._on_sigint)

    def _remove_hook(self) -> None:
        if self._hook is None:
            return
        ctypes.c_void_p.in_dll(ctypes.pythonapi, "PyOS_InputHook").value = self._saved_hook
        self._hook = None

    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        """Ctrl-C while reading. Readline calls the hook before it looks at the signal, so the
        signal is usually taken inside the hook, where an exception would be lost (a ctypes
        callback cannot raise): there the hook takes itself away and the signal is sent
        again, to reach readline's own wait; elsewhere it is the usual KeyboardInterrupt."""
        hook = Console._on_hook.__code__
        while frame is not None:
            if frame.f_code is hook:
                self._interrupted = True
                return
            frame = frame.f_back
        raise KeyboardInterrupt

    def _on_hook(self) -> int:
        if not self._interrupted:
            try:
                self._redraw()
            except Exception:  # drawing must never end the chat; fall back to plain lines
                logger.debug("the status line could not be drawn", exc_info=True)
                self.mode = "line"
        if self._interrupted:
            self._remove_hook()  # readline then waits without a timeout: the signal ends it
            threading.Timer(0.02, _interrupt_main).start()
        return 0

    def _redraw(self) -> None:
        now = time.monotonic()
        messages: list[str] = []
        while True:
            try:
                messages.append(self._messages.get_nowait())
            except queue.Empty:
                break
        if not messages and now - self._last_draw < REFRESH_S:
            return
        self._last_draw = now
        previous = self._shown
        status = self._status_line()
        if not messages and status == previous:
            return
        columns = max(shutil.get_terminal_size((100, 24)).columns, 1)
        point = ctypes.c_int.in_dll(self._lib, "rl_point").value
        rows = 1 + (len(PROMPT) + max(point, 0)) // columns  # status line to the cursor's row
        text = "".join(m + "\n" for m in messages)
        self._write(f"\r\x1b[{rows}A\x1b[J{text}")
        self._lib.rl_set_prompt(f"{status}\n{PROMPT}".encode(errors="replace"))
        self._lib.rl_forced_update_display()
        self._out.flush()


def _interrupt_main() -> None:
    with contextlib.suppress(OSError, ValueError, AttributeError):
        ident = threading.main_thread().ident
        if ident is not None:
            signal.pthread_kill(ident, signal.SIGINT)


class _SayStream:
    """A text stream whose lines go to :meth:`Console.say` (for log handlers)."""

    def __init__(self, console: Console) -> None:
        self._console = console
        self._partial = ""

    def write(self, text: str) -> int:
        self._partial += text
        *lines, self._partial = self._partial.split("\n")
        for line in lines:
            self._console.say(line)
        return len(text)

    def flush(self) -> None:
        return
