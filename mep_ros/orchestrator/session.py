"""One run of the ROS 2 system: start the nodes, wait until ready, train, evaluate or serve, stop, report.

No launch files. Each node is a separate process (``sys.executable -m mep_ros.nodes.<name>``,
see :mod:`.supervision`) in an isolated DDS domain, under one namespace (default ``/mep``). The
session waits for readiness with timeouts, trains through ``skill_server/train``, resets the world
(training leaves it wherever it ended), evaluates N episodes (``world/reset`` then
``goal_executor/run``) and prints the table while it works (:mod:`.report`); in serve mode it
keeps the skills up until Ctrl-C instead. Ctrl-C at any point still leaves a finished bag.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mep_msgs_py import names
from mep_ros.core.errors import CommunicationError, ConfigError, MepError

from . import report
from .supervision import RESTARTABLE, Child, ChildDied, config_file, pick_domain_id, tail


@dataclass
class Options:
    """What ``mep run`` / ``mep serve`` was asked to do."""

    world: str = "mining"
    train_steps: int = 5000
    until_learned: bool = False  #: train until learned (the skill server's until_learned), train_steps the cap
    episodes: int = 10
    seed: int = 0
    namespace: str = names.DEFAULT_NAMESPACE
    out: str | None = None
    record: bool = True
    restart: bool = False
    goal: str = ""
    max_steps: int = 0
    domain_id: int | None = None
    discovery: str = "LOCALHOST"
    ready_timeout: float = 60.0
    train_timeout: float = 900.0
    episode_timeout: float = 300.0
    params: list[str] = field(default_factory=list)
    plot: bool = True
    quiet: bool = False
    serve: bool = False
    library: str | None = None
    robot: str = ""  #: a robot file: the robot (its ``start`` command) and robot_bridge instead of world_sim


def _sigterm_as_interrupt() -> Any:
    """SIGTERM stops a run like Ctrl-C (the children are in their own sessions and would outlive it otherwise).

    Returns the previous handler (None when not on the main thread, where signals cannot be set).
    """
    if threading.current_thread() is not threading.main_thread():
        return None

    def on_term(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, on_term)


class Session:
    """Runs one session; see the module doc."""

    def __init__(self, opts: Options, out_stream: Any = None) -> None:
        self.o = opts
        self.out = out_stream or sys.stdout
        if opts.train_steps < 0 or opts.episodes < 0:
            raise ConfigError("--train-steps and --episodes must be >= 0")
        self.robot = None
        if opts.robot:  # fail fast: the robot file and its types, before starting anything
            from mep_ros.core.robot_file import load_robot
            from mep_ros.ros.robot import resolve

            self.robot = resolve(load_robot(opts.robot)).spec
            opts.world = self.robot.name
        else:
            from mep_ros.core.world_file import load_world

            load_world(opts.world)  # fail fast with the loader's message, before starting anything
        self.world_node = "robot_bridge" if self.robot else "world_sim"
        ns = opts.namespace if opts.namespace.startswith("/") else "/" + opts.namespace
        if not all(t and (t[0].isalpha() or t[0] == "_") and t.replace("_", "a").isalnum()
                   for t in ns.strip("/").split("/")):
            raise ConfigError(f"--namespace {opts.namespace!r} is not a valid ROS namespace")
        self.ns = ns.rstrip("/") or "/"
        self.domain = opts.domain_id if opts.domain_id is not None else pick_domain_id()
        self.dir = Path(opts.out) if opts.out else Path("runs") / time.strftime("%Y%m%d_%H%M%S")
        if self.dir.exists() and (not self.dir.is_dir() or any(self.dir.iterdir())):
            raise ConfigError(f"--out {self.dir}: exists and is not an empty directory")
        try:
            (self.dir / "logs").mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ConfigError(f"--out {self.dir}: cannot create it: {e.strerror}") from e
        self.bag = self.dir / "bag"
        self.bags: list[Path] = []  # earlier bags (the recorder died and was restarted)
        self.library = self.dir / "library.json"
        if opts.library:
            src = Path(opts.library)
            if not src.is_file():
                raise ConfigError(f"--library {opts.library}: no such file")
            self.library.write_bytes(src.read_bytes())  # the server loads it at start and saves into the run
        self.env = dict(os.environ)
        self.env["ROS_DOMAIN_ID"] = str(self.domain)
        self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = opts.discovery
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        self.children: dict[str, Child] = {}
        self.caller: Any = None
        self.failures: list[str] = []
        self.results: dict[str, Any] = {}
        self.recorder_topics: list[str] = []
        self._output_closed = False

    # ------------------------------------------------------------------------------ output
    def say(self, text: str = "", end: str = "\n") -> None:
        """Print progress; a closed output (``mep run | head``) silences it but never stops the run's cleanup."""
        if self.o.quiet or self._output_closed:
            return
        try:
            print(text, end=end, file=self.out, flush=True)
        except (BrokenPipeError, ValueError, OSError):
            self._output_closed = True
            try:  # keep the interpreter's exit flush from raising again
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, self.out.fileno())
            except (OSError, ValueError, AttributeError):
                pass

    # ------------------------------------------------------------------------------ children
    def _cmd(self, name: str) -> list[str]:
        if name == "robot":  # the robot file's own start command, in our namespace
            from mep_ros.core.robot_file import start_command

            return start_command(self.robot) + ["--ros-args", "-r", f"__ns:={self.ns}"]
        cmd = [sys.executable, "-m", f"mep_ros.nodes.{name}", "--ros-args", "-r", f"__ns:={self.ns}"]
        cfg = config_file(name)
        if cfg is not None:
            cmd += ["--params-file", str(cfg)]
        p: list[str] = []
        if name == "world_sim":
            p += [f"world:={self.o.world}", f"seed:={self.o.seed}"]
        elif name == "robot_bridge":
            p += [f"config:={Path(self.o.robot).resolve()}"]
        elif name == "skill_server":
            p += [f"seed:={self.o.seed}", f"library_path:={self.library}", f"allowed_dirs:={self.dir.resolve()}"]
            if self.robot and self.robot.training.variant:
                p += [f"variant:={self.robot.training.variant}"]
            if self.o.train_steps:
                p += [f"train_steps:={self.o.train_steps}"]
            if self.o.until_learned:
                p += ["until_learned:=true"]
        elif name == "goal_executor":
            if self.o.goal:
                p += [f"goal:={self.o.goal}"]
            if self.o.max_steps:
                p += [f"max_steps:={self.o.max_steps}"]
        elif name == "recorder":
            p += [f"bag_path:={self.bag}", f"allowed_dirs:={self.dir.resolve()}"]
            outside = [t for t, _ in self.robot.topics() if t.startswith("/")] if self.robot else []
            if outside:  # the robot's own topics outside our namespace, next to ours
                p += [f"extra_topics:={','.join(outside)}"]
        for extra in self.o.params:  # node:name:=value
            node, _, rest = extra.partition(":")
            if node == name and rest:
                p.append(rest)
        for item in p:
            cmd += ["-p", item]
        return cmd

    def start_children(self) -> None:
        robot = ("robot",) if self.robot and self.robot.start else ()
        for name in ("recorder", *robot, self.world_node, "skill_server", "goal_executor"):
            if name == "recorder" and not self.o.record:
                continue
            c = Child(name, self._cmd(name), self.dir / "logs" / f"{name}.log")
            c.start(self.env)
            self.children[name] = c

    def dead(self) -> Child | None:
        for c in self.children.values():
            if not c.alive():
                return c
        return None

    def check_children(self) -> None:
        """Raise :class:`ChildDied` (or restart the child with ``--restart``)."""
        c = self.dead()
        if c is None:
            return
        msg = f"{c.name} (pid {c.proc.pid if c.proc else '?'}) died: {c.status()}; last log lines:\n{tail(c.log)}"
        if self.o.restart and c.name in RESTARTABLE and c.restarts < 3:
            self.say(f"\n! {msg}\n! restarting {c.name}")
            self.failures.append(msg)
            c.restarts += 1
            if c.name == "recorder":  # a crashed recorder leaves a bag to recover; record on in a new one
                self.bags.append(self.bag)
                self.bag = self.dir / f"bag_{c.restarts}"
                c.cmd = self._cmd("recorder")
            c.start(self.env)
            raise ChildDied(f"{c.name} restarted")
        raise ChildDied(msg)

    def stop_children(self) -> None:
        order = ("goal_executor", "skill_server", "world_sim", "robot_bridge", "robot", "recorder")
        for name in [n for n in order if n in self.children]:
            how = self.children[name].stop()
            self.say(f"  {name}: {how}")

    # ------------------------------------------------------------------------------ ROS side
    def _init_ros(self) -> None:
        os.environ["ROS_DOMAIN_ID"] = str(self.domain)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = self.o.discovery
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from mep_msgs.msg import Feedback, RecorderStatus
        from mep_msgs_py.qos import EVENTS, LATCHED
        from mep_ros.client import ServiceCaller

        self.context = rclpy.Context()
        # Python's own SIGINT handling (KeyboardInterrupt), so Ctrl-C stops the nodes in order
        rclpy.init(context=self.context, args=[], signal_handler_options=SignalHandlerOptions.NO)
        self.caller = ServiceCaller(context=self.context, name="mep_orchestrator", namespace=self.ns)
        self.caller.node.create_subscription(Feedback, names.SKILL_SERVER_FEEDBACK, self._on_feedback, EVENTS)
        self.caller.node.create_subscription(RecorderStatus, "recorder/status", self._on_recorder, LATCHED)

    def _on_feedback(self, fb: Any) -> None:
        if fb.kind == "train" and fb.total:
            pct = 100 * fb.done // fb.total
            line = f"  training: {fb.done:>6}/{fb.total} steps ({pct:3d} %)"
            if getattr(self.out, "isatty", lambda: False)():
                self.say("\r" + line, end="")  # one line, rewritten in place
            elif pct // 20 > getattr(self, "_train_pct_said", -1):
                self._train_pct_said = pct // 20  # a log file gets a line every 20 %
                self.say(line)

    def _on_recorder(self, msg: Any) -> None:
        self.recorder_topics = list(msg.topics)

    def _stop_waiting(self) -> bool:
        return self.dead() is not None

    def call(self, srv: Any, service: str, request: Any = None, timeout: float = 10.0,
             resend: float | None = None) -> Any:
        """Call a mep service; a child death abandons the wait (ChildDied). ``resend``: see ServiceCaller.call."""
        try:
            return self.caller.call(srv, service, request, timeout=timeout, discovery_timeout=self.o.ready_timeout,
                                    cancel=self._stop_waiting, resend=resend)
        except CommunicationError:
            self.check_children()
            raise

    def wait_ready(self) -> None:
        """Every node answers (and the recorder records the world topics) within ``ready_timeout``.

        A child that dies and is restarted (``--restart``) meanwhile is waited for again.
        """
        for _ in range(4):
            try:
                return self._wait_ready()
            except ChildDied as e:
                if not str(e).endswith(" restarted"):
                    raise
        return self._wait_ready()

    def _wait_ready(self) -> None:
        from mep_msgs.srv import Cancel, Describe, ListSkills, Observe, Reset, Run, SaveLibrary, Train

        # every client this run will use, made now: its first call then finds discovery done both ways
        self.caller.prepare((Describe, names.WORLD_DESCRIBE), (ListSkills, names.SKILL_SERVER_LIST),
                            (Run, names.GOAL_EXECUTOR_RUN), (Observe, names.WORLD_OBSERVE), (Reset, names.WORLD_RESET),
                            (Cancel, names.SKILL_SERVER_CANCEL), (Train, names.SKILL_SERVER_TRAIN),
                            (SaveLibrary, names.SKILL_SERVER_SAVE))
        t0 = time.monotonic()
        end = t0 + self.o.ready_timeout
        for srv, svc in ((Describe, names.WORLD_DESCRIBE), (ListSkills, names.SKILL_SERVER_LIST),
                         (Run, names.GOAL_EXECUTOR_RUN)):
            while not self.caller.wait_for(srv, svc, 0.5):
                self.check_children()
                if time.monotonic() > end:
                    raise CommunicationError(f"{self.ns}/{svc} not available after {self.o.ready_timeout:.0f} s")
        while True:  # the skill server has connected to the world (and loaded its library)
            try:
                res = self.call(ListSkills, names.SKILL_SERVER_LIST, timeout=5.0, resend=1.0)
                if res.list.world:
                    break
            except CommunicationError:
                pass
            self.check_children()
            if time.monotonic() > end:
                raise CommunicationError("skill_server did not connect to the world in time")
            self.caller.spin(0.2)
        while self.robot:  # the bridge reads every feature of the robot
            from mep_msgs.srv import Observe

            res = self.call(Observe, names.WORLD_OBSERVE, timeout=5.0, resend=1.0)
            if res.reply.code == 0:
                break
            self.check_children()
            if time.monotonic() > end:
                raise CommunicationError(f"the robot is not ready: {res.reply.message}")
            self.caller.spin(0.2)
        if self.o.record:
            want = {f"{self.ns}/{names.WORLD_TRANSITIONS}", f"{self.ns}/{names.SKILL_SERVER_EVENTS}",
                    f"{self.ns}/{names.GOAL_EXECUTOR_RESULT}"}
            while not want <= set(self.recorder_topics):
                self.check_children()
                if time.monotonic() > end:
                    raise CommunicationError(f"recorder did not subscribe to {sorted(want - set(self.recorder_topics))}")
                self.caller.spin(0.1)
            self.caller.spin(0.5)  # let the new subscriptions match their publishers
        self.say(f"  all nodes ready in {time.monotonic() - t0:.1f} s")

    # ------------------------------------------------------------------------------ the run
    def run(self) -> int:
        o = self.o
        t_start = time.monotonic()
        what = "serve" if o.serve else "run"
        budget = f"{o.train_steps} training steps" + (" at most (until learned)" if o.until_learned else "")
        self.say(f"mep {what}: {'robot ' + o.robot if o.robot else 'world ' + o.world}, {budget}"
                 + ("" if o.serve else f", {o.episodes} episodes") + f", seed {o.seed}")
        self.say(f"  output {self.dir}  (ROS_DOMAIN_ID={self.domain}, discovery {o.discovery}, namespace {self.ns})")
        code = 0
        interrupted = False
        previous = _sigterm_as_interrupt()
        try:
            self.start_children()
            self._init_ros()
            self.wait_ready()
            code = self._serve() if o.serve else self._experiment()
        except KeyboardInterrupt:
            interrupted = True
            code = 0 if o.serve else 130
            self.say("\n  interrupted: stopping the nodes (the bag is finished on the way out)")
        except ChildDied as e:
            code = 3
            self.say(f"\nmep {what}: error: {e}")
            self.failures.append(str(e))
        except MepError as e:
            code = 1
            self.say(f"\nmep {what}: error: {e}")
            self.failures.append(str(e))
        finally:
            self.say("stopping:")
            try:
                self._shutdown_ros()
            finally:
                self.stop_children()
            self.results.setdefault("status", "interrupted" if interrupted else ("ok" if code == 0 else "failed"))
            self.results["failures"] = self.failures
            self.results["seconds_total"] = round(time.monotonic() - t_start, 2)
            self.results["bag"] = str(self.bag) if o.record else None
            if self.bags:
                self.results["bags"] = self._recover_earlier_bags() + [str(self.bag)]
            self.results["logs"] = str(self.dir / "logs")
            err = report.write_results(self.results, self.dir, o.plot)
            if err:
                self.say(f"  (no plot: {err})")
            self.say(f"results: {self.dir / 'results.json'}" + (f"   bag: {self.bag}" if o.record else "")
                     + f"   total {self.results['seconds_total']:.1f} s")
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
        return code

    def _recover_earlier_bags(self) -> list[str]:
        """The bags of recorders that died: each recovered into a finished bag (``<bag>_recovered``) when it can be.

        A restarted recorder also receives the last 10,000 transitions it missed (``world/transitions``
        is transient local), so the bags together hold every step; ``mep bag learn`` drops the overlap.
        """
        from mep_ros.bag.recover import recover

        out = []
        for bag in self.bags:
            try:
                out.append(recover(bag).out)
                self.say(f"  recovered the bag of the recorder that died: {out[-1]}")
            except MepError as e:
                self.say(f"  could not recover {bag}: {e}")
                out.append(str(bag))
        return out

    def _shutdown_ros(self) -> None:
        if self.caller is not None:
            import rclpy

            self.caller.close()
            rclpy.try_shutdown(context=self.context)
            self.caller = None

    def reset(self, tries: int = 3) -> Any:
        """``world/reset`` (a new episode), tried again when its reply is lost (a lossy link): a reset is idempotent here."""
        from mep_msgs.srv import Reset

        for i in range(tries):
            try:
                return self.call(Reset, names.WORLD_RESET, timeout=10.0).state
            except ChildDied:
                raise
            except CommunicationError:
                if i == tries - 1:
                    raise
                self.say("  world/reset did not answer; trying again")
        raise AssertionError("unreachable")

    def _stop_running_request(self, timeout: float = 30.0) -> None:
        """Cancel what the skill server still runs for an abandoned call and wait until it is free."""
        from mep_msgs.srv import Cancel, ListSkills

        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if not self.call(ListSkills, names.SKILL_SERVER_LIST, timeout=5.0, resend=1.0).list.busy:
                return
            self.call(Cancel, names.SKILL_SERVER_CANCEL, timeout=5.0)
            self.caller.spin(0.2)
        raise CommunicationError(f"skill_server still busy {timeout:.0f} s after cancel")

    def _call_train(self, steps: int) -> Any:
        """``skill_server/train``; with a robot file's ``minutes`` budget, cancelled when the time is up."""
        from mep_msgs.srv import Cancel, Train
        from mep_ros.client import train_request

        request = train_request(steps, True if self.o.until_learned else None)  # None: the server's parameter
        minutes = self.robot.training.minutes if self.robot else 0.0
        if not minutes:
            return self.call(Train, names.SKILL_SERVER_TRAIN, request, self.o.train_timeout)
        self.caller.wait_for(Train, names.SKILL_SERVER_TRAIN, self.o.ready_timeout)
        fut = self.caller.call_async(Train, names.SKILL_SERVER_TRAIN, request)
        t0 = time.monotonic()
        cancelled = False
        while not self.caller.poll(fut, 0.1):
            self.check_children()
            waited = time.monotonic() - t0
            if not cancelled and waited >= minutes * 60:
                self.call(Cancel, names.SKILL_SERVER_CANCEL, timeout=10.0)
                cancelled = True
            if waited > self.o.train_timeout:
                raise CommunicationError(f"skill_server/train did not answer within {self.o.train_timeout:.0f} s")
        return fut.result()

    def _train(self) -> None:
        from mep_msgs.msg import Reply

        o = self.o
        t0 = time.monotonic()
        for attempt in range(4):
            try:
                res = self._call_train(o.train_steps)
                break
            except ChildDied:
                if attempt == 3 or not o.restart:
                    raise
                self.wait_ready()  # the restarted skill server loaded the last autosaved library
                self._stop_running_request()  # another child died: the server still trains the old call
                self.say("  training again after the restart")
        self.say("")
        minutes = self.robot.training.minutes if self.robot else 0.0
        rep, stop = res.report, res.report.stopped_because  # the server's reason: budget, learned or cancelled
        if res.reply.code == Reply.CANCELLED and minutes and time.monotonic() - t0 >= minutes * 60:
            self.say(f"  training stopped at the robot file's time budget ({minutes:g} min)")
            stop = "time"
        elif res.reply.code != Reply.OK:
            raise MepError(f"training failed: {res.reply.message}")
        self.results["train"] = {"steps": rep.steps, "arms": rep.arms, "skills": len(rep.skills),
                                 "seconds": round(time.monotonic() - t0, 2), "learner_seconds": rep.seconds,
                                 "until_learned": rep.until_learned, "max_steps": rep.budget, "stop": stop}
        self.say(f"  trained {rep.steps} steps in {time.monotonic() - t0:.1f} s: {len(rep.skills)} skills, "
                 f"{rep.arms} arms" + (f" (stopped: {stop})" if rep.until_learned or stop != "budget" else ""))
        state = self.reset()
        self.say(f"  world reset after training (training left it wherever it ended): "
                 f"{len(state.true_features)} of {len(state.values)} features true")

    def _experiment(self) -> int:
        from mep_msgs.srv import Run, SaveLibrary

        o = self.o
        self.results.update({"world": o.world, "seed": o.seed, "train_steps": o.train_steps, "episodes": [],
                             "namespace": self.ns, "domain_id": self.domain, "library": str(self.library)})
        if o.train_steps > 0:
            self._train()
        self.say("  " + report.HEADER)
        wins = 0
        for ep in range(o.episodes):
            for attempt in range(2):
                try:
                    self.reset()
                    res = self.call(Run, names.GOAL_EXECUTOR_RUN, Run.Request(), o.episode_timeout).result
                    break
                except ChildDied:
                    if attempt or not o.restart:
                        raise
                    self.wait_ready()
            row = {"episode": ep, "success": bool(res.success), "steps": int(res.steps),
                   "skill_calls": int(res.attempts), "seconds": round(float(res.seconds), 3),
                   "message": str(res.reply.message), "skills": list(res.skills)}
            wins += row["success"]
            self.results["episodes"].append(row)
            self.say("  " + report.episode_line(row, wins))
        s = report.summary(self.results["episodes"])
        self.results.update(s)
        if o.episodes:
            self.say("  " + report.summary_line(s, o.episodes))
        self.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=30.0, resend=2.0)
        self.results["status"] = "ok"
        return 0

    def _serve(self) -> int:
        """Train (or use the loaded library), then keep the skills up until Ctrl-C."""
        from mep_msgs.srv import ListSkills, SaveLibrary

        o = self.o
        self.results.update({"world": o.world, "seed": o.seed, "namespace": self.ns, "domain_id": self.domain,
                             "library": str(self.library), "mode": "serve"})
        if o.train_steps > 0:
            self._train()
        skills = list(self.call(ListSkills, names.SKILL_SERVER_LIST, timeout=10.0, resend=1.0).list.skills)
        self.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=30.0, resend=2.0)
        ns = self.ns.rstrip("/")
        self.say(f"\nserving {len(skills)} skills of world {o.world} on ROS_DOMAIN_ID={self.domain} "
                 f"(ROS_AUTOMATIC_DISCOVERY_RANGE={o.discovery}); Ctrl-C stops")
        self.say(f"  action  {ns}/{names.SKILL_SERVER_EXECUTE_SKILL}  mep_msgs/action/ExecuteSkill  "
                 "{skill: <name>, budget: <steps>}")
        self.say(f"  action  {ns}/{names.GOAL_EXECUTOR_RUN_GOAL}  mep_msgs/action/RunGoal  "
                 "{goal: [{feature: <f>, value: true}], budget: <steps>}")
        for svc, typ in ((names.SKILL_SERVER_EXECUTE, "Execute"), (names.SKILL_SERVER_LIST, "ListSkills"),
                         (names.SKILL_SERVER_PROPOSE, "Propose"), (names.GOAL_EXECUTOR_RUN, "Run"),
                         (names.WORLD_RESET, "Reset"), (names.WORLD_OBSERVE, "Observe")):
            self.say(f"  service {ns}/{svc}  mep_msgs/srv/{typ}")
        self.say(f"  skills: {', '.join(skills[:12])}{' ...' if len(skills) > 12 else ''}")
        self.results["skills"] = skills
        self.results["status"] = "serving"
        while True:
            self.check_children()
            self.caller.spin(0.5)
