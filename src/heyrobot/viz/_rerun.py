"""A live view and recording of the navigator in Rerun (optional extra ``viz``).

:class:`RerunRecorder` implements :class:`~heyrobot.navigator.Recorder`. The navigator's calls
only put the frame on a bounded queue (the oldest entry is dropped, and counted, when it is
full); a thread of the recorder's own turns frames into Rerun entities, with the robot's time
as the ``sim_time`` timeline. See ``docs/viz.md`` for the entity paths.

The plain records and geometry are in :mod:`heyrobot.viz._rerun_data`, the per-entity logging
in :mod:`heyrobot.viz._rerun_entities` and the viewer layout in :mod:`heyrobot.viz._rerun_layout`;
their names stay importable from here.
"""

from __future__ import annotations

import logging
import os
import socket
import sys
import threading
import time
import urllib.parse
import uuid
import webbrowser
from collections import deque
from pathlib import Path
from typing import TYPE_CHECKING, Any

# Re-exported (``as``) so every name of this module before the split stays importable here.
from heyrobot._typing import FloatArray as FloatArray
from heyrobot._validate import is_int, is_number
from heyrobot.errors import ConfigError, MissingExtraError
from heyrobot.viz._rerun_columns import ColumnBatch
from heyrobot.viz._rerun_data import ContactWatch
from heyrobot.viz._rerun_data import _Query as _Query
from heyrobot.viz._rerun_data import _query_of as _query_of
from heyrobot.viz._rerun_data import _Scene as _Scene
from heyrobot.viz._rerun_data import _Tick as _Tick
from heyrobot.viz._rerun_data import _tick_of_frame as _tick_of_frame
from heyrobot.viz._rerun_data import closest_gap as closest_gap
from heyrobot.viz._rerun_data import corridor_polygon as corridor_polygon
from heyrobot.viz._rerun_entities import CANDIDATE_COLOR as CANDIDATE_COLOR
from heyrobot.viz._rerun_entities import CHOSEN_COLOR as CHOSEN_COLOR
from heyrobot.viz._rerun_entities import CORRIDOR_COLOR as CORRIDOR_COLOR
from heyrobot.viz._rerun_entities import FAILED_CANDIDATE_COLOR as FAILED_CANDIDATE_COLOR
from heyrobot.viz._rerun_entities import PATH_COLOR as PATH_COLOR
from heyrobot.viz._rerun_entities import PERSON_COLORS as PERSON_COLORS
from heyrobot.viz._rerun_entities import PLAN_COLOR as PLAN_COLOR
from heyrobot.viz._rerun_entities import ROBOT_COLOR as ROBOT_COLOR
from heyrobot.viz._rerun_entities import WALL_COLOR as WALL_COLOR
from heyrobot.viz._rerun_entities import _EntityLogger
from heyrobot.viz._rerun_entities import _markdown_source as _markdown_source
from heyrobot.viz._rerun_entities import person_color as person_color
from heyrobot.viz._rerun_layout import blueprint

if TYPE_CHECKING:
    from heyrobot.navigator import Episode, QueryEvent, QueryRecord, SceneInfo, TickFrame

__all__ = ["RerunRecorder", "make_recorder", "require_rerun"]

logger = logging.getLogger(__name__)

INSTALL_HINT = 'pip install "heyrobot[viz]"'

POLL_S = 0.02
"""How often the logging thread looks at the queue [s]."""
SEND_S = 0.2
"""Rows gathered for at most this long are sent in columns [s] to the native viewer
(``spawn``: the live view's added latency, the SDK's own batching interval)."""
WEB_SEND_S = 0.5
"""The same with the web viewer (``serve``): a browser takes in a limited number of chunks
per frame (a few per second with software rendering), so fewer, larger ones than the native
viewer's keep it live; at 0.5 s the newest tick it holds is about 0.45 s old, under 0.75 s at
every poll (``heyrobot bench viewer``; 1.0 s gave 0.9 s)."""
FILE_SEND_S = 5.0
"""The same when the recording only goes to a file (fewer, larger chunks: it loads faster)."""
MAX_BATCH_ROWS = 50_000
"""Rows (entities times ticks) sent at once at most, however far behind the thread is."""


def require_rerun() -> Any:
    """Import the Rerun SDK.

    Raises:
        MissingExtraError: If ``rerun-sdk`` is not installed (names the ``viz`` extra).
    """
    try:
        import rerun
    except ImportError as exc:
        raise MissingExtraError(f"the Rerun view needs rerun-sdk: {INSTALL_HINT}") from exc
    return rerun


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


