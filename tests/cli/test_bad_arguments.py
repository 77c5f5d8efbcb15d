"""Bad arguments to every ``heyrobot`` subcommand: one line, a non-zero exit, no work done.

Each case runs in-process through :func:`heyrobot.cli.main`. The functions that do a
subcommand's work (build the navigator, run a benchmark or an experiment) are replaced by a
guard that fails the test if it is reached, so "rejected before any work" is checked, not
assumed. Usage errors exit with status 2 and print argparse's usage and one line; errors
while running exit with status 1 and print one line ``heyrobot: error: ...``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import heyrobot.cli._bench.assistants
import heyrobot.cli._bench.mpc
import heyrobot.cli._bench.sim
import heyrobot.cli._bench.tmpc
import heyrobot.cli._cost
import heyrobot.cli._demo
import heyrobot.experiments
from heyrobot.cli import main
from heyrobot.errors import LLMError

_ERROR_LINE = re.compile(r"^heyrobot( [a-z]+)*: error: \S")


class WorkStarted(BaseException):
    """Raised by the guard: a subcommand began its work although an argument was bad."""


def _guard(*_args: Any, **_kwargs: Any) -> Any:
    raise WorkStarted("the run started before the bad argument was reported")


@pytest.fixture(autouse=True)
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    for module, name in (
        (heyrobot.cli._demo, "_make_navigator"),
        (heyrobot.cli._demo, "_demo_kobuki"),
        (heyrobot.cli._bench.mpc, "run_benchmark"),
        (heyrobot.cli._bench.tmpc, "run_benchmark"),
        (heyrobot.cli._bench.sim, "measure"),
        (heyrobot.cli._bench.assistants, "run_benchmark"),
        (heyrobot.experiments, "run_navigation"),
        (heyrobot.experiments, "run_tasks"),
        (heyrobot.experiments, "run_assistants"),
    ):
        monkeypatch.setattr(module, name, _guard)
    monkeypatch.delenv("HEYROBOT_DEBUG", raising=False)
    for key in [k for k in os.environ if k.startswith("OPENAI_")]:
        monkeypatch.delenv(key)


@pytest.fixture
def place(tmp_path: Path) -> dict[str, str]:
    """Paths for the cases: a regular file, a folder, and spec files of every bad kind."""
    (tmp_path / "afile").write_text("x")
    (tmp_path / "adir").mkdir()
    specs = {
        "binary": bytes(range(256)) * 4,
        "invalid": b"{not json",
        "deep": b"[" * 50_000 + b"]" * 50_000,
        "list": b"[1, 2]",
        "shape": b'{"terms": 5}',
        "nan": b'{"terms": [{"name": "a", "template": "velocity", "rating": NaN}], "params": []}',
        "digits": b'{"terms": [{"name": "a", "template": "velocity", "rating": '
        + b"9" * 5000
        + b'}], "params": []}',
        "big": b'{"terms": [], "params": [], "pad": "' + b"a" * (2 << 20) + b'"}',
    }
    for name, data in specs.items():
        (tmp_path / f"{name}.json").write_bytes(data)
    return {"tmp": str(tmp_path), "file": str(tmp_path / "afile"), "dir": str(tmp_path / "adir")}


def run_cli(argv: list[str]) -> int:
    """``main(argv)``; a ``SystemExit`` (as the old ``main`` let argparse raise) is its code."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 1


def assert_one_error(err: str, status: int) -> None:
    """``err`` is one error line, after argparse's usage for a usage error (status 2)."""
    assert "Traceback" not in err, err[-2000:]
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines, "nothing on stderr"
    assert _ERROR_LINE.match(lines[-1]), lines[-1]
    head = lines[:-1]
    if status == 2 and head:
        assert head[0].startswith("usage: heyrobot"), err
        assert all(line.startswith(" ") for line in head[1:]), err
    else:
        assert not head, err


def check(argv: list[str], capsys: pytest.CaptureFixture[str], *, status: int = 2) -> str:
    code = run_cli(argv)
    out, err = capsys.readouterr()
    assert code == status, (code, err[-2000:])
    assert_one_error(err, status)
    assert out == "", out[-2000:]
    return err


def _id(argv: list[str]) -> str:
    text = " ".join(argv)
    return text if len(text) <= 70 else f"{text[:50]}...({len(text)} chars)"


