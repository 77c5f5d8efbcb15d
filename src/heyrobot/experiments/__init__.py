"""The paper's experiments as functions: assistants battery, navigation table, task figure.

Episodes are described by small frozen jobs and run through any
:class:`concurrent.futures.Executor` (serial, a local process pool, or a Dask cluster with
the ``cluster`` extra); results are plain data, equal whatever executor ran them, and carry
their seeds so any row can be rerun alone.
"""

from heyrobot.experiments._assistants import (
    AssistantsResult,
    battery,
    run_assistants,
)
from heyrobot.experiments._fanout import (
    EpisodeJob,
    EpisodeResult,
    Progress,
    QueryProtocol,
    run_episode,
)
from heyrobot.experiments._fanout import open_executor as open_executor
from heyrobot.experiments._figures import (
    write_assistant_bars,
    write_navigation_bars,
)
from heyrobot.experiments._navigation import (
    INSTRUCTIONS,
    PAPER_NAVIGATION_TABLE,
    AnswerSharing,
    CellCheck,
    Instruction,
    NavigationResult,
    NavigationSetup,
    Relation,
    run_navigation,
)
from heyrobot.experiments._navigation import navigation_jobs as navigation_jobs
from heyrobot.experiments._preset import PAPER_HUMAN_INFLATION as PAPER_HUMAN_INFLATION
from heyrobot.experiments._preset import PAPER_HUMAN_RADIUS as PAPER_HUMAN_RADIUS
from heyrobot.experiments._preset import paper_mpc_config, paper_planner
from heyrobot.experiments._setup import ExperimentSetup
from heyrobot.experiments._shipping import SETUPS, heyrobot_mpc_config, heyrobot_planner
from heyrobot.experiments._tasks import (
    TASK_VARIANTS,
    TASKS,
    Task,
    TaskRun,
    TasksResult,
    TasksSetup,
    run_tasks,
)
from heyrobot.experiments._tasks import task_jobs as task_jobs

__all__ = [
    "INSTRUCTIONS",
    "PAPER_HUMAN_INFLATION",
    "PAPER_HUMAN_RADIUS",
    "PAPER_NAVIGATION_TABLE",
    "SETUPS",
    "TASKS",
    "TASK_VARIANTS",
    "AnswerSharing",
    "AssistantsResult",
    "CellCheck",
    "EpisodeJob",
    "EpisodeResult",
    "ExperimentSetup",
    "Instruction",
    "NavigationResult",
    "NavigationSetup",
    "Progress",
    "QueryProtocol",
    "Relation",
    "Task",
    "TaskRun",
    "TasksResult",
    "TasksSetup",
    "battery",
    "heyrobot_mpc_config",
    "heyrobot_planner",
    "navigation_jobs",
    "open_executor",
    "paper_mpc_config",
    "paper_planner",
    "run_assistants",
    "run_episode",
    "run_navigation",
    "run_tasks",
    "task_jobs",
    "write_assistant_bars",
    "write_navigation_bars",
]
