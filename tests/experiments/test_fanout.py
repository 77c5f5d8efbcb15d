"""Fan-out: deterministic episodes, equal results across executors, progress display."""

from __future__ import annotations

import io
import sys
import time
from concurrent.futures import ThreadPoolExecutor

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
