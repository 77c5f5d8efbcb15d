"""``heyrobot chat``: the simulation runs in real time while you type requests."""

from __future__ import annotations

import argparse
import functools
import threading
from typing import TYPE_CHECKING, Any

from heyrobot.cli import _demo
from heyrobot.cli._args import MAX_SPEC_BYTES, NamedSpec, named_spec_file
from heyrobot.cli._llm import shown_spec
from heyrobot.cli._viz import add_recorder_options, recorder_from

if TYPE_CHECKING:
    from heyrobot.navigator import Navigator


def register(commands: Any) -> None:
    """Add the ``chat`` subcommand."""
    chat: argparse.ArgumentParser = commands.add_parser(
        "chat",
        help="drive a simulated robot in real time while you type requests",
        description=(
            "The simulation runs in real time; type a request and press enter. Each change is "
            "printed when it lands. Built-in commands (never sent to the model): help, status, "
            "cost, history, reset, quit."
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


def run_chat(args: argparse.Namespace) -> int:
    """Run the simulation in real time and read requests from standard input."""
    recorder = recorder_from(args)
    nav = _demo._make_navigator(args, clock="wall", recorder=recorder)
    if recorder is not None and recorder.viewer_url:
        print(f"live view: {recorder.viewer_url}")
    errors: list[BaseException] = []

    def loop() -> None:
        try:
            while not stop.is_set():
                nav.run(max_time=3600.0)
                if stop.is_set():
                    break
                print(
                    f"\n[{_demo._status(nav)}] episode over (success: {nav.episode().success}); "
                    "restarting the scenario"
                )
                nav.reset()
        except BaseException as exc:  # report it in the main thread
            errors.append(exc)
            stop.set()

    stop = threading.Event()
    thread = threading.Thread(target=loop, name="heyrobot-control", daemon=True)
    with nav:
        spec: NamedSpec | None = getattr(args, "spec", None)
        if spec is not None:
            _demo._check_specs(args, nav, [spec])
        print(
            f"heyrobot chat: scenario {args.scenario!r}, llm {shown_spec(args.llm)!r}. "
            "Type a request; 'help' lists the built-in commands, 'quit' leaves."
        )
        if spec is not None:
            text = f"--spec {spec.path}"
            future = nav.set_behavior(spec.spec, label=spec.path)
            future.add_done_callback(functools.partial(_report, text=text, nav=nav))
        thread.start()
        try:
            while not stop.is_set():
                try:
                    line = input(f"[{_demo._status(nav)}] > ")
                except EOFError:
                    break
                text = line.strip()
                if not text:
                    continue
                command = text.lower()
                if command in ("quit", "exit", "q"):
                    break
                if command in CHAT_COMMANDS:
                    print(_chat_command(command, nav))
                    continue
                future = nav.ask(text)
                future.add_done_callback(functools.partial(_report, text=text, nav=nav))
        finally:
            stop.set()
            nav.stop()
            thread.join(timeout=5.0)
    if errors:
        raise errors[0]
    return 0


CHAT_COMMANDS = ("help", "status", "cost", "history", "reset")
"""Words ``heyrobot chat`` answers itself, without the model (plus ``quit``)."""

_CHAT_HELP = """commands (never sent to the model):
  help      this list
  status    time, speed, nearest person, behaviour version
  cost      the source of the cost in effect
  history   every request so far and what became of it
  reset     restart the scenario (the behaviour is kept)
  quit      leave
anything else is a request to the robot, e.g. 'drive carefully'."""


def _chat_command(command: str, nav: Navigator) -> str:
    """The answer to a built-in chat command."""
    if command == "help":
        return _CHAT_HELP
    if command == "status":
        return _demo._status(nav)
    if command == "cost":
        return f"behaviour v{nav.version}:\n{nav.behavior.to_source()}"
    if command == "history":
        lines = [
            f"  {q.issued_at:6.1f} s  {q.status:<9} {q.text!r}"
            + (f"  ({q.error})" if q.error else "")
            for q in nav.history
        ]
        return "\n".join(lines) if lines else "  no requests yet"
    nav.stop()
    return "restarting the scenario"


def _report(future: Any, *, text: str, nav: Navigator) -> None:
    try:
        rec = future.result()
    except Exception as exc:  # the failure is the message to show
        print(f"\n  {text!r} failed: {exc}", flush=True)
        return
    status = _demo._status(nav)
    print(
        f"\n  {text!r} -> {rec.route} in {rec.elapsed_s:.2f} s: {rec.summary}\n  [{status}]",
        flush=True,
    )
