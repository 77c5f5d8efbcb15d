"""Fan-out: deterministic episodes, equal results across executors, progress display."""

from __future__ import annotations

import io
import socket
import struct
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from heyrobot.errors import ConfigError, MissingExtraError
from heyrobot.experiments import (
    EpisodeJob,
    NavigationSetup,
    Progress,
    navigation_jobs,
    open_executor,
    run_episode,
)
from heyrobot.experiments._fanout import SerialExecutor, fan_out

# A short corridor: 10 m of path, three people, a few seconds of robot time.
SHORT = (("length", 14.0), ("path_length", 10.0), ("humans", 3))


def small_sweep() -> list[EpisodeJob]:
    setup = NavigationSetup(
        runs=2,
        labels=("a", "b"),
        scenario="corridor",
        options=SHORT,
        max_time=4.0,
        mpc=None,
        protocol="incremental",
    )
    return navigation_jobs(setup)


def test_the_same_job_gives_identical_results() -> None:
    job = EpisodeJob(
        label="b", seed=3, query="Drive quickly.", options=SHORT, max_time=3.0, trajectory=True
    )
    first, second = run_episode(job), run_episode(job)
    assert first.same_as(second)
    assert first.metrics == second.metrics
    # Given before the robot sets off, the instruction is in effect from the first tick.
    assert first.route == "update" and first.applied_at == pytest.approx(0.0)
    assert first.states is not None and first.states.shape == (first.ticks, 4)
    assert first.humans is not None and first.humans.shape[:2] == (first.ticks, 3)


def test_a_modelled_latency_delays_the_instruction() -> None:
    job = EpisodeJob(
        label="b",
        seed=3,
        query="Drive quickly.",
        query_at=0.5,
        latency_s=1.5,
        options=SHORT,
        max_time=3.0,
    )
    result = run_episode(job)
    assert result.applied_at == pytest.approx(2.0)
    assert result.row()["latency_s"] == 1.5


def test_different_seeds_give_different_runs() -> None:
    a = run_episode(EpisodeJob(label="a", seed=0, options=SHORT, max_time=3.0))
    b = run_episode(EpisodeJob(label="a", seed=1, options=SHORT, max_time=3.0))
    assert a.metrics != b.metrics


def test_serial_and_process_pool_results_are_equal() -> None:
    jobs = small_sweep()
    serial = fan_out(run_episode, jobs)
    with open_executor(workers=2) as pool:
        pooled = fan_out(run_episode, jobs, executor=pool)
    assert [r.job for r in pooled] == jobs
    assert all(a.same_as(b) for a, b in zip(serial, pooled, strict=True))


@pytest.mark.slow
def test_dask_local_cluster_results_equal_the_serial_ones() -> None:
    distributed = pytest.importorskip(
        "distributed", reason='dask.distributed is not installed: pip install "heyrobot[cluster]"'
    )
    jobs = small_sweep()
    serial = fan_out(run_episode, jobs, executor=SerialExecutor())
    with distributed.LocalCluster(
        processes=True,
        n_workers=2,
        threads_per_worker=1,
        dashboard_address=None,
        host="127.0.0.1",
    ) as cluster:
        with open_executor(scheduler=cluster.scheduler_address) as executor:
            remote = fan_out(run_episode, jobs, executor=executor)
    assert all(a.same_as(b) for a, b in zip(serial, remote, strict=True))


def test_scheduler_without_dask_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(MissingExtraError, match=r"heyrobot\[cluster\]"):
        with open_executor(scheduler="tcp://127.0.0.1:9"):
            pass


def test_open_executor_rejects_both_options() -> None:
    with pytest.raises(ConfigError, match="either"):
        with open_executor(workers=2, scheduler="tcp://127.0.0.1:8786"):
            pass
    with pytest.raises(ConfigError, match="workers"):
        with open_executor(workers=-1):
            pass


def _slow_square(n: int) -> int:
    time.sleep(0.02 * (5 - n))
    return n * n


def test_fan_out_keeps_job_order_when_jobs_finish_out_of_order() -> None:
    progress = Progress(5)
    with ThreadPoolExecutor(max_workers=5) as pool:
        assert fan_out(_slow_square, list(range(5)), executor=pool, progress=progress) == [
            0,
            1,
            4,
            9,
            16,
        ]
    assert progress.done == 5


def _fail(n: int) -> int:
    raise ValueError(f"job {n} broke")


def test_a_failing_job_raises() -> None:
    with pytest.raises(ValueError, match="job 0 broke"):
        fan_out(_fail, [0, 1])
    with ThreadPoolExecutor(max_workers=2) as pool, pytest.raises(ValueError, match="broke"):
        fan_out(_fail, [0, 1], executor=pool)


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_on_a_pipe_writes_only_the_final_line() -> None:
    stream = io.StringIO()
    with Progress(3, label="runs", stream=stream) as progress:
        for _ in range(3):
            progress.update()
    assert stream.getvalue().count("\n") == 1
    assert stream.getvalue().startswith("runs: 3/3  elapsed ")
    assert "\r" not in stream.getvalue()


