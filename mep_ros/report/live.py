"""The live view of a running system: the run's report served on 127.0.0.1 while it trains and
executes.

:class:`LiveState` keeps what the topics said (the world's description, training progress, library
snapshots and their learned conditions, the newest transitions and goal results), thread-safe;
:func:`subscribe` feeds it from an rclpy node (the orchestrator's own); :class:`LiveServer` serves
it with the standard library's ``http.server`` on the loopback address only: ``/`` is the report
page (it reloads itself every :data:`REFRESH` seconds), ``/state.json`` the same data as JSON. The
page is drawn only when it is asked for, in the server's thread, so a run nobody watches does no
drawing at all.
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from mep_ros.core.errors import ConfigError

#: the loopback address the live view binds; nothing else is ever bound
HOST = "127.0.0.1"
#: how many of the newest transitions the live view keeps
KEEP_TRANSITIONS = 2000
#: how many of the newest goal results (episodes) it shows as strips
KEEP_EPISODES = 20
#: seconds between the page's reloads in the browser
REFRESH = 5.0
#: the model graph is drawn again at most this often (seconds): Graphviz takes a fraction of a
#: second of the machine that trains
GRAPH_PERIOD = 10.0


class LiveState:
    """What the running system has said so far; every method may be called from any thread."""

    def __init__(self, title: str, params: list[tuple[str, str]], world: Any = None) -> None:
        self.lock = threading.Lock()
        self.title = title
        self.params = params
        self.world = world  #: the World (for the true conditions), or None (a robot)
        self.t0 = time.monotonic()
        self.features: list[str] = []
        self.actions: list[str] = []
        self.effects: list[list[tuple[int, int]]] = []
        self.train = {"done": 0, "total": 0}
        self.training: list[dict[str, Any]] = []
        self.conditions: list[dict[str, Any]] = []
        self.steps_seen = 0
        self.transitions: deque = deque(maxlen=KEEP_TRANSITIONS)
        self.executed: deque = deque(maxlen=KEEP_TRANSITIONS)
        self.results: list[dict[str, Any]] = []
        self.phase = "starting"
        self._graph_key: Any = None
        self._graph: dict[str, Any] = {}
        self._graph_at = 0.0

    def now(self) -> float:
        return round(time.monotonic() - self.t0, 3)

    # ------------------------------------------------------------------ fed by the topics
    def on_description(self, msg: Any) -> None:
        with self.lock:
            self.features = [str(f) for f in msg.features]
            index = {f: i for i, f in enumerate(self.features)}
            self.actions = [str(a.name) for a in msg.actions]
            self.effects = [
                [
                    (index[str(e.feature)], int(bool(e.value)))
                    for e in a.effects
                    if str(e.feature) in index
                ]
                for a in msg.actions
            ]

    def on_feedback(self, msg: Any) -> None:
        if msg.kind != "train":
            return
        with self.lock:
            self.phase = "training"
            self.train = {"done": int(msg.done), "total": int(msg.total)}
            arms = self.training[-1]["arms"] if self.training else 0
            self.training.append({"t": self.now(), "steps": int(msg.done), "arms": arms})

    def on_library(self, msg: Any) -> None:
        from .messages import snapshot_conditions, snapshot_point

        point = snapshot_point(msg)
        conditions = snapshot_conditions(msg)
        with self.lock:
            self.training.append({"t": self.now(), "steps": self.train["done"], **point})
            self.conditions = conditions

    def on_transition(self, msg: Any) -> None:
        with self.lock:
            self.steps_seen += 1
            self.transitions.append(
                (
                    time.monotonic(),
                    str(msg.action),
                    int(msg.action_index),
                    int(msg.episode),
                    list(msg.before),
                    list(msg.after),
                )
            )

    def on_event(self, msg: Any) -> None:
        if msg.event != "skill_executed":
            return
        depth = next((kv.value for kv in msg.data if kv.key == "depth"), "0")
        if depth == "0":
            with self.lock:
                self.executed.append((time.monotonic(), str(msg.skill)))

    def on_result(self, msg: Any) -> None:
        with self.lock:
            self.phase = "executing"
            self.results.append(
                {
                    "t": time.monotonic(),
                    "success": bool(msg.success),
                    "steps": int(msg.steps),
                    "message": str(msg.reply.message),
                    "episode": len(self.results),
                }
            )

    def set_phase(self, phase: str) -> None:
        with self.lock:
            self.phase = phase

    # ------------------------------------------------------------------ read by the server
    def data(self, graph: bool = True) -> dict[str, Any]:
        """The report's data (as :func:`mep_ros.report.run_data.run_data` gives it for a finished
        run); ``graph``: with the model graph (drawn again when due, see :meth:`graph`)."""
        from .messages import step_outcome

        with self.lock:
            transitions = list(self.transitions)
            executed = list(self.executed)
            results = list(self.results)[-KEEP_EPISODES:]
            everything = list(self.results)
            d: dict[str, Any] = {
                "title": self.title,
                "params": list(self.params) + [("phase", self.phase)],
                "training": list(self.training),
                "links": [],
                "notes": [],
                "live": {
                    "steps_seen": self.steps_seen,
                    "train_done": self.train["done"],
                    "steps": self.train["done"] + self.steps_seen,
                    "train_total": self.train["total"],
                    "phase": self.phase,
                    "episodes": len(self.results),
                    "seconds": self.now(),
                },
                "results": {
                    "episodes": [
                        {
                            "episode": r["episode"],
                            "success": r["success"],
                            "steps": r["steps"],
                            "message": r["message"],
                        }
                        for r in self.results
                    ]
                },
            }
            effects = list(self.effects)
        strips = []
        for r in results:
            prev = everything[r["episode"] - 1]["t"] if r["episode"] > 0 else 0.0
            window = [x for x in transitions if prev < x[0] <= r["t"]]
            episode = window[-1][3] if window else None
            steps = [
                {
                    "action": x[1],
                    "skill": next((s for te, s in executed if te >= x[0]), ""),
                    "outcome": step_outcome(
                        effects[x[2]] if x[2] < len(effects) else None, x[4], x[5]
                    ),
                }
                for x in window
                if x[3] == episode
            ]
            strips.append(
                {
                    "episode": r["episode"],
                    "success": r["success"],
                    "steps": steps,
                    "message": r["message"],
                }
            )
        d["strips"] = strips
        if graph:
            d["graph"] = self.graph()
        return d

    def graph(self) -> dict[str, Any]:
        """The model graph of the newest snapshot's conditions, drawn again only when they
        changed."""
        from .conditions import learned_conditions, true_conditions
        from .dot import svg_inline
        from .graph import model_graph

        with self.lock:
            key = json.dumps(self.conditions, sort_keys=True)
            recent = (
                self._graph
                and time.monotonic() - self._graph_at < GRAPH_PERIOD
                and self.phase != "stopping"
            )
            if key == self._graph_key or recent:
                return self._graph
            features, actions, effects, rows = (
                list(self.features),
                list(self.actions),
                list(self.effects),
                list(self.conditions),
            )
        if not rows or not features:
            return {"error": "no learned conditions yet"}
        try:
            truth = true_conditions(self.world) if self.world is not None else None
            g = model_graph(
                features,
                actions,
                effects,
                learned_conditions(rows),
                truth,
                title=f"learned model (live, {len(rows)} conditions)",
            )
            out = {
                "svg": svg_inline(g.source),
                "caption": g.caption,
                "precision": g.precision,
                "recall": g.recall,
            }
        except Exception as e:  # the view shows what went wrong, the run goes on
            out = {"error": f"{type(e).__name__}: {str(e)[:200]}"}
        with self.lock:
            self._graph_key, self._graph, self._graph_at = key, out, time.monotonic()
        return out


def subscribe(node: Any, state: LiveState, steps: bool = False) -> list[Any]:
    """Feed ``state`` from the mep topics seen by ``node`` (its namespace); the subscriptions.

    Without ``steps``: the world's description, training feedback, library snapshots and goal
    results, what the view shows while the system trains. With ``steps``: ``world/transitions`` and
    ``skill_server/events``, the episodes' steps and their skills, subscribed once training is over
    (training's thousands of steps and arm events would cost it, and the view shows no training step
    one by one). ``world/transitions`` is read best effort: the view may miss a step under load, the
    recorder (reliable) never does, and the world's publisher waits for no acknowledgement from the
    view.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from mep_msgs.msg import (
        Feedback,
        GoalResult,
        LibrarySnapshot,
        SkillEvent,
        Transition,
        WorldDescription,
    )
    from mep_msgs_py import names
    from mep_msgs_py.qos import EVENTS, LATCHED

    if steps:
        best_effort = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=1000,
            reliability=ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.VOLATILE,
        )
        return [
            node.create_subscription(SkillEvent, names.SKILL_SERVER_EVENTS, state.on_event, EVENTS),
            node.create_subscription(
                Transition, names.WORLD_TRANSITIONS, state.on_transition, best_effort
            ),
        ]
    return [
        node.create_subscription(
            WorldDescription, names.WORLD_DESCRIPTION, state.on_description, LATCHED
        ),
        node.create_subscription(Feedback, names.SKILL_SERVER_FEEDBACK, state.on_feedback, EVENTS),
        node.create_subscription(
            LibrarySnapshot, names.SKILL_SERVER_LIBRARY, state.on_library, LATCHED
        ),
        node.create_subscription(GoalResult, names.GOAL_EXECUTOR_RESULT, state.on_result, EVENTS),
    ]