DEMO = ["demo", "--max-time", "2"]
MPC = ["bench", "mpc"]
TMPC = ["bench", "tmpc"]
SIM = ["bench", "sim"]
BENCH_AS = ["bench", "assistants"]
REP_AS = ["reproduce", "assistants", "--only", "W1"]
NAV = ["reproduce", "navigation", "--only", "a"]
TASKS = ["reproduce", "tasks", "--only", "path"]

NUMBERS = [
    DEMO + ["--query", "x", "--at", "nan"],
    DEMO + ["--query", "x", "--at", "inf"],
    DEMO + ["--query", "x", "--at", "-1"],
    DEMO + ["--query", "x", "--at", "abc"],
    ["demo", "--max-time", "nan"],
    ["demo", "--max-time", "-1"],
    ["demo", "--max-time", "0"],
    ["demo", "--max-time", "1e308"],
    ["demo", "--robot", "kobuki-emulator", "--max-time", "inf"],
    DEMO + ["--seed", "-1"],
    DEMO + ["--seed", "9" * 400],
    DEMO + ["--seed", "9" * 5000],
    DEMO + ["--seed", "1.5"],
    ["chat", "--seed", "-1"],
    ["cost", "--humans", "-1"],
    ["cost", "--humans", "65"],
    MPC + ["--horizon", "0"],
    MPC + ["--horizon", "100000"],
    MPC + ["--dt", "nan"],
    MPC + ["--dt", "0"],
    MPC + ["--dt", "1e308"],
    MPC + ["--humans", "-1"],
    MPC + ["--steps", "0"],
    MPC + ["--steps", "9" * 400],
    TMPC + ["--seeds", "0"],
    TMPC + ["--guided", "-1"],
    TMPC + ["--guided", "100000"],
    TMPC + ["--max-time", "nan"],
    TMPC + ["--max-time", "-1"],
    SIM + ["--humans", "-1"],
    SIM + ["--humans", "10000000"],
    SIM + ["--steps", "0"],
    SIM + ["--seed", "-1"],
    BENCH_AS + ["--repeats", "0"],
    BENCH_AS + ["--delay", "nan"],
    BENCH_AS + ["--delay", "inf"],
    BENCH_AS + ["--delay", "-1"],
    REP_AS + ["--trials", "0"],
    REP_AS + ["--trials", "-3"],
    NAV + ["--runs", "0"],
    NAV + ["--runs", "-3"],
    NAV + ["--first-seed", "-1"],
    NAV + ["--seed", "-1"],
    NAV + ["--max-time", "nan"],
    NAV + ["--max-time", "inf"],
    NAV + ["--max-time", "-1"],
    NAV + ["--workers", "-1"],
    NAV + ["--workers", "100000"],
    TASKS + ["--runs", "0"],
    TASKS + ["--seed", "-1"],
    TASKS + ["--max-time", "nan"],
    TASKS + ["--workers", "-1"],
]


@pytest.mark.parametrize("argv", NUMBERS, ids=[_id(argv) for argv in NUMBERS])
def test_a_bad_number_is_a_usage_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    err = check(argv, capsys)
    option = next(a for a in reversed(argv) if a.startswith("--"))
    assert f"argument {option}:" in err


NAMES = [
    (DEMO + ["--scenario", "moon"], "moon"),
    (DEMO + ["--planner", "bogus"], "bogus"),
    (DEMO + ["--robot", "bogus"], "bogus"),
    (DEMO + ["--llm", "bogus"], "unknown backend"),
    (DEMO + ["--llm", "openai:"], "model name is empty"),
    (DEMO + ["--llm", "openai:x@notaurl"], "http://"),
    (DEMO + ["--llm", "openai:x@http://"], "not a URL"),
    (DEMO + ["--query", ""], "empty"),
    (DEMO + ["--query", "x" * 3000], "3000 characters"),
    (["chat", "--scenario", "moon"], "moon"),
    (["chat", "--llm", "bogus"], "unknown backend"),
    (["cost", "--task", "bogus"], "bogus"),
    (MPC + ["--solver", "bogus"], "bogus"),
    (TMPC + ["--scenario", "moon"], "moon"),
    (SIM + ["--scenario", "moon"], "moon"),
    (BENCH_AS + ["--llm", "openai:"], "model name is empty"),
    (REP_AS + ["--llm", "openai:x@notaurl"], "http://"),
    (NAV + ["--llm", "bogus"], "unknown backend"),
    (NAV + ["--scheduler", "bogus"], "tcp://"),
    (NAV + ["--scheduler", "tcp://host:99999"], "port"),
    (TASKS + ["--llm", "bogus"], "unknown backend"),
    (["fly"], "invalid choice"),
    (["cost", "--bogus"], "unrecognized"),
]


