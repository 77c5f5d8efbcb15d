"""Argument types and checks shared by every ``heyrobot`` subcommand.

Each ``type=`` function here turns one command-line string into a checked value, or raises
:class:`argparse.ArgumentTypeError` with a one-line reason; argparse then prints the usage and
that line and exits with status 2, before any work starts. Output paths are checked the same
way (the folder exists, the path is not a folder, a file can be created there), so a long run is
never lost to a typo in ``--json`` or ``--out``.

Checks that involve several options (more ``--at`` than ``--query``, labels an experiment does
not know) run right after parsing, inside :func:`usage_errors`, which reports them the same
way.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import stat
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TypeVar

from heyrobot.errors import ConfigError, HeyRobotError

if TYPE_CHECKING:
    from heyrobot.costs import CostSpec
    from heyrobot.mpc import PlannerFactory

__all__ = [
    "EPISODE_SUFFIX",
    "MAX_JSON_DEPTH",
    "MAX_MESSAGE_CHARS",
    "MAX_ROBOT_TIME_S",
    "MAX_SEED",
    "MAX_SPEC_BYTES",
    "NamedSpec",
    "add_json_option",
    "check_output_dir",
    "dask_address",
    "episode_file",
    "float_in",
    "input_file",
    "int_in",
    "llm_spec",
    "max_workers",
    "named_spec_file",
    "non_negative_float",
    "non_negative_int",
    "one_line",
    "output_dir",
    "output_file",
    "output_parent",
    "plot_file",
    "positive_float",
    "positive_int",
    "read_json_file",
    "reference_task",
    "request_text",
    "robot_time",
    "scenario_name",
    "seed",
    "spec_file",
    "usage_errors",
    "workers",
]

MAX_ROBOT_TIME_S = 3600.0
"""Longest robot-time limit an episode may be given on the command line [s] (one hour)."""
MAX_SEED = 2**32 - 1
"""Largest accepted random seed."""
MAX_SPEC_BYTES = 1 << 20
"""Largest CostSpec file ``--spec`` reads (1 MiB), checked before reading."""
MAX_JSON_DEPTH = 32
"""Deepest bracket nesting accepted in a JSON file, checked before parsing."""
MAX_MESSAGE_CHARS = 1000
"""Error messages are cut to this many characters (one line)."""
_MAX_NUMBER_CHARS = 64
_MAX_TEXT_CHARS = 2000

_T = TypeVar("_T")


def one_line(message: object, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``message`` as one line: each run of whitespace becomes a space; cut to ``limit``."""
    text = " ".join(str(message).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _shown(text: str, limit: int = 60) -> str:
    """``text`` quoted for an error message, shortened if long."""
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}... ({len(text)} characters)"


def _fail(message: str) -> NoReturn:
    raise argparse.ArgumentTypeError(one_line(message))


def _path_type(parse: Callable[[str], _T]) -> Callable[[str], _T]:
    """``parse`` with any ``OSError`` (a name too long, a loop of links) as a usage error."""

    @functools.wraps(parse)
    def checked(text: str) -> _T:
        try:
            return parse(text)
        except OSError as exc:
            _fail(f"cannot use {_shown(text)}: {exc.strerror or exc}")

    return checked


# -- numbers ------------------------------------------------------------------------------------