class LiveServer:
    """``http.server`` on ``127.0.0.1:port`` (0: a free port) serving ``state`` as the report page,
    in a thread.

    Raises:
        ConfigError: the port cannot be bound (in use, or not allowed), naming it.
    """

    def __init__(self, state: LiveState, port: int = 0, refresh: float = REFRESH) -> None:
        from .page import render_page

        self.state = state

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # http.server's name
                path = self.path.split("?", 1)[0]
                if path in ("/", "/index.html", "/report.html"):
                    body = render_page(state.data(), refresh=refresh).encode("utf-8")
                    kind = "text/html; charset=utf-8"
                elif path == "/state.json":
                    d = state.data(graph=False)
                    body = json.dumps(d, default=str).encode("utf-8")
                    kind = "application/json"
                else:
                    self.send_error(404, "not found")
                    return
                self.send_response(200)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args: Any) -> None:  # no line per request on the run's output
                pass

        try:
            self.httpd = ThreadingHTTPServer((HOST, port), Handler)
        except OSError as e:
            raise ConfigError(
                f"--view-port {port}: cannot serve on {HOST}:{port}: {e.strerror or e}"
            ) from e
        self.httpd.daemon_threads = True
        self.port = int(self.httpd.server_address[1])
        self.url = f"http://{HOST}:{self.port}/"
        self.thread = threading.Thread(
            target=self.httpd.serve_forever,
            kwargs={"poll_interval": 0.5},
            name="mep-live-view",
            daemon=True,
        )

    def start(self) -> LiveServer:
        self.thread.start()
        return self

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join(timeout=5)
