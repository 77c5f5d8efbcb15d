"""The paper's experiments as functions: assistants battery, navigation table, task figure.

Episodes are described by small frozen jobs and run through any
:class:`concurrent.futures.Executor` (serial, a local process pool, or a Dask cluster with
the ``cluster`` extra); results are plain data, equal whatever executor ran them, and carry
their seeds so any row can be rerun alone.
"""

from heyrobot.experiments._assistants import PAPER_ASSISTANT_TIMES as PAPER_ASSISTANT_TIMES
from heyrobot.experiments._assistants import PAPER_CAMERA_RATINGS as PAPER_CAMERA_RATINGS
from heyrobot.experiments._assistants import PAPER_SUCCESS_RATES as PAPER_SUCCESS_RATES
from heyrobot.experiments._assistants import AssistantKind as AssistantKind
from heyrobot.experiments._assistants import (
    AssistantsResult,
    battery,
    run_assistants,
)
from heyrobot.experiments._assistants import Case as Case
from heyrobot.experiments._assistants import CaseResult as CaseResult
from heyrobot.experiments._assistants import CostStructure as CostStructure
from heyrobot.experiments._assistants import Trial as Trial
from heyrobot.experiments._assistants import camera_images as camera_images
from heyrobot.experiments._assistants import cost_structure as cost_structure
from heyrobot.experiments._fanout import PROTOCOLS as PROTOCOLS
from heyrobot.experiments._fanout import (
    EpisodeJob,
    EpisodeResult,
    Progress,
    QueryProtocol,
    run_episode,
)
from heyrobot.experiments._fanout import PaperAnswer as PaperAnswer
from heyrobot.experiments._fanout import SerialExecutor as SerialExecutor
from heyrobot.experiments._fanout import dask_client as dask_client
from heyrobot.experiments._fanout import fan_out as fan_out
from heyrobot.experiments._fanout import open_executor as open_executor
from heyrobot.experiments._fanout import paper_answer as paper_answer
from heyrobot.experiments._figures import BAR_COLUMNS as BAR_COLUMNS
from heyrobot.experiments._figures import (
    write_assistant_bars,
    write_navigation_bars,
)
from heyrobot.experiments._navigation import ANSWER_SHARING as ANSWER_SHARING
from heyrobot.experiments._navigation import BASE_QUERY as BASE_QUERY
from heyrobot.experiments._navigation import (
    INSTRUCTIONS,
    PAPER_NAVIGATION_TABLE,
    Instruction,
    NavigationResult,
    NavigationSetup,
    Relation,
    run_navigation,
)
from heyrobot.experiments._navigation import TOLERANCE_COLUMNS as TOLERANCE_COLUMNS
from heyrobot.experiments._navigation import AnswerSharing as AnswerSharing
from heyrobot.experiments._navigation import CellCheck as CellCheck
from heyrobot.experiments._navigation import navigation_jobs as navigation_jobs
from heyrobot.experiments._preset import PAPER_HUMAN_INFLATION as PAPER_HUMAN_INFLATION
from heyrobot.experiments._preset import PAPER_HUMAN_RADIUS as PAPER_HUMAN_RADIUS
from heyrobot.experiments._preset import paper_mpc_config
from heyrobot.experiments._setup import ExperimentSetup
from heyrobot.experiments._stats import population_aggregate as population_aggregate
from heyrobot.experiments._tasks import (
    TASK_VARIANTS,
    TASKS,
    Task,
    TaskRun,
    TasksResult,
    TasksSetup,
    run_tasks,
)
from heyrobot.experiments._tasks import path_deviation as path_deviation
from heyrobot.experiments._tasks import task_jobs as task_jobs

__all__ = [
    "INSTRUCTIONS",
    "PAPER_NAVIGATION_TABLE",
    "TASKS",
    "TASK_VARIANTS",
    "AssistantsResult",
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
    "paper_mpc_config",
    "run_assistants",
    "run_episode",
    "run_navigation",
    "run_tasks",
    "write_assistant_bars",
    "write_navigation_bars",
]