def int_in(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: a decimal integer in ``low..high``."""

    def parse(text: str) -> int:
        if len(text) > _MAX_NUMBER_CHARS:
            _fail(f"expected an integer in {low}..{high}, got a {len(text)}-character value")
        try:
            value = int(text, 10)
        except ValueError:
            _fail(f"expected an integer in {low}..{high}, got {_shown(text)}")
        if not low <= value <= high:
            _fail(f"expected an integer in {low}..{high}, got {value}")
        return value

    parse.__name__ = "integer"
    return parse


def float_in(low: float, high: float, *, low_open: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number in ``[low, high]`` (``(low, high]`` if ``low_open``)."""
    bounds = f"{'>' if low_open else '>='} {low:g} and <= {high:g}"

    def parse(text: str) -> float:
        if len(text) > _MAX_NUMBER_CHARS:
            _fail(f"expected a number {bounds}, got a {len(text)}-character value")
        try:
            value = float(text)
        except ValueError:
            _fail(f"expected a number {bounds}, got {_shown(text)}")
        if not math.isfinite(value):
            _fail(f"expected a finite number {bounds}, got {_shown(text)}")
        if value < low or (low_open and value == low) or value > high:
            _fail(f"expected a number {bounds}, got {text.strip()}")
        return value

    parse.__name__ = "number"
    return parse


def positive_int(high: int) -> Callable[[str], int]:
    """An argparse type: an integer in ``1..high``."""
    return int_in(1, high)


def non_negative_int(high: int) -> Callable[[str], int]:
    """An argparse type: an integer in ``0..high``."""
    return int_in(0, high)


def positive_float(high: float) -> Callable[[str], float]:
    """An argparse type: a finite number in ``(0, high]``."""
    return float_in(0.0, high, low_open=True)


def non_negative_float(high: float) -> Callable[[str], float]:
    """An argparse type: a finite number in ``[0, high]``."""
    return float_in(0.0, high)


seed = non_negative_int(MAX_SEED)
"""An argparse type: a random seed, ``0..2**32 - 1``."""
robot_time = positive_float(MAX_ROBOT_TIME_S)
"""An argparse type: an episode's robot-time limit, ``(0, 3600]`` seconds."""


def max_workers() -> int:
    """The most local worker processes ``--workers`` accepts: four per CPU core (at least 4)."""
    return max(4, 4 * (os.cpu_count() or 1))


def workers(text: str) -> int:
    """An argparse type: a number of local worker processes, ``0..max_workers()``."""
    return int_in(0, max_workers())(text)


# -- names and specs ----------------------------------------------------------------------------


def llm_spec(text: str) -> str:
    """An argparse type: a language-model spec that :func:`heyrobot.llm_spec.from_spec` accepts.

    The client is built (no request is sent) and closed again, so a typo in the model or the
    base URL is reported before the run.
    """
    if len(text) > _MAX_TEXT_CHARS:
        _fail(f"the LLM spec has {len(text)} characters; expected e.g. 'openai:gpt-4o-mini'")
    from heyrobot.llm_spec import from_spec

    try:
        client = from_spec(text)
    except HeyRobotError as exc:
        _fail(str(exc))
    close = getattr(client, "close", None)
    if callable(close):
        close()
    return text


def scenario_name(text: str) -> str:
    """An argparse type: the name of a registered scenario."""
    from heyrobot import scenarios

    known = scenarios.names()
    if text not in known:
        _fail(f"unknown scenario {_shown(text)}; choose one of: {', '.join(known)}")
    return text


def reference_task(text: str) -> str:
    """An argparse type: the name of a reference cost (``heyrobot cost --task``)."""
    from heyrobot.costs import reference_spec

    if len(text) > _MAX_NUMBER_CHARS:
        _fail(f"unknown reference cost {_shown(text)}")
    try:
        reference_spec(text)
    except HeyRobotError as exc:
        _fail(str(exc))
    return text


def request_text(text: str) -> str:
    """An argparse type: a non-empty request of at most ``MAX_QUERY_CHARS`` characters."""
    from heyrobot.assistants import MAX_QUERY_CHARS

    if not text.strip():
        _fail("a request must not be empty")
    if len(text) > MAX_QUERY_CHARS:
        _fail(f"the request has {len(text)} characters, more than {MAX_QUERY_CHARS}")
    return text


_DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")


def dask_address(text: str) -> str:
    """An argparse type: a Dask scheduler address, ``tcp://HOST:PORT`` (or ``HOST:PORT``)."""
    example = "expected a scheduler address such as tcp://10.0.0.5:8786"
    if len(text) > 300 or any(ch.isspace() for ch in text):
        _fail(f"{example}, got {_shown(text)}")
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    host, colon, port = rest.rpartition(":")
    if scheme not in _DASK_SCHEMES or not colon or not host or not port.isdigit():
        _fail(f"{example}, got {_shown(text)}")
    if not 1 <= int(port) <= 65535:
        _fail(f"the port of {_shown(text)} is not in 1..65535")
    return text


# -- files --------------------------------------------------------------------------------------


def _probe_directory(folder: Path, shown: str) -> None:
    """Fail unless a file can be created (and removed) in the existing ``folder``."""
    try:
        handle, name = tempfile.mkstemp(prefix=".heyrobot-probe-", dir=folder)
    except OSError as exc:
        _fail(f"cannot write into {folder} (for {shown}): {exc.strerror or exc}")
    os.close(handle)
    try:
        os.unlink(name)
    except OSError:
        pass


def _exists(path: Path) -> bool:
    """Whether ``path`` exists (a dangling link counts); an unusable name raises ``OSError``."""
    try:
        os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return False
    return True


def _limits(folder: Path) -> tuple[int, int]:
    """The longest file name and path the file system of ``folder`` allows, in bytes."""
    limits = []
    for name, default in (("PC_NAME_MAX", 255), ("PC_PATH_MAX", 4096)):
        try:
            value = os.pathconf(folder, name)
        except (OSError, ValueError):
            value = -1
        limits.append(value if value > 0 else default)
    return limits[0], limits[1]


def _nearest_existing(path: Path) -> Path:
    """The deepest ancestor of ``path`` (or ``path`` itself) that exists.

    Raises:
        OSError: If ``path`` cannot name a file at all (a part longer than the system allows).
    """
    current = path
    while not _exists(current) and current != current.parent:
        current = current.parent
    return current


def _writable_target(path: Path) -> str | None:
    """Why writing to the existing ``path`` would fail or block, or ``None``.

    A FIFO that no process reads would block the run at its very end (opening it for writing
    waits for a reader), and a socket cannot be opened at all. Devices such as ``/dev/null``
    and a FIFO with a reader (``/dev/stdout`` into a pipe) are fine.
    """
    try:
        info = path.stat()
    except OSError:  # missing, or a folder in the way: the checks after this one say so
        return None
    if stat.S_ISSOCK(info.st_mode):
        return "is a socket, not a file"
    if stat.S_ISFIFO(info.st_mode):
        try:
            os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:  # ENXIO: nobody reads it
            return "is a FIFO that no process reads (writing to it would wait forever)"
    return None


@_path_type
def output_file(text: str) -> Path:
    """An argparse type: a file to write at the end of a run, checked now.

    The folder must exist, the path must not be a folder, a socket or a FIFO that nobody
    reads, and a file must be creatable in the folder (tried with a temporary file, which is
    removed again). An existing file is kept until the run writes it.
    """
    if not text.strip():
        _fail("the output path is empty")
    path = Path(text)
    shown = _shown(text)
    if path.is_dir():
        _fail(f"{shown} is a directory; give a file name")
    problem = _writable_target(path)
    if problem is not None:
        _fail(f"{shown} {problem}")
    folder = path.parent
    if not folder.exists():
        _fail(f"the directory {folder} of {shown} does not exist")
    if not folder.is_dir():
        _fail(f"{folder} (the folder of {shown}) is not a directory")
    if path.exists() and not os.access(path, os.W_OK):
        _fail(f"{shown} exists and is not writable")
    _probe_directory(folder, shown)
    return path


EPISODE_SUFFIX = ".npz"
"""What the name of an episode file (``Episode.save``) ends in."""


@_path_type
def episode_file(text: str) -> Path:
    """An argparse type: an episode file to write (:func:`output_file`, ending in ``.npz``).

    A name with another suffix is refused, with the name it could have: ``Episode.save``
    writes an ``.npz`` archive whatever the name says.
    """
    path = output_file(text)
    if path.suffix.lower() != EPISODE_SUFFIX:
        stem = path.with_suffix("") if path.suffix else path
        _fail(
            f"{_shown(text)}: an episode file is an .npz archive and its name ends in .npz, "
            f"e.g. {str(stem) + '.episode.npz'!r}"
        )
    return path


def add_json_option(parser: argparse.ArgumentParser) -> None:
    """Add a benchmark's ``--json PATH`` (the figures as JSON, the path checked before the
    run)."""
    parser.add_argument(
        "--json",
        type=output_file,
        default=None,
        metavar="PATH",
        help="write JSON here (checked before the run)",
    )


def _check_creatable(path: Path, shown: str) -> None:
    """Fail unless the folder ``path`` exists or can be created, and can be written into."""
    full = path.absolute()
    existing = _nearest_existing(full)
    if not existing.is_dir():
        what = shown if existing == full else f"{existing} (in {shown})"
        _fail(f"{what} exists and is not a directory")
    name_max, path_max = _limits(existing)
    missing = full.parts[len(existing.parts) :]
    too_long = [part for part in missing if len(os.fsencode(part)) > name_max]
    if too_long:
        _fail(
            f"{_shown(too_long[0])} in {shown} is longer than the {name_max} bytes a name may have"
        )
    if len(os.fsencode(str(full))) >= path_max:
        _fail(f"{shown} is longer than the {path_max} bytes a path may have")
    _probe_directory(existing, shown)


@_path_type
def output_dir(text: str) -> Path:
    """An argparse type: a folder results are written into, created at the end if needed.

    The path must not be an existing file; the deepest existing part of it must be a folder
    in which a file can be created.
    """
    if not text.strip():
        _fail("the output directory is empty")
    path = Path(text)
    _check_creatable(path, _shown(text))
    return path


@_path_type
def output_parent(text: str) -> Path:
    """An argparse type: a file whose missing folders are created at the end of the run.

    The path must not be a folder; its folder is checked like :func:`output_dir`.
    """
    if not text.strip():
        _fail("the output path is empty")
    path = Path(text)
    shown = _shown(text)
    if path.is_dir():
        _fail(f"{shown} is a directory; give a file name")
    problem = _writable_target(path)
    if problem is not None:
        _fail(f"{shown} {problem}")
    _check_creatable(path.parent, shown)
    return path


def check_output_dir(folder: Path, names: Sequence[str]) -> None:
    """Check the files a run will write into ``folder`` (for :func:`usage_errors`).

    Raises:
        ConfigError: If one of them exists as a directory or is not writable.
    """
    from heyrobot.errors import ConfigError

    for name in names:
        path = folder / name
        try:
            if path.is_dir():
                raise ConfigError(f"{path} is a directory; the run writes a file there")
            problem = _writable_target(path)
            if problem is not None:
                raise ConfigError(f"{path} {problem}; the run writes a file there")
            if path.exists() and not os.access(path, os.W_OK):
                raise ConfigError(f"{path} exists and is not writable")
        except OSError as exc:
            raise ConfigError(f"cannot use {path}: {exc.strerror or exc}") from None


@_path_type
def plot_file(text: str) -> Path:
    """An argparse type: an image file for a plot (needs the ``plot`` extra), checked now.

    Besides the checks of :func:`output_file`, matplotlib must be installed and the file name
    must end in a format it writes (``.png``, ``.pdf``, ``.svg``, ...).
    """
    path = output_file(text)
    from heyrobot.plotting import require_matplotlib

    try:
        require_matplotlib()
    except HeyRobotError as exc:
        _fail(str(exc))
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in formats:
        _fail(f"{_shown(text)} does not end in an image format; use one of .{', .'.join(formats)}")
    return path


def _json_depth(text: str) -> int:
    """The deepest bracket nesting of a JSON text, strings skipped (one linear pass)."""
    depth = deepest = 0
    in_string = escaped = False
    for char in text:
        if in_string:
            if escaped:
                escaped = False
            elif char == "\\":
                escaped = True
            elif char == '"':
                in_string = False
        elif char == '"':
            in_string = True
        elif char in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in "]}":
            depth -= 1
    return deepest


def _no_constant(name: str) -> NoReturn:
    raise ValueError(f"{name} is not a number JSON allows")


def _bounded_int(digits: str) -> int:
    if len(digits) > 30:
        raise ValueError(f"an integer of {len(digits)} digits")
    return int(digits)


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"the number {text[:30]} is out of range")
    return value


