"""A fleet that learns together (``mep run --robots N``): N robots trained in parallel, each
learning from all.

Robot *k* is one :class:`~.session.Session` (world_sim, skill_server, goal_executor; the recorder
on robot 1 only) under namespace ``/robot<k>`` with world and learner seed ``seed + k - 1``, and
its skill server's ``peers`` parameter lists every other robot's namespace, so it learns from their
``world/transitions`` as well as from its own steps. The total ``--train-steps`` is split across
the robots (the first ones take the remainder) and all train at once, one thread per robot, each
with its own rclpy context. After training the fleet waits until every server has learned the
other robots' training transitions, then evaluates every robot for ``--episodes`` episodes.

A robot whose node dies or whose request fails is reported (``robots[k].status``) and left out;
the others go on. Results: ``OUT/results.json`` (the fleet: training wall time, success and steps
of every robot and pooled) and each robot's own ``OUT/robot<k>/``.

``Fleet(opts, n, attach=True)`` drives robots whose nodes run elsewhere (started from
:func:`fleet_node_commands`), as ``Session(opts, attach=True)`` does for one robot.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

from mep_msgs_py import names
from mep_ros.core.errors import ConfigError, MepError

from . import report
from .options import Options, check_out_dir
from .plan import node_commands
from .session import Session
from .supervision import pick_domain_id

#: seconds to wait, after training, for every server to have learned the others' training
# transitions
SYNC_TIMEOUT = 120.0


def robot_namespace(k: int) -> str:
    return f"/robot{k}"


class RobotSession(Session):
    """One robot of the fleet: a session whose lines name the robot."""

    def say(self, text: str = "", end: str = "\n") -> None:
        name = self.ns.strip("/")
        super().say(f"[{name}] {text}" if text.strip() and not text.startswith("\r") else text, end)


def robot_options(opts: Options, robots: int, directory: Path) -> list[Options]:
    """The options of each robot: its namespace, folder ``directory/robot<k>``, seed, share of the
    training steps (the first ones take the remainder), the recorder on robot 1 only, and the other
    robots as its peers."""
    share = [
        opts.train_steps // robots + (1 if k < opts.train_steps % robots else 0)
        for k in range(robots)
    ]
    out = []
    for k in range(1, robots + 1):
        peers = ",".join(robot_namespace(j) for j in range(1, robots + 1) if j != k)
        out.append(
            replace(
                opts,
                namespace=robot_namespace(k),
                out=str(directory / f"robot{k}"),
                seed=opts.seed + k - 1,
                train_steps=share[k - 1],
                record=opts.record and k == 1,
                plot=False,
                params=list(opts.params) + ([f"skill_server:peers:={peers}"] if peers else []),
            )
        )
    return out


def fleet_node_commands(opts: Options, robots: int) -> list[dict[str, list[str]]]:
    """The command lines of every robot's nodes (robot 1 first), as ``mep run --robots N`` starts
    them.

    As :func:`.plan.node_commands`: ``opts.out`` names the fleet's folder; nothing is created.
    """
    if not opts.out:
        raise ConfigError("fleet_node_commands: Options.out must name the fleet's folder")
    return [node_commands(ro) for ro in robot_options(opts, robots, Path(opts.out))]


class Fleet:
    """``robots`` sessions sharing one DDS domain; see the module doc. ``opts`` is read, never
    changed."""

    def __init__(
        self, opts: Options, robots: int, out_stream: Any = None, *, attach: bool = False
    ) -> None:
        if robots < 1 or robots > 32:
            raise ConfigError(f"--robots {robots}: expected 1..32")
        if opts.serve:
            raise ConfigError("--robots works with mep run, not mep serve")
        self.options = opts
        self.n = robots
        self.dir = (
            Path(opts.out) if opts.out else Path("runs") / time.strftime("fleet_%Y%m%d_%H%M%S")
        )
        check_out_dir(self.dir, attach)
        # one: they see each other
        self.domain = opts.domain_id if opts.domain_id is not None else pick_domain_id()
        self.sessions: list[Session] = [
            RobotSession(replace(ro, domain_id=self.domain), out_stream, attach=attach)
            for ro in robot_options(opts, robots, self.dir)
        ]
        self.out = self.sessions[0].out
        self.status: dict[int, str] = {k: "ok" for k in range(1, robots + 1)}
        self.results: dict[str, Any] = {}

    def say(self, text: str) -> None:
        Session.say(self.sessions[0], text)

    def _alive(self) -> list[tuple[int, Session]]:
        return [(k, s) for k, s in enumerate(self.sessions, 1) if self.status[k] == "ok"]

    def _parallel(self, what: str, fn: Callable[[Session], Any]) -> None:
        """Run ``fn(session)`` for every live robot at once; a robot whose call raises is marked
        failed."""
        errors: dict[int, str] = {}

        def work(k: int, s: Session) -> None:
            try:
                fn(s)
            except (MepError, OSError) as e:  # ChildDied is a MepError
                errors[k] = f"{what}: {type(e).__name__}: {e}"

        alive = self._alive()
        threads = [threading.Thread(target=work, args=(k, s), daemon=True) for k, s in alive]
        for t in threads:
            t.start()
        # every call inside is bounded (training, episodes, readiness); this bound only catches a
        # bug
        o = self.options
        bound = o.ready_timeout + o.train_timeout + (o.episodes or 0) * o.episode_timeout + 60
        end = time.monotonic() + bound
        for (k, _s), t in zip(alive, threads):
            t.join(max(0.0, end - time.monotonic()))
            if t.is_alive():
                errors[k] = f"{what}: no answer within {bound:.0f} s"
        for k, msg in sorted(errors.items()):
            self.status[k] = msg
            self.say(f"  ! robot{k} left out: {msg.splitlines()[0]}")

    def _wait_learned(self) -> None:
        """Every live server has learned the live others' training transitions (bounded wait)."""
        from mep_msgs.srv import ListSkills

        end = time.monotonic() + SYNC_TIMEOUT
        for k, s in self._alive():
            want = sum(
                o.results.get("train", {}).get("steps", 0) for j, o in self._alive() if j != k
            )
            while True:
                got = s.call(ListSkills, names.SKILL_SERVER_LIST, timeout=5.0).list.observations
                if got >= want or time.monotonic() > end:
                    s.results["peer_observations"] = int(got)
                    break
                s.link.spin(0.2)

    def run(self) -> int:
        o = self.options
        t_start = time.monotonic()
        self.say(
            f"mep run --robots {self.n}: world {o.world}, {o.train_steps} training steps split "
            f"across {self.n} robots, {o.episodes} episodes each, seed {o.seed}"
        )
        self.say(
            f"  output {self.dir}  (ROS_DOMAIN_ID={self.domain}, discovery {o.discovery}, "
            f"namespaces /robot1../robot{self.n})"
        )
        code = 0
        train_wall = None
        try:
            for s in self.sessions:
                s.start()
            for s in self.sessions:
                s.connect()
            self._parallel("ready", Session.wait_ready)
            t0 = time.monotonic()
            self._parallel("training", Session.train)
            train_wall = time.monotonic() - t0
            self.say(f"  fleet trained in {train_wall:.1f} s (wall)")
            self._wait_learned()
            self._parallel("evaluation", Session.evaluate)
        except KeyboardInterrupt:
            code = 130
            self.say("\n  interrupted: stopping the robots")
        except MepError as e:
            code = 1
            self.say(f"\nmep run --robots: error: {e}")
        finally:
            self.say("stopping:")
            for s in self.sessions:
                s.stop()
            self._write(train_wall, time.monotonic() - t_start)
        if code == 0 and not self._alive():
            code = 3
        return code

    def _write(self, train_wall: float | None, total: float) -> None:
        robots = []
        pooled: list[dict[str, Any]] = []
        for k, s in enumerate(self.sessions, 1):
            eps = s.results.get("episodes", [])
            row = (
                {
                    "robot": k,
                    "namespace": s.ns,
                    "seed": s.options.seed,
                    "status": self.status[k],
                    "train": s.results.get("train"),
                    "peer_observations": s.results.get("peer_observations"),
                    **report.summary(eps),
                }
                if eps
                else {
                    "robot": k,
                    "namespace": s.ns,
                    "status": self.status[k],
                    "train": s.results.get("train"),
                }
            )
            robots.append(row)
            pooled += eps if self.status[k] == "ok" else []
            s.results["status"] = "ok" if self.status[k] == "ok" else "failed"
            s.results["train_steps"] = (
                s.results.get("train", {}).get("steps", 0) if s.results.get("train") else 0
            )
            report.write_results(s.results, s.dir, plot=False)
        self.results = {
            "world": self.options.world,
            "robots": self.n,
            "seed": self.options.seed,
            "train_steps_total": self.options.train_steps,
            "train_wall_seconds": train_wall,
            "seconds_total": round(total, 2),
            "domain_id": self.domain,
            "pooled": report.summary(pooled) if pooled else None,
            "per_robot": robots,
            "status": "ok" if all(v == "ok" for v in self.status.values()) else "degraded",
        }
        self.dir.mkdir(parents=True, exist_ok=True)
        (self.dir / "results.json").write_text(
            json.dumps(self.results, indent=1) + "\n", encoding="utf-8"
        )
        if self.results["pooled"]:
            self.say("  fleet: " + report.summary_line(self.results["pooled"], len(pooled)))
        self.say(
            f"results: {self.dir / 'results.json'}   training wall {train_wall or 0:.1f} s   total "
            f"{total:.1f} s"
        )