def test_progress_on_a_terminal_rewrites_one_line_with_an_eta() -> None:
    stream = _Terminal()
    progress = Progress(4, label="runs", stream=stream, min_interval=0.0)
    progress.update()
    assert "\rruns: 1/4" in stream.getvalue() and "ETA" in stream.getvalue()
    progress.update(3)
    progress.close()
    progress.close()
    text = stream.getvalue()
    assert text.endswith("\n") and text.count("\n") == 1 and "4/4" in text


def test_silent_progress_and_bad_total() -> None:
    progress = Progress(2)
    progress.update()
    progress.close()
    assert progress.done == 1
    with pytest.raises(ConfigError):
        Progress(-1)


def test_job_validation() -> None:
    with pytest.raises(ConfigError, match="seed"):
        EpisodeJob(label="a", seed=-1)
    with pytest.raises(ConfigError, match="max_time"):
        EpisodeJob(label="a", max_time=0.0)
    with pytest.raises(ConfigError, match="label"):
        EpisodeJob(label="")
    with pytest.raises(ConfigError, match="query"):
        EpisodeJob(label="a", query="  ")


def test_a_bad_dask_address_or_too_many_workers_is_a_config_error() -> None:
    import pytest as _pytest

    from heyrobot.errors import ConfigError
    from heyrobot.experiments._fanout import MAX_WORKERS, dask_client, open_executor

    with _pytest.raises(ConfigError):
        dask_client("bogus")
    with _pytest.raises(ConfigError, match="workers"):
        with open_executor(workers=MAX_WORKERS + 1):
            pass


def test_a_paper_protocol_job_reruns_identically() -> None:
    from heyrobot.experiments import paper_mpc_config

    job = EpisodeJob(
        label="f",
        scenario="paper_corridor",
        seed=2,
        max_time=2.0,
        query="Follow the reference path. Keep well clear of everyone.",
        protocol="paper",
        mpc=paper_mpc_config(),
        templates="paper",
    )
    first, second = run_episode(job), run_episode(job)
    assert first.same_as(second) and first.route == "new_cost" and first.applied_at == 0.0
    assert first.row()["templates"] == "paper" and first.row()["planner"] == "single"
    with pytest.raises(ConfigError, match="before the robot sets off"):
        EpisodeJob(label="f", query="x", query_at=1.0, protocol="paper")


class _FakePeer:
    """A TCP server on 127.0.0.1 that greets every connection with ``greeting`` and closes."""

    def __init__(self, greeting: bytes) -> None:
        self.greeting = greeting
        self.listener = socket.socket()
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(8)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    @property
    def address(self) -> str:
        return f"tcp://127.0.0.1:{self.listener.getsockname()[1]}"

    def _serve(self) -> None:
        while not self.stop.is_set():
            try:
                conn, _ = self.listener.accept()
            except OSError:
                return
            with conn:
                try:
                    conn.sendall(self.greeting)
                    self.stop.wait(1.0)
                except OSError:
                    pass

    def close(self) -> None:
        self.stop.set()
        try:
            self.listener.shutdown(socket.SHUT_RDWR)  # wakes the accept() in the thread
        except OSError:
            pass
        self.listener.close()
        self.thread.join(timeout=5.0)


GARBAGE_PEERS = {
    # An SSH server: its banner read as Dask's 64-bit frame length is 2.8 EiB.
    "ssh banner": b"SSH-2.0-OpenSSH_9.6\r\n",
    "http answer": b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n",
    # A sane length, then frames that are not Dask's.
    "small junk": struct.pack("Q", 64) + b"\x07" * 64,
    "nothing at all": b"",
}


@pytest.mark.parametrize("peer", sorted(GARBAGE_PEERS))
def test_a_peer_that_is_not_a_dask_scheduler_is_one_config_error(peer: str) -> None:
    pytest.importorskip("distributed", reason="dask.distributed is in the test extra")
    from heyrobot.experiments._fanout import dask_client

    fake = _FakePeer(GARBAGE_PEERS[peer])
    address = fake.address
    try:
        with pytest.raises(ConfigError) as raised:
            dask_client(address)
    finally:
        fake.close()
    message = str(raised.value)
    assert address in message
    assert "EiB" not in message and "MemoryError" not in message, message


def test_reproduce_against_a_garbage_peer_is_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    pytest.importorskip("distributed", reason="dask.distributed is in the test extra")
    from heyrobot.cli import main

    fake = _FakePeer(GARBAGE_PEERS["ssh banner"])
    try:
        argv = ["reproduce", "navigation", "--runs", "1", "--only", "a"]
        status = main([*argv, "--scheduler", fake.address, "--out", str(tmp_path / "out")])
    finally:
        fake.close()
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == 1 and len(lines) == 1, err
    assert "is not a Dask scheduler" in lines[0] and "unexpected" not in lines[0], lines[0]


@pytest.mark.parametrize("experiment", ["navigation", "tasks"])
def test_the_scheduler_option_says_the_scheduler_must_be_trusted(
    capsys: pytest.CaptureFixture[str], experiment: str
) -> None:
    from heyrobot.cli import main

    assert main(["reproduce", experiment, "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "only a scheduler you trust" in text and "unpickles" in text