# ---- the recorder ---------------------------------------------------------------------------


class RerunRecorder(_EntityLogger):
    """Log what the navigator does to Rerun: a live viewer, an ``.rrd`` file, a web viewer.

    Pass it as ``Navigator(..., recorder=RerunRecorder(save="run.rrd"))``. Every call from the
    navigator only enqueues (a few microseconds); a thread of the recorder's own does the
    logging. When more than ``queue_size`` entries wait, the oldest is dropped and counted in
    :attr:`dropped`. Rerun's analytics are not enabled by heyrobot: the SDK writes files and
    serves without them; the native viewer started by ``spawn`` follows Rerun's own setting
    (``rerun analytics disable`` turns it off), and :attr:`viewer_url` asks the web viewer
    for ``analytics=off`` and gives it an empty examples list inline, so that it does not
    fetch one from app.rerun.io. (Rerun's page still links a web font from fonts.googleapis.com.)

    Args:
        spawn: Start the native Rerun viewer and stream to it.
        save: Write the recording to this ``.rrd`` file (its folder must exist).
        serve: Serve the recording over gRPC on 127.0.0.1 and host the web viewer; open
            :attr:`viewer_url` in a browser (the data stays on this machine's loopback).
        application_id: The Rerun application id.
        queue_size: Most entries waiting for the logging thread.
        grpc_port: Port of the gRPC server (``serve``) or of the spawned viewer (``spawn``);
            0 picks a free one (``spawn`` uses 9876 by default).
        web_port: Port of the web viewer (``serve``); 0 picks a free one.
        open_browser: With ``serve``, open the web viewer in the default browser.
        recording_id: The Rerun recording id (a fresh UUID by default).
        labels: Write each person's track id beside their disc (and "goal" by the goal);
            off by default, the id shows on hover as the point's class id.
        send_interval_s: How long the logging thread gathers rows before it sends them in
            columns [s]; by default 0.2 with ``spawn``, 0.5 with ``serve`` (a browser takes
            in few chunks per frame), 5.0 for a file alone.

    Raises:
        MissingExtraError: If ``rerun-sdk`` is not installed.
        ConfigError: If no output is chosen, the ``save`` folder does not exist, ``spawn`` is
            asked without a display (Linux), or Rerun cannot open a sink (for example a port
            in use).
    """

    def __init__(
        self,
        *,
        spawn: bool = False,
        save: str | os.PathLike[str] | None = None,
        serve: bool = False,
        application_id: str = "heyrobot",
        queue_size: int = 4096,
        grpc_port: int = 0,
        web_port: int = 0,
        open_browser: bool = False,
        recording_id: str | None = None,
        labels: bool = False,
        send_interval_s: float | None = None,
    ) -> None:
        rr = require_rerun()
        if not (spawn or save is not None or serve):
            raise ConfigError("RerunRecorder needs an output: spawn=True, save=PATH or serve=True")
        if send_interval_s is not None and not (
            is_number(send_interval_s) and 0.0 < send_interval_s <= 60.0
        ):
            raise ConfigError(f"send_interval_s must be in (0, 60] s, got {send_interval_s!r}")
        if not is_int(queue_size) or queue_size < 1:
            raise ConfigError(f"queue_size must be a positive integer, got {queue_size!r}")
        for name, port in (("grpc_port", grpc_port), ("web_port", web_port)):
            if not is_int(port) or not 0 <= port < 65536:
                raise ConfigError(f"{name} must be a port number 0..65535, got {port!r}")
        self._rr = rr
        self._save = None if save is None else Path(save)
        if self._save is not None and not self._save.parent.is_dir():
            raise ConfigError(f"the folder of {self._save} does not exist")
        self._serving = bool(serve)
        self.viewer_url: str | None = None
        """With ``serve``: the web viewer's address, connected to the recording."""
        self.grpc_url: str | None = None
        """With ``serve`` or ``spawn``: the gRPC address a Rerun viewer can connect to."""
        self.dropped = 0
        """Entries dropped because the queue was full."""
        self.errors = 0
        """Entries the logging thread could not log (each logged at debug level)."""
        self.logged_ticks = 0
        """Ticks logged so far."""
        self._stream = rr.RecordingStream(
            application_id, recording_id=recording_id or str(uuid.uuid4())
        )
        try:
            self._open_sinks(
                spawn=spawn,
                serve=serve,
                grpc_port=grpc_port,
                web_port=web_port,
                open_browser=open_browser,
            )
        except (RuntimeError, ValueError, OSError) as exc:
            raise ConfigError(f"Rerun could not open its output: {exc}") from exc
        self._queue: deque[tuple[str, Any]] = deque()
        self._maxlen = queue_size
        self._cond = threading.Condition()
        self._closing = False
        self._closed = False
        self._shut = False
        self._scene: _Scene | None = None
        self._styled: set[str] = set()
        self._tick_seq = 0
        self._contacts = ContactWatch()
        self._batch = ColumnBatch()
        self._labels = bool(labels)
        self._terms_shown: tuple[str, ...] = ()
        self._bounds: tuple[float, float, float, float] | None = None
        self._backlog = 0
        default_send = WEB_SEND_S if serve else SEND_S if spawn else FILE_SEND_S
        self._send_s = default_send if send_interval_s is None else float(send_interval_s)
        from heyrobot.viz._terms import PlanTermEvaluator

        self._terms = PlanTermEvaluator()  # used by the logging thread only
        self._thread = threading.Thread(target=self._run, name="heyrobot-rerun", daemon=True)
        self._thread.start()

    def _open_sinks(
        self, *, spawn: bool, serve: bool, grpc_port: int, web_port: int, open_browser: bool
    ) -> None:
        rr = self._rr
        sinks: list[Any] = []
        if self._save is not None:
            sinks.append(rr.FileSink(os.fspath(self._save)))
        server = None
        if serve:
            sink = getattr(rr, "RelayServerSink", None) or rr.GrpcServerSink  # renamed in 0.47
            server = sink(bind_ip="127.0.0.1", port=grpc_port or _free_port())
            sinks.append(server)
            self.grpc_url = str(server.uri)
        if spawn:
            if sys.platform.startswith("linux") and not any(
                os.environ.get(name) for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")
            ):
                raise ConfigError(
                    "the native Rerun viewer needs a display (DISPLAY or WAYLAND_DISPLAY is not "
                    "set): serve the web viewer instead (serve=True, --rerun-serve) or write a "
                    "recording (save=PATH, --rerun-save)"
                )
            port = grpc_port or 9876
            rr.spawn(port=port, connect=False, recording=self._stream)
            sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{port}/proxy"))
            self.grpc_url = self.grpc_url or f"rerun+http://127.0.0.1:{port}/proxy"
        self._stream.set_sinks(*sinks, default_blueprint=blueprint(rr))
        if server is not None:
            port = web_port or _free_port()
            rr.serve_web_viewer(web_port=port, open_browser=False, connect_to=server.uri)
            # Left to itself, the page fetches the list of examples its welcome screen offers
            # from app.rerun.io; given an empty list inline it asks nobody (pointed at its
            # own server, which has none, the server would log a 404 at every page load).
            query = urllib.parse.urlencode(
                {
                    "url": str(server.uri),
                    "analytics": "off",
                    "manifest_url": "data:application/json,[]",
                }
            )
            self.viewer_url = f"http://127.0.0.1:{port}/?{query}"
            if open_browser:  # this address, not Rerun's own (which has neither setting)
                webbrowser.open(self.viewer_url)

    # ---- Recorder protocol (any thread; only enqueues) ----------------------------------
    def start(self, scene: SceneInfo) -> None:
        """A new episode: log the static scene (walls, path, goal)."""
        self._put("scene", scene)

    def tick(self, frame: TickFrame) -> None:
        """One tick: enqueue the frame (the logging thread draws it)."""
        self._put("tick", frame)

    def query(self, time: float, record: QueryRecord, event: QueryEvent) -> None:
        """A query changed state: logged as a text event at ``time``."""
        self._put("query", (time, record, event, record.version, record.error))

    def image(self, time: float, png: bytes) -> None:
        """A camera image the camera assistant captured."""
        self._put("image", (time, bytes(png)))

    def close(self) -> None:
        """Log everything queued, flush, and (unless serving) close the outputs.

        With ``serve`` the gRPC and web servers stay up until :meth:`shutdown` (or the
        process ends), so a browser can keep looking at the finished run. Safe to call twice.
        """
        with self._cond:
            if self._closed:
                return
            self._closed = True
            self._closing = True
            self._cond.notify()
        self._thread.join(timeout=60.0)
        try:
            self._send_layout()  # a scene without ticks still gets its layout
        except Exception:
            logger.debug("sending the Rerun layout failed", exc_info=True)
        if self._thread.is_alive():
            logger.warning("the Rerun logging thread did not finish within 60 s")
        try:
            self._stream.flush(timeout_sec=30.0)
        except Exception:  # a viewer that went away must not fail the caller
            logger.debug("flushing the Rerun stream failed", exc_info=True)
        if self.dropped:
            logger.warning("the Rerun recorder dropped %d entries (queue full)", self.dropped)
        if not self._serving:
            self.shutdown()

    def shutdown(self) -> None:
        """Close every output (stops the servers of ``serve``). Safe to call twice."""
        if not self._closed:
            self.close()
            if not self._serving:
                return
        if self._shut:
            return
        self._shut = True
        try:
            self._stream.disconnect()
        except Exception:
            logger.debug("disconnecting the Rerun stream failed", exc_info=True)

    def __enter__(self) -> RerunRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()

    def __repr__(self) -> str:
        outputs = [
            name
            for name, on in (
                (f"save={self._save}", self._save is not None),
                ("serve", self._serving),
                ("grpc", self.grpc_url is not None and not self._serving),
            )
            if on
        ]
        return f"RerunRecorder({', '.join(outputs)})"

    # ---- replay ---------------------------------------------------------------------------
    def log_episode(self, episode: Episode) -> None:
        """Log a finished (for example a loaded) episode: scene, ticks and query events.

        Without the live-only parts (predictions, T-MPC candidates, weights, cost terms,
        images). The whole episode is one entry of the queue; the logging thread sends it in
        columns (a few chunks per entity, however long the episode).
        """
        self._put("episode", episode)

    # ---- the queue ------------------------------------------------------------------------
    def _put(self, kind: str, payload: Any) -> None:
        with self._cond:
            if self._closed:
                return
            if len(self._queue) >= self._maxlen:
                self._queue.popleft()
                self.dropped += 1
            self._queue.append((kind, payload))
            # No notify: waking the logging thread here would hand it the interpreter lock
            # in the middle of the control tick. It polls instead (POLL_S).

    @property
    def save_path(self) -> Path | None:
        """The ``.rrd`` file the recording is written to (``save``), or ``None``."""
        return self._save

    @property
    def backlog(self) -> int:
        """Entries (ticks, events) queued or being logged, not yet sent to the outputs."""
        with self._cond:
            return len(self._queue) + self._backlog

    def _run(self) -> None:
        reported = False
        last_send = time.monotonic()
        while True:
            with self._cond:
                while not self._queue and not self._closing:
                    self._cond.wait(POLL_S)
                    if self._batch.rows and time.monotonic() - last_send >= self._send_s:
                        break
                done = not self._queue and self._closing
                batch = list(self._queue)
                self._queue.clear()
                self._backlog = len(batch)
            for kind, payload in batch:
                try:
                    self._handle(kind, payload)
                except Exception:  # one bad frame must not stop the view
                    self.errors += 1
                    if not reported:
                        reported = True
                        logger.warning("the Rerun recorder could not log a %s", kind, exc_info=True)
                with self._cond:
                    self._backlog -= 1
                if self._batch.rows >= MAX_BATCH_ROWS:
                    last_send = self._send(reported)
            if self._batch.rows and (done or time.monotonic() - last_send >= self._send_s):
                last_send = self._send(reported)
            if done:
                return

    def _send(self, reported: bool) -> float:
        """Send the gathered rows in columns; returns when."""
        try:
            self._batch.send(self._rr, self._stream)
        except Exception:  # a viewer that went away, a row Rerun refuses: counted, not raised
            self.errors += 1
            self._batch = ColumnBatch()
            if not reported:
                logger.warning("the Rerun recorder could not send its columns", exc_info=True)
        return time.monotonic()

    def _handle(self, kind: str, payload: Any) -> None:
        if kind == "tick":
            self._log_tick(_tick_of_frame(payload, self._terms))
        elif kind == "episode":
            self._log_saved(payload)
        elif kind == "scene":
            self._log_scene(payload)
        elif kind == "query":
            self._log_query(_query_of(*payload))
        elif kind == "image":
            self._log_image(*payload)


def make_recorder(
    *,
    rerun: bool = False,
    save: str | os.PathLike[str] | None = None,
    serve: bool = False,
    application_id: str = "heyrobot",
) -> RerunRecorder | None:
    """The recorder the command-line options ask for, or ``None`` when none is asked.

    ``rerun`` spawns the native viewer, ``save`` writes an ``.rrd``, ``serve`` hosts the web
    viewer on localhost (see :class:`RerunRecorder`). Everything is checked here, before a
    run starts.

    Raises:
        MissingExtraError: If an option is given and ``rerun-sdk`` is not installed.
        ConfigError: As :class:`RerunRecorder`.
    """
    if not (rerun or save is not None or serve):
        return None
    return RerunRecorder(spawn=rerun, save=save, serve=serve, application_id=application_id)
