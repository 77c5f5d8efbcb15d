"""``heyrobot chat``: the simulation runs in real time while you type requests.

The terminal (:mod:`heyrobot.cli._console`) gives the input line readline's editing and
history and keeps a status line above it current; answers are printed above both. The
control loop runs on its own thread (episode after episode), the requests go to the
navigator's worker, and the built-in commands never reach the model: ``stop`` brakes at
once, ``cancel`` drops the requests still waiting for their answer.
"""

from __future__ import annotations

import argparse
import contextlib
import threading
import time
from concurrent.futures import Future
from typing import TYPE_CHECKING, Any

from heyrobot.cli import _demo
from heyrobot.cli._args import MAX_SPEC_BYTES, NamedSpec, named_spec_file
from heyrobot.cli._console import Console
from heyrobot.cli._llm import shown_spec, waiting_notice
from heyrobot.cli._outcome import (
    changed_nothing,
    failure_reason,
    reports_query_failures,
    result_line,
)
from heyrobot.cli._viz import add_recorder_options, finish_recording, recorder_from

if TYPE_CHECKING:
    from heyrobot.assistants import Reconfiguration
    from heyrobot.navigator import Navigator, QueryRecord

CHAT_COMMANDS = ("help", "status", "cost", "history", "stop", "go", "cancel", "reset", "quit")
"""Words ``heyrobot chat`` answers itself, without the model (``exit`` and ``q`` also leave)."""
_LEAVE = ("quit", "exit", "q")
WAIT_NOTICE_S = 1.0
"""A request out for longer than this shows ``waiting for the model (N s)`` [s]."""
INTERRUPT_WINDOW_S = 3.0
"""A second Ctrl-C within this time of the first leaves the chat [s]."""

_HELP = """commands (never sent to the model):
  help      this list
  status    time, speed, nearest person, behaviour version
  cost      the source of the cost in effect
  history   every request so far (episode, time, what became of it)
  stop      brake now and hold position, no model asked ('go' drives on)
  go        drive on after 'stop'
  cancel    drop the requests still waiting for the model's answer
  reset     restart the scenario (the behaviour is kept)
  quit      leave (also Ctrl-D)
anything else is a request to the robot, e.g. 'drive carefully'.
keys: arrows and Ctrl-R recall earlier lines, Tab completes a command, Ctrl-C drops the line."""


def register(commands: Any) -> None:
    """Add the ``chat`` subcommand."""
    chat: argparse.ArgumentParser = commands.add_parser(
        "chat",
        help="drive a simulated robot in real time while you type requests",
        description=(
            "The simulation runs in real time; type a request and press enter. Each answer is "
            "printed when it comes, above the line you type in; a status line above it stays "
            "current. Built-in commands (never sent to the model): "
            + ", ".join(CHAT_COMMANDS)
            + "."
        ),
    )
    _demo.add_common_options(chat)
    chat.add_argument(
        "--spec",
        type=named_spec_file,
        metavar="FILE",
        help=(
            "start with this cost, set by hand: a CostSpec JSON file as `heyrobot cost "
            f"--spec` reads (at most {MAX_SPEC_BYTES >> 20} MiB); requests then change it"
        ),
    )
    add_recorder_options(chat)
    chat.set_defaults(run=run_chat, parser=chat)


