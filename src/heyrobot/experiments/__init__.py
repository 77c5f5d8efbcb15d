"""The paper's experiments as functions: assistants battery, navigation table, task figure.

Episodes are described by small frozen jobs and run through any
:class:`concurrent.futures.Executor` (serial, a local process pool, or a Dask cluster with
the ``cluster`` extra); results are plain data, equal whatever executor ran them, and carry
their seeds so any row can be rerun alone.
"""

from heyrobot.experiments._assistants import (
    PAPER_ASSISTANT_TIMES,
    PAPER_CAMERA_RATINGS,
    PAPER_SUCCESS_RATES,
    AssistantKind,
    AssistantsResult,
    Case,
    CaseResult,
    CostStructure,
    Trial,
    battery,
    camera_images,
    cost_structure,
    run_assistants,
)
from heyrobot.experiments._fanout import (
    EpisodeJob,
    EpisodeResult,
    Progress,
    SerialExecutor,
    dask_client,
    fan_out,
    open_executor,
    run_episode,
)
from heyrobot.experiments._navigation import (
    BASE_QUERY,
    INSTRUCTIONS,
    PAPER_NAVIGATION_TABLE,
    Instruction,
    NavigationResult,
    NavigationSetup,
    Relation,
    navigation_jobs,
    run_navigation,
)
from heyrobot.experiments._tasks import (
    TASKS,
    Task,
    TaskRun,
    TasksResult,
    TasksSetup,
    path_deviation,
    run_tasks,
    task_jobs,
)

__all__ = [
    "AssistantKind",
    "AssistantsResult",
    "BASE_QUERY",
    "Case",
    "CaseResult",
    "CostStructure",
    "EpisodeJob",
    "EpisodeResult",
    "INSTRUCTIONS",
    "Instruction",
    "NavigationResult",
    "NavigationSetup",
    "PAPER_ASSISTANT_TIMES",
    "PAPER_CAMERA_RATINGS",
    "PAPER_NAVIGATION_TABLE",
    "PAPER_SUCCESS_RATES",
    "Progress",
    "Relation",
    "SerialExecutor",
    "TASKS",
    "Task",
    "TaskRun",
    "TasksResult",
    "TasksSetup",
    "Trial",
    "battery",
    "camera_images",
    "cost_structure",
    "dask_client",
    "fan_out",
    "navigation_jobs",
    "open_executor",
    "path_deviation",
    "run_assistants",
    "run_episode",
    "run_navigation",
    "run_tasks",
    "task_jobs",
]