def _regular_file(text: str, what: str) -> os.stat_result:
    """The status of the regular file ``text``; fails for anything else.

    A FIFO would block the read until a writer comes (and then end when it likes), a device
    such as ``/dev/zero`` never ends: only regular files are read.
    """
    shown = _shown(text)
    try:
        info = os.stat(text)
    except OSError as exc:
        _fail(f"cannot read {shown}: {exc.strerror or exc}")
    if stat.S_ISDIR(info.st_mode):
        _fail(f"{shown} is a directory, not {what}")
    if not stat.S_ISREG(info.st_mode):
        _fail(f"{shown} is not a regular file (a FIFO, a device or a socket cannot be read)")
    return info


@_path_type
def input_file(text: str) -> Path:
    """An argparse type: an existing, readable regular file (not a FIFO, device or folder)."""
    _regular_file(text, "a file")
    if not os.access(text, os.R_OK):
        _fail(f"{_shown(text)} is not readable")
    return Path(text)


def read_json_file(text: str, *, max_bytes: int = MAX_SPEC_BYTES) -> Any:
    """Read a small JSON file given on the command line, bounded before parsing.

    The file must be a regular file of at most ``max_bytes`` bytes, UTF-8, nested at most
    :data:`MAX_JSON_DEPTH` brackets deep, with finite numbers and integers of at most 30 digits.

    Raises:
        argparse.ArgumentTypeError: With the reason, for any of these or a JSON syntax error.
    """
    shown = _shown(text)
    info = _regular_file(text, "a JSON file")
    if info.st_size > max_bytes:
        _fail(f"{shown} has {info.st_size} bytes, more than the {max_bytes} accepted")
    try:
        with open(text, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        _fail(f"cannot read {shown}: {exc.strerror or exc}")
    if len(data) > max_bytes:
        _fail(f"{shown} has more than the {max_bytes} bytes accepted")
    try:
        source = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        _fail(f"{shown} is not UTF-8 text (byte {exc.start})")
    depth = _json_depth(source)
    if depth > MAX_JSON_DEPTH:
        _fail(f"{shown} is nested {depth} brackets deep, more than {MAX_JSON_DEPTH}")
    try:
        return json.loads(
            source,
            parse_constant=_no_constant,
            parse_int=_bounded_int,
            parse_float=_finite_float,
        )
    except ValueError as exc:  # JSONDecodeError and the hooks above
        _fail(f"{shown} is not valid JSON: {exc}")


def _validation_summary(exc: Any) -> str:
    """A pydantic ValidationError as one line: the first problem and how many more."""
    problems = exc.errors(include_url=False)
    if not problems:
        return one_line(exc)
    first = problems[0]
    where = ".".join(str(part) for part in first.get("loc", ())) or "the document"
    more = f" (and {len(problems) - 1} more problem(s))" if len(problems) > 1 else ""
    return f"{where}: {first.get('msg', 'invalid')}{more}"


@_path_type
def spec_file(text: str) -> CostSpec:
    """An argparse type: a CostSpec JSON file, read with the bounds of :func:`read_json_file`.

    The spec is validated and its terms checked (as :meth:`Behavior.from_spec` does); the
    compilation itself happens when the command runs.
    """
    import pydantic

    from heyrobot.costs import Behavior, CostSpec

    data = read_json_file(text)
    try:
        spec = CostSpec.model_validate(data)
    except pydantic.ValidationError as exc:
        _fail(f"{_shown(text)} is not a CostSpec: {_validation_summary(exc)}")
    try:
        Behavior.from_spec(spec)
    except HeyRobotError as exc:
        _fail(f"{_shown(text)}: {exc}")
    return spec


@dataclass(frozen=True, kw_only=True)
class NamedSpec:
    """A CostSpec read from a file named on the command line."""

    path: str
    """The file name as given."""
    spec: CostSpec
    """The spec it holds (validated by :func:`spec_file`)."""


def named_spec_file(text: str) -> NamedSpec:
    """An argparse type: :func:`spec_file`, keeping the file name (for messages and records)."""
    return NamedSpec(path=text, spec=spec_file(text))


# -- checks after parsing -----------------------------------------------------------------------


@contextmanager
def usage_errors(args: argparse.Namespace) -> Iterator[None]:
    """Report a :class:`~heyrobot.errors.HeyRobotError` raised inside as a usage error.

    Wrap the checks a subcommand makes before its work starts: the error is printed by the
    subcommand's parser (usage and one line) and the command exits with status 2. Without a
    parser in ``args`` (set by ``set_defaults(parser=...)``) the error propagates.
    """
    try:
        yield
    except HeyRobotError as exc:
        parser = getattr(args, "parser", None)
        if not isinstance(parser, argparse.ArgumentParser):
            raise
        parser.error(one_line(exc))


PLANNER_CHOICES = ("single", "tmpc")
"""The planners ``--planner`` names: the single MPC and the topology-guided one."""


def planner_factory(name: str) -> PlannerFactory:
    """The planner ``--planner NAME`` stands for, as a value to hand to the Navigator: the
    command line's one table from names to the planners heyrobot ships."""
    from heyrobot.mpc import MPCSolver, TopologyPlanner

    table: dict[str, PlannerFactory] = {"single": MPCSolver, "tmpc": TopologyPlanner}
    try:
        return table[name]
    except KeyError:
        raise ConfigError(
            f"unknown planner {name!r}; choose from {', '.join(PLANNER_CHOICES)}"
        ) from None