class Chat:
    """The chat's state: the navigator, the episode count and each request's episode.

    Args:
        nav: The navigator (on the wall clock; its control loop runs on another thread).
    """

    def __init__(self, nav: Navigator) -> None:
        self.nav = nav
        self.episode = 1
        self._lock = threading.Lock()
        self._asked: dict[int, tuple[int, float]] = {}
        """History index -> (episode, wall time) of the requests this chat made."""
        self.console: Console | None = None

    # ---- the status line ----------------------------------------------------------------
    def status(self) -> str:
        """The status line: robot, behaviour, a request out for long, the hold."""
        nav = self.nav
        parts = []  # what needs the user first: a line too long for the terminal is cut
        if nav.held:
            parts.append("STOPPED ('go' drives on)")
        waited = self.waiting()
        if waited is not None:
            text, seconds = waited
            parts.append(f"waiting for the model ({seconds:.0f} s): {text!r}")
        parts.append(f"episode {self.episode}  {_demo._status(nav)}")
        return "  |  ".join(parts)

    def waiting(self) -> tuple[str, float] | None:
        """The oldest request still out for more than :data:`WAIT_NOTICE_S`, and for how long
        [s] (``None``: none)."""
        now = time.monotonic()
        history = self.nav.history
        with self._lock:
            asked = dict(self._asked)
        for index, record in enumerate(history):
            if record.status != "pending" or index not in asked:
                continue
            seconds = now - asked[index][1]
            return (record.text, seconds) if seconds >= WAIT_NOTICE_S else None
        return None

    def waited_s(self) -> float | None:
        """For :func:`~heyrobot.cli._llm.waiting_notice` (a pipe has no status line)."""
        waited = self.waiting()
        return None if waited is None else waited[1]

    # ---- requests -----------------------------------------------------------------------
    def ask(self, text: str) -> None:
        """Send a request to the model; its answer is reported when it comes."""
        self._track(self.nav.ask(text), text)

    def set_spec(self, spec: NamedSpec) -> None:
        """Drive with a cost set by hand (``--spec``)."""
        self._track(self.nav.set_behavior(spec.spec, label=spec.path), f"--spec {spec.path}")

    def _track(self, future: Future[Reconfiguration], text: str) -> None:
        index = len(self.nav.history) - 1
        with self._lock:
            self._asked[index] = (self.episode, time.monotonic())
        future.add_done_callback(lambda done: self._report(done, text))

    def _report(self, future: Future[Reconfiguration], text: str) -> None:
        """Done-callback (the navigator's callback thread): one line per request."""
        if future.cancelled():
            return  # cancelled by 'cancel' (which says so) or when the chat closes
        try:
            result = future.result()
        except Exception as exc:  # the failure is the message to show
            self.say(f"  {text!r} failed; the behaviour is unchanged: {_reason(text, exc)}")
            return
        self.say(f"  {result_line(text, result)}")

    def say(self, text: str) -> None:
        """Show a line above the input line (any thread)."""
        if self.console is not None:
            self.console.say(text)

    # ---- built-in commands --------------------------------------------------------------
    def command(self, word: str) -> str:
        """The answer to a built-in command (see :data:`CHAT_COMMANDS`)."""
        nav = self.nav
        if word == "help":
            return _HELP
        if word == "status":
            return self.status()
        if word == "cost":
            return f"behaviour v{nav.version}:\n{nav.behavior.to_source()}"
        if word == "history":
            return self.history()
        if word == "stop":
            nav.hold(True)
            return "stopping: braking now and holding position ('go' drives on)"
        if word == "go":
            if not nav.held:
                return "not stopped: the robot is driving"
            nav.hold(False)
            return "driving on"
        if word == "cancel":
            cancelled = nav.cancel()
            if not cancelled:
                return "nothing to cancel: no request is waiting for the model"
            return "\n".join(f"cancelled {record.text!r}" for record in cancelled)
        nav.stop()  # reset: the control loop starts the next episode
        return "restarting the scenario"

    def history(self) -> str:
        """Every request so far, numbered, with its episode, time and outcome."""
        records = self.nav.history
        if not records:
            return "  no requests yet"
        with self._lock:
            asked = dict(self._asked)
        lines = ["   #  episode   asked at  outcome          request"]
        for index, record in enumerate(records):
            episode = asked.get(index, (self.episode, 0.0))[0]
            outcome, detail = _outcome(record)
            lines.append(
                f"  {index + 1:>2}  {episode:>7}  {record.issued_at:7.1f} s  {outcome:<15}  "
                f"{record.text!r}{detail}"
            )
        return "\n".join(lines)

    def episode_over(self) -> None:
        """The control loop finished an episode and starts the next."""
        success = self.nav.episode().success
        self.say(
            f"  episode {self.episode} over (success: {success}); episode {self.episode + 1} starts"
        )
        self.episode += 1


def _reason(text: str, exc: BaseException) -> str:
    return failure_reason(text, " ".join(str(exc).split()))


def _outcome(record: QueryRecord) -> tuple[str, str]:
    """A record's outcome (short) and the detail after the request's text."""
    result = record.reconfiguration
    if record.status == "applied":
        if result is not None and changed_nothing(result):
            return "changed nothing", ""
        route = f" -> {result.route}" if result is not None else ""
        return f"applied (v{record.version})", route
    if record.status == "failed":
        return "failed", f": {failure_reason(record.text, record.error)}"
    if record.status == "pending":
        return "waiting", ""
    return record.status, ""


def run_chat(args: argparse.Namespace) -> int:
    """Run the simulation in real time and read requests from standard input."""
    recorder = recorder_from(args)
    nav = _demo._make_navigator(args, clock="wall", recorder=recorder)
    chat = Chat(nav)
    console = Console(chat.status, commands=(*CHAT_COMMANDS, "exit"))
    chat.console = console
    if recorder is not None and recorder.viewer_url:
        print(f"live view: {recorder.viewer_url}")
    errors: list[BaseException] = []
    stop = threading.Event()

    def loop() -> None:
        try:
            while not stop.is_set():
                nav.run(max_time=3600.0)
                if stop.is_set():
                    break
                chat.episode_over()
                nav.reset()
        except BaseException as exc:  # report it in the main thread
            errors.append(exc)
            stop.set()

    thread = threading.Thread(target=loop, name="heyrobot-control", daemon=True)
    with nav, reports_query_failures(), console.log_lines():
        spec: NamedSpec | None = getattr(args, "spec", None)
        if spec is not None:
            _demo._check_specs(args, nav, [spec])
        print(
            f"heyrobot chat: scenario {args.scenario!r}, llm {shown_spec(args.llm)!r}. "
            "Type a request; 'help' lists the built-in commands, 'quit' leaves.",
            flush=True,
        )
        if spec is not None:
            chat.set_spec(spec)
        thread.start()
        notice = (
            waiting_notice(chat.waited_s) if console.mode == "plain" else contextlib.nullcontext()
        )
        try:
            with notice:
                _read_loop(chat, console, stop)
        finally:
            stop.set()
            nav.stop()
            thread.join(timeout=5.0)
            console.close()
            finish_recording(recorder)
    if errors:
        raise errors[0]
    return 0


def _read_loop(chat: Chat, console: Console, stop: threading.Event) -> None:
    """Read lines until ``quit``, the end of input, or the control loop's end."""
    interrupted_at: float | None = None
    while not stop.is_set():
        try:
            line = console.read()
        except KeyboardInterrupt:
            now = time.monotonic()
            if console.mode == "plain" or (
                interrupted_at is not None and now - interrupted_at < INTERRUPT_WINDOW_S
            ):
                raise
            interrupted_at = now
            console.say("(line dropped; Ctrl-C again, Ctrl-D or 'quit' leaves)")
            continue
        if line is None:
            return
        if not line:
            continue
        word = line.lower()
        if word in _LEAVE:
            return
        if word in CHAT_COMMANDS:
            console.say(chat.command(word))
            continue
        chat.ask(line)
