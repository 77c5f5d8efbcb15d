"""``heyrobot chat`` in a real terminal (tmux), typed at as a user would.

Readline's line editing and history (the up arrow recalls the last line, it does not print
``^[[A``), a status line above the prompt that stays current, answers printed above the line
being typed without breaking it, the built-in ``stop``/``go``, ``cancel``, ``history`` with
episode numbers, a request that changes nothing reported as such, "waiting for the model"
while a request is out, and a failed request printed once. The model is the offline stub, or
a loopback server that hangs or fails on purpose.
"""

from __future__ import annotations

import re
import time

import pytest

STATUS = re.compile(r"episode (\d+)\s+t=\s*([\d.]+) s\s+v=([\d.-]+) m/s")


def _status_line(lines: list[str]) -> str:
    return lines[-2] if len(lines) >= 2 else ""


def _status(terminal) -> tuple[int, float, float]:
    match = STATUS.search(terminal.status())
    assert match, f"no status line above the prompt: {terminal.screen()[-3:]}"
    return int(match.group(1)), float(match.group(2)), float(match.group(3))


@pytest.mark.slow
def test_chat_is_a_shell_with_a_live_status_line(chat_terminal) -> None:
    term = chat_terminal("--seed", "2")
    term.wait_for("heyrobot chat:")
    term.wait_for(
        lambda lines: bool(lines) and lines[-1].startswith(">") and "episode 1" in lines[-2]
    )
    _, first, _ = _status(term)
    time.sleep(1.5)
    _, later, _ = _status(term)
    assert later > first, "the status line above the prompt is not redrawn"

    term.type("Drive carefully.")
    term.wait_for("'Drive carefully.' -> update")
    # History: the up arrow recalls the line (readline), it does not print an escape code.
    term.keys("Up")
    term.wait_for(lambda lines: lines[-1] == "> Drive carefully.")
    assert "^[[A" not in "\n".join(term.screen())
    term.keys("C-u")  # readline: clear the line

    # A half-typed line survives the status redraws and an answer printed above it.
    term.type("make me a sandwich")
    term.type("half a li", enter=False)
    term.wait_for("'make me a sandwich' changed nothing")
    time.sleep(1.2)
    assert term.prompt() == "> half a li", term.screen()[-4:]
    assert "episode 1" in term.status()
    term.keys("C-u")

    # stop: brakes at once, no model asked; go drives on.
    term.type("stop")
    term.wait_for("stopping: braking now")
    term.wait_for(
        lambda lines: (
            _status_line(lines).startswith("STOPPED ('go' drives on)")
            and " v=0.00 " in _status_line(lines)
        ),
        20,
    )
    term.type("go")
    term.wait_for("driving on")
    term.wait_for(
        lambda lines: (
            "STOPPED" not in _status_line(lines) and " v=0.00 " not in _status_line(lines)
        ),
        20,
    )

    term.type("history")
    lines = term.wait_for("changed nothing  'make me a sandwich'")
    assert any(
        re.search(r"^\s+1\s+1\s+[\d.]+ s\s+applied \(v1\)\s+'Drive carefully.'", line)
        for line in lines
    )
    term.type("cancel")
    term.wait_for("nothing to cancel")
    term.type("quit")
    term.wait_for("EXIT=0")


@pytest.mark.slow
def test_a_request_out_shows_the_wait_and_can_be_cancelled(chat_terminal, model_server) -> None:
    server = model_server("hang")
    term = chat_terminal(
        "--llm", server.spec, "--llm-timeout", "60", env={"OPENAI_API_KEY": "sk-loopback-test"}
    )
    term.wait_for("heyrobot chat:")
    term.type("Drive carefully.")
    term.wait_for(lambda lines: _status_line(lines).startswith("waiting for the model ("), 30)
    assert server.requests, "the request never reached the model"
    term.type("cancel")
    term.wait_for("cancelled 'Drive carefully.'")
    term.wait_for(lambda lines: "waiting for the model" not in _status_line(lines), 10)
    term.type("history")
    term.wait_for(lambda lines: any(re.search(r"cancelled\s+'Drive carefully.'", x) for x in lines))
    term.type("quit")
    term.wait_for("EXIT=0", 30)


@pytest.mark.slow
def test_a_failed_request_is_printed_once(chat_terminal, model_server) -> None:
    server = model_server("fail")
    term = chat_terminal(
        "--llm", server.spec, "--llm-timeout", "20", env={"OPENAI_API_KEY": "sk-loopback-test"}
    )
    term.wait_for("heyrobot chat:")
    term.type("Drive carefully.")
    term.wait_for("'Drive carefully.' failed", 60)
    time.sleep(1.0)  # anything printed late would show now
    text = "\n".join(term.screen())
    assert text.count("the model is down") == 1, text  # no log line, no retry notes
    assert text.count("'Drive carefully.' failed") == 1
    assert "could not be applied" not in text  # the navigator's sentence is not repeated
    term.type("quit")
    term.wait_for("EXIT=0", 30)