@pytest.mark.parametrize(("argv", "reason"), NAMES, ids=[_id(argv) for argv, _ in NAMES])
def test_an_unknown_name_or_spec_is_a_usage_error(
    argv: list[str], reason: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert reason in check(argv, capsys)


COMBINATIONS = [
    (DEMO + ["--query", "x", "--at", "1", "--at", "1.5"], "--at"),
    (DEMO + ["--query", "x", "--at", "50"], "never be asked"),
    (["demo", "--robot", "kobuki-emulator", "--query", "x", "--at", "30"], "never be asked"),
    (REP_AS + ["--only", "Z9"], "Z9"),
    (NAV + ["--only", "z"], "'z'"),
    (TASKS + ["--only", "bogus"], "bogus"),
]


@pytest.mark.parametrize(
    ("argv", "reason"), COMBINATIONS, ids=[_id(argv) for argv, _ in COMBINATIONS]
)
def test_options_that_do_not_fit_together_are_a_usage_error(
    argv: list[str], reason: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert reason in check(argv, capsys)


SPEC_FILES = [
    ("{tmp}/missing.json", "No such file"),
    ("{dir}", "directory"),
    ("/dev/null", "not a regular file"),
    ("{tmp}/binary.json", "UTF-8"),
    ("{tmp}/big.json", "bytes, more than"),
    ("{tmp}/invalid.json", "not valid JSON"),
    ("{tmp}/deep.json", "deep"),
    ("{tmp}/list.json", "not a CostSpec"),
    ("{tmp}/shape.json", "not a CostSpec"),
    ("{tmp}/nan.json", "NaN"),
    ("{tmp}/digits.json", "5000 digits"),
]


@pytest.mark.parametrize(("path", "reason"), SPEC_FILES, ids=[p for p, _ in SPEC_FILES])
def test_a_bad_spec_file_is_one_line(
    path: str, reason: str, place: dict[str, str], capsys: pytest.CaptureFixture[str]
) -> None:
    err = check(["cost", "--spec", path.format(**place)], capsys)
    assert reason in err and "argument --spec:" in err


OUTPUTS = [
    (DEMO + ["--json", "{tmp}/missing/x.json"], "does not exist"),
    (DEMO + ["--json", "{file}/x.json"], "not a directory"),
    (DEMO + ["--json", "/proc/heyrobot-x.json"], "cannot write"),
    (DEMO + ["--json", "{dir}"], "is a directory"),
    (DEMO + ["--plot", "{tmp}/missing/x.png"], "does not exist"),
    (DEMO + ["--plot", "{dir}"], "is a directory"),
    (DEMO + ["--plot", "{tmp}/plot.xyz"], "image format"),
    (["demo", "--robot", "kobuki-emulator", "--json", "{file}/x.json"], "not a directory"),
    (MPC + ["--json", "{tmp}/missing/x.json"], "does not exist"),
    (MPC + ["--json", "{dir}"], "is a directory"),
    (TMPC + ["--json", "{tmp}/missing/x.json"], "does not exist"),
    (SIM + ["--json", "{file}/x.json"], "not a directory"),
    (BENCH_AS + ["--json", "/proc/heyrobot-x.json"], "cannot write"),
    (REP_AS + ["--json", "{file}/x.json"], "not a directory"),
    (REP_AS + ["--json", "/proc/heyrobot-x.json"], "cannot write"),
    (REP_AS + ["--json", "{dir}"], "is a directory"),
    (NAV + ["--out", "{file}/sub"], "not a directory"),
    (NAV + ["--out", "{file}"], "not a directory"),
    (NAV + ["--out", "/proc/heyrobot-out"], "cannot write"),
    (TASKS + ["--out", "{file}"], "not a directory"),
    (TASKS + ["--out", "/proc/heyrobot-out"], "cannot write"),
    (DEMO + ["--json", "{tmp}/" + "a" * 300 + ".json"], "too long"),
    (NAV + ["--out", "{tmp}/x/" + "a" * 300 + "/y"], "long"),
    (REP_AS + ["--json", "{tmp}/" + "a/" * 3000 + "x.json"], "long"),
]


@pytest.mark.parametrize(("argv", "reason"), OUTPUTS, ids=[_id(argv) for argv, _ in OUTPUTS])
def test_a_bad_output_path_is_refused_before_any_work(
    argv: list[str], reason: str, place: dict[str, str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert reason in check([a.format(**place) for a in argv], capsys)


def test_a_file_where_the_run_writes_a_result_is_checked_first(
    place: dict[str, str], capsys: pytest.CaptureFixture[str]
) -> None:
    out = Path(place["tmp"]) / "results"
    (out / "navigation.json").mkdir(parents=True)
    err = check(NAV + ["--out", str(out)], capsys)
    assert "navigation.json is a directory" in err


def test_a_missing_json_folder_fails_in_well_under_a_second(
    place: dict[str, str], capsys: pytest.CaptureFixture[str]
) -> None:
    run_cli(["--help"])  # the imports, once
    capsys.readouterr()
    start = time.perf_counter()
    check(["reproduce", "navigation", "--out", f"{place['file']}/sub"], capsys)
    check(["demo", "--json", f"{place['tmp']}/missing/episode.json"], capsys)
    assert time.perf_counter() - start < 2.0  # the default runs take minutes


def test_checks_leave_nothing_behind(place: dict[str, str]) -> None:
    from heyrobot.cli._args import output_dir, output_file, output_parent

    tmp = Path(place["tmp"])
    before = sorted(tmp.rglob("*"))
    assert output_file(str(tmp / "new.json")) == tmp / "new.json"
    assert output_dir(str(tmp / "a" / "b")) == tmp / "a" / "b"
    assert output_parent(str(tmp / "c" / "d.json")) == tmp / "c" / "d.json"
    assert sorted(tmp.rglob("*")) == before


@pytest.mark.parametrize(
    "text", ["nan", "-nan", "inf", "-inf", "1e400", "-0.5", "0", "3601", "", " ", "1_0x", "9" * 70]
)
def test_the_shared_number_type_refuses_what_is_meaningless(text: str) -> None:
    import argparse

    from heyrobot.cli._args import float_in, int_in, robot_time

    with pytest.raises(argparse.ArgumentTypeError):
        robot_time(text)
    with pytest.raises(argparse.ArgumentTypeError):
        int_in(1, 3600)(text)
    assert float_in(0.0, 1.0)("0") == 0.0 and robot_time("3600") == 3600.0


# -- errors while running -----------------------------------------------------------------------


def _raising(exc: BaseException) -> Any:
    def run(_args: Any) -> int:
        raise exc

    return run


def test_a_heyrobot_error_while_running_is_one_line_and_status_1(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(heyrobot.cli._cost, "run", _raising(LLMError("the server\nwent away")))
    assert run_cli(["cost"]) == 1
    err = capsys.readouterr().err
    assert_one_error(err, 1)
    assert err.strip() == "heyrobot: error: the server went away"


def test_an_unexpected_exception_is_one_line_naming_its_type(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(heyrobot.cli._cost, "run", _raising(RuntimeError("boom")))
    assert run_cli(["cost"]) == 1
    err = capsys.readouterr().err
    assert_one_error(err, 1)
    assert "unexpected RuntimeError: boom" in err and "--debug" in err


@pytest.mark.parametrize("how", ["--debug", "HEYROBOT_DEBUG=1"])
def test_debug_shows_the_traceback(
    how: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(heyrobot.cli._cost, "run", _raising(RuntimeError("boom")))
    argv = ["cost"]
    if how == "--debug":
        argv.insert(0, "--debug")
    else:
        monkeypatch.setenv("HEYROBOT_DEBUG", "1")
    assert run_cli(argv) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "RuntimeError: boom" in err
    assert err.splitlines()[-1].startswith("heyrobot: error: unexpected RuntimeError: boom")


def test_ctrl_c_is_one_line_and_status_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(heyrobot.cli._cost, "run", _raising(KeyboardInterrupt()))
    assert run_cli(["cost"]) == 130
    assert capsys.readouterr().err == "heyrobot: interrupted\n"


def test_a_closed_standard_output_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(heyrobot.cli._cost, "run", _raising(BrokenPipeError(32, "Broken pipe")))
    assert run_cli(["cost"]) == 1
    assert_one_error(capsys.readouterr().err, 1)


def test_cost_with_no_human_slot_runs(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli(["cost", "--humans", "0"]) == 0
    assert "no human" in capsys.readouterr().out


def test_missing_folders_of_the_assistants_json_are_still_created_later(
    place: dict[str, str],
) -> None:
    from heyrobot.cli import build_parser

    target = Path(place["tmp"]) / "results" / "assistants.json"
    args = build_parser().parse_args(["reproduce", "assistants", "--json", str(target)])
    assert args.json == target and not target.parent.exists()


# -- a few through a real process ---------------------------------------------------------------


def _process(*argv: str, cwd: Path, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OPENAI_", "HEYROBOT_"))}
    return subprocess.run(
        [sys.executable, "-m", "heyrobot.cli", *argv],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_process_a_missing_json_folder_fails_before_the_demo_starts(tmp_path: Path) -> None:
    result = _process("demo", "--json", str(tmp_path / "missing" / "episode.json"), cwd=tmp_path)
    assert result.returncode == 2, result.stderr[-2000:]
    assert result.stdout == ""  # the demo prints its banner as soon as it starts
    assert_one_error(result.stderr, 2)


@pytest.fixture
def fifo(tmp_path: Path) -> Iterator[Path]:
    path = tmp_path / "spec.json"
    os.mkfifo(path)
    yield path


def test_process_a_spec_that_is_not_a_regular_file_is_refused_unread(
    fifo: Path, tmp_path: Path
) -> None:
    # Reading a FIFO nobody writes to blocks for ever (and /dev/zero never ends).
    try:
        result = _process("cost", "--spec", str(fifo), cwd=tmp_path, timeout=30.0)
    except subprocess.TimeoutExpired:
        pytest.fail("heyrobot cost --spec FIFO was still reading after 30 s")
    assert result.returncode == 2
    assert_one_error(result.stderr, 2)
    assert "not a regular file" in result.stderr


@pytest.mark.parametrize("kind", ["fifo", "/dev/zero"])
def test_process_replay_refuses_a_file_that_is_not_regular(
    fifo: Path, tmp_path: Path, kind: str
) -> None:
    # Loading a FIFO nobody writes to blocks for ever; /dev/zero never ends.
    source = str(fifo) if kind == "fifo" else "/dev/zero"
    gif = str(tmp_path / "out.gif")
    try:
        result = _process("replay", source, "--gif", gif, cwd=tmp_path, timeout=30.0)
    except subprocess.TimeoutExpired:
        pytest.fail(f"heyrobot replay {kind} was still reading after 30 s")
    assert result.returncode == 2
    assert_one_error(result.stderr, 2)
    assert "not a regular file" in result.stderr


def test_replay_from_the_library_refuses_a_fifo_too(fifo: Path, tmp_path: Path) -> None:
    import threading

    from heyrobot.errors import ConfigError
    from heyrobot.viz import replay

    outcome: list[BaseException | None] = []

    def load() -> None:
        try:
            replay(fifo, gif=tmp_path / "out.gif")
        except BaseException as exc:
            outcome.append(exc)
        else:
            outcome.append(None)

    worker = threading.Thread(target=load, daemon=True)
    worker.start()
    worker.join(10.0)
    if worker.is_alive():
        # Blocked opening the FIFO: give it a writer that closes at once, so it ends.
        os.close(os.open(fifo, os.O_WRONLY))
        worker.join(10.0)
        pytest.fail("heyrobot.viz.replay(FIFO) was still waiting after 10 s")
    assert isinstance(outcome[0], ConfigError), outcome
    assert "not a regular file" in str(outcome[0])


def test_process_an_output_fifo_nobody_reads_is_refused_before_the_run(
    fifo: Path, tmp_path: Path
) -> None:
    # Opening a FIFO for writing waits for a reader: the run would end in a hang.
    try:
        result = _process(
            "demo", "--max-time", "1", "--json", str(fifo), cwd=tmp_path, timeout=60.0
        )
    except subprocess.TimeoutExpired:
        pytest.fail("heyrobot demo --json FIFO was still waiting after 60 s")
    assert result.returncode == 2, result.stderr[-2000:]
    assert result.stdout == ""  # refused before the demo started
    assert "FIFO that no process reads" in result.stderr


def test_an_output_fifo_with_a_reader_is_accepted(fifo: Path) -> None:
    from heyrobot.cli._args import output_file

    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    try:
        assert output_file(str(fifo)) == fifo
    finally:
        os.close(reader)


def test_an_output_folder_holding_a_fifo_is_refused(tmp_path: Path) -> None:
    from heyrobot.cli._args import check_output_dir
    from heyrobot.errors import ConfigError

    os.mkfifo(tmp_path / "navigation.json")
    with pytest.raises(ConfigError, match="FIFO that no process reads"):
        check_output_dir(tmp_path, ["navigation.md", "navigation.json"])
