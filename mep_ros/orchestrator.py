"""The orchestrator behind ``mep run``: start the four nodes, train, evaluate, record, stop, report.

No launch files. Each node is a separate process (``sys.executable -m mep_ros.nodes.<name>``)
in its own session, in an isolated DDS domain (``ROS_DOMAIN_ID`` of its own,
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless told otherwise), under one namespace
(default ``/mep``). The orchestrator waits for readiness with timeouts, calls
``skill_server/train``, evaluates N episodes (``world/reset`` then ``goal_executor/run``),
prints a results table while it works, writes ``results.json``, ``results.png``, the logs and
the bag under ``runs/<timestamp>/``, and stops everything (SIGINT, then SIGTERM, then SIGKILL
after timeouts; the recorder last so the bag holds everything). A child that dies is named
with its exit status and last log lines and the run exits non-zero, unless ``--restart`` lets
it restart skill_server and recorder. Ctrl-C at any point still leaves a finished bag.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from mep_msgs_py import names
from mep_ros.core.errors import CommunicationError, ConfigError, MepError

NODES = ("recorder", "world_sim", "skill_server", "goal_executor")
RESTARTABLE = ("skill_server", "recorder")


class ChildDied(MepError):
    """A node process exited while the run needed it."""


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


#: The highest DDS domain. RTPS (Fast DDS defaults) puts a participant on UDP ports
#: 7400 + 250 * domain + d (d = 0, 1, 10 or 11) + 2 * participant_id, at most 65535: domain 232 still has
#: room for participant ids 0..62 (7400 + 58000 + 11 + 124 = 65535; a run has about 6), 233 has none.
#: On Linux, domains 102..214 reach into the ephemeral port range (32768-60999 by default), where another
#: program's outgoing port can occasionally clash; ROS 2 recommends 0..101, but every id up to 232 works.
MAX_DOMAIN_ID = 232


def pick_domain_id() -> int:
    """The run's DDS domain: ``$ROS_DOMAIN_ID`` when set (honoured for every id 0..232), else ``10 + pid % 90``.

    Raises:
        ConfigError: ``ROS_DOMAIN_ID`` is set but not an integer 0..232; it is never silently replaced.
    """
    env = os.environ.get("ROS_DOMAIN_ID", "")
    if not env:
        return 10 + os.getpid() % 90
    if not (env.isascii() and env.isdigit()) or int(env) > MAX_DOMAIN_ID:
        raise ConfigError(f"ROS_DOMAIN_ID={env!r}: expected an integer 0..{MAX_DOMAIN_ID} "
                          f"(a higher domain's DDS ports would exceed 65535); unset it or use --domain-id")
    return int(env)


def config_file(node: str) -> Path | None:
    """The packaged ``config/<node>.yaml`` (source checkout, pip or colcon install)."""
    from mep_ros.core.world_file import data_dirs

    for d in data_dirs("config"):
        p = d / f"{node}.yaml"
        if p.is_file():
            return p
    return None


def tail(path: Path, lines: int = 15) -> str:
    """The last ``lines`` lines of a log file."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            f.seek(max(0, size - 16384))
            text = f.read().decode("utf-8", "replace")
    except OSError:
        return "(no log)"
    return "\n".join(text.splitlines()[-lines:])


@dataclass
class Child:
    """One node process."""

    name: str
    cmd: list[str]
    log: Path
    proc: subprocess.Popen | None = None
    restarts: int = 0
    _fh: Any = None

    def start(self, env: dict[str, str]) -> None:
        self._fh = open(self.log, "ab")
        self._fh.write(f"\n=== start {time.strftime('%H:%M:%S')}: {' '.join(self.cmd)}\n".encode())
        self._fh.flush()
        self.proc = subprocess.Popen(self.cmd, env=env, stdout=self._fh, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def status(self) -> str:
        rc = self.proc.returncode if self.proc else None
        if rc is None:
            return "running"
        if rc < 0:
            try:
                return f"killed by signal {signal.Signals(-rc).name}"
            except ValueError:
                return f"killed by signal {-rc}"
        return f"exit code {rc}"

    def stop(self, sigint_timeout: float = 8.0, sigterm_timeout: float = 4.0) -> str:
        """SIGINT, then SIGTERM, then SIGKILL (each after a timeout). Returns how it ended."""
        p = self.proc
        how = "not started"
        if p is not None:
            how = "already exited"
            for sig, wait in ((signal.SIGINT, sigint_timeout), (signal.SIGTERM, sigterm_timeout),
                              (signal.SIGKILL, 5.0)):
                if p.poll() is not None:
                    break
                try:
                    p.send_signal(sig)
                except ProcessLookupError:
                    break
                try:
                    p.wait(timeout=wait)
                    how = f"stopped by {sig.name}"
                except subprocess.TimeoutExpired:
                    how = f"did not stop on {sig.name}"
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        return how


@dataclass
class Options:
    """What ``mep run`` was asked to do."""

    world: str = "mining"
    train_steps: int = 5000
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


class Orchestrator:
    """Runs one experiment; see the module doc."""

    def __init__(self, opts: Options, out_stream: Any = None) -> None:
        self.o = opts
        self.out = out_stream or sys.stdout
        if opts.train_steps < 0 or opts.episodes < 0:
            raise ConfigError("--train-steps and --episodes must be >= 0")
        from mep_ros.core.world_file import load_world

        load_world(opts.world)  # fail fast with the loader's message, before starting anything
        ns = opts.namespace if opts.namespace.startswith("/") else "/" + opts.namespace
        if not all(t and (t[0].isalpha() or t[0] == "_") and t.replace("_", "a").isalnum()
                   for t in ns.strip("/").split("/")):
            raise ConfigError(f"--namespace {opts.namespace!r} is not a valid ROS namespace")
        self.ns = ns.rstrip("/") or "/"
        stamp = time.strftime("%Y%m%d_%H%M%S")
        self.dir = Path(opts.out) if opts.out else Path("runs") / stamp
        if self.dir.exists() and any(self.dir.iterdir()):
            raise ConfigError(f"--out {self.dir}: exists and is not empty")
        self.dir.mkdir(parents=True, exist_ok=True)
        (self.dir / "logs").mkdir(exist_ok=True)
        self.bag = self.dir / "bag"
        self.library = self.dir / "library.json"
        self.domain = opts.domain_id if opts.domain_id is not None else pick_domain_id()
        self.env = dict(os.environ)
        self.env["ROS_DOMAIN_ID"] = str(self.domain)
        self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = opts.discovery
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        self.children: dict[str, Child] = {}
        self.caller: Any = None
        self.feedback: dict[str, Any] = {}
        self.failures: list[str] = []
        self.results: dict[str, Any] = {}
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
        cmd = [sys.executable, "-m", f"mep_ros.nodes.{name}", "--ros-args", "-r", f"__ns:={self.ns}"]
        cfg = config_file(name)
        if cfg is not None:
            cmd += ["--params-file", str(cfg)]
        p: list[str] = []
        if name == "world_sim":
            p += [f"world:={self.o.world}", f"seed:={self.o.seed}"]
        elif name == "skill_server":
            p += [f"seed:={self.o.seed}", f"train_steps:={self.o.train_steps}", f"library_path:={self.library}"]
            p += [f"allowed_dirs:={self.dir.resolve()}"]
        elif name == "goal_executor":
            if self.o.goal:
                p += [f"goal:={self.o.goal}"]
            if self.o.max_steps:
                p += [f"max_steps:={self.o.max_steps}"]
        elif name == "recorder":
            p += [f"bag_path:={self.bag}"]
            p += [f"allowed_dirs:={self.dir.resolve()}"]
        for extra in self.o.params:  # node:name:=value
            node, _, rest = extra.partition(":")
            if node == name and rest:
                p.append(rest)
        for item in p:
            cmd += ["-p", item]
        return cmd

    def start_children(self) -> None:
        for name in NODES:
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
                self.bag = self.dir / f"bag_{c.restarts}"
                c.cmd = self._cmd("recorder")
            c.start(self.env)
            raise ChildDied(f"{c.name} restarted")
        raise ChildDied(msg)

    def stop_children(self) -> None:
        order = [n for n in ("goal_executor", "skill_server", "world_sim", "recorder") if n in self.children]
        for name in order:
            how = self.children[name].stop()
            if not self.o.quiet:
                self.say(f"  {name}: {how}")

    # ------------------------------------------------------------------------------ ROS side
    def _init_ros(self) -> None:
        os.environ["ROS_DOMAIN_ID"] = str(self.domain)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = self.o.discovery
        import rclpy
        from std_msgs.msg import String

        from rclpy.signals import SignalHandlerOptions

        from mep_msgs_py.qos import EVENTS, LATCHED
        from mep_ros.client import ServiceCaller

        self.context = rclpy.Context()
        # Python's own SIGINT handling (KeyboardInterrupt), so Ctrl-C stops the nodes in order
        rclpy.init(context=self.context, args=[], signal_handler_options=SignalHandlerOptions.NO)
        self.caller = ServiceCaller(context=self.context, name="mep_orchestrator", namespace=self.ns)
        self.caller.node.create_subscription(String, names.SKILL_SERVER_FEEDBACK, self._on_feedback, EVENTS)
        self.caller.node.create_subscription(String, "recorder/status", self._on_recorder, LATCHED)
        self.recorder_topics: list[str] = []

    def _on_feedback(self, msg: Any) -> None:
        from mep_msgs_py.messages import Feedback, decode

        try:
            fb = decode(msg.data, Feedback)
        except MepError:
            return
        if fb.kind == "train" and fb.total:
            pct = 100 * fb.done // fb.total
            line = f"  training: {fb.done:>6}/{fb.total} steps ({pct:3d} %)"
            if getattr(self.out, "isatty", lambda: False)():
                self.say("\r" + line, end="")  # one line, rewritten in place
            elif pct // 20 > getattr(self, "_train_pct_said", -1):
                self._train_pct_said = pct // 20  # a log file gets a line every 20 %
                self.say(line)

    def _on_recorder(self, msg: Any) -> None:
        from mep_msgs_py.messages import Reply, decode

        try:
            r = decode(msg.data, Reply)
        except MepError:
            return
        self.recorder_topics = list(r.data.get("topics", []))

    def _stop_waiting(self) -> bool:
        return self.dead() is not None

    def call(self, service: str, expected: Any, timeout: float) -> tuple[bool, Any]:
        """Call a mep service; a child death abandons the wait (ChildDied)."""
        try:
            return self.caller.call_json(service, expected, timeout=timeout, discovery_timeout=self.o.ready_timeout,
                                         cancel=self._stop_waiting)
        except CommunicationError:
            self.check_children()
            raise

    def wait_ready(self) -> None:
        """Every node answers (or the recorder records the world topics) within ``ready_timeout``."""
        from mep_msgs_py.messages import SkillList

        t0 = time.monotonic()
        end = t0 + self.o.ready_timeout
        for svc in (names.WORLD_DESCRIBE, names.SKILL_SERVER_LIST, names.GOAL_EXECUTOR_RUN):
            while not self.caller.wait_for(svc, 0.5):
                self.check_children()
                if time.monotonic() > end:
                    raise CommunicationError(f"{self.ns}/{svc} not available after {self.o.ready_timeout:.0f} s")
        while True:  # the skill server has connected to the world (and loaded its library)
            try:
                ok, msg = self.call(names.SKILL_SERVER_LIST, SkillList, 5.0)
            except CommunicationError:
                msg = None
            if isinstance(msg, SkillList) and msg.world:
                break
            self.check_children()
            if time.monotonic() > end:
                raise CommunicationError("skill_server did not connect to the world in time")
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
        self.say(f"mep run: world {o.world}, {o.train_steps} training steps, {o.episodes} episodes, seed {o.seed}")
        self.say(f"  output {self.dir}  (ROS_DOMAIN_ID={self.domain}, discovery {o.discovery}, namespace {self.ns})")
        code = 0
        interrupted = False
        try:
            self.start_children()
            self._init_ros()
            self.wait_ready()
            code = self._experiment()
        except KeyboardInterrupt:
            interrupted = True
            code = 130
            self.say("\n  interrupted: stopping the nodes (the bag is finished on the way out)")
        except ChildDied as e:
            code = 3
            self.say(f"\nmep run: error: {e}")
            self.failures.append(str(e))
        except MepError as e:
            code = 1
            self.say(f"\nmep run: error: {e}")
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
            self.results["logs"] = str(self.dir / "logs")
            self._write_results()
            self.say(f"results: {self.dir / 'results.json'}" + (f"   bag: {self.bag}" if o.record else "")
                     + f"   total {self.results['seconds_total']:.1f} s")
        return code

    def _shutdown_ros(self) -> None:
        if self.caller is not None:
            import rclpy

            self.caller.close()
            rclpy.try_shutdown(context=self.context)
            self.caller = None

    def _stop_running_request(self, timeout: float = 30.0) -> None:
        """Cancel what the skill server still runs for an abandoned call and wait until it is free."""
        from mep_msgs_py.messages import SkillList

        end = time.monotonic() + timeout
        while time.monotonic() < end:
            ok, msg = self.call(names.SKILL_SERVER_LIST, SkillList, 5.0)
            if isinstance(msg, SkillList) and not msg.busy:
                return
            self.call(names.SKILL_SERVER_CANCEL, None, 5.0)
            self.caller.spin(0.2)
        raise CommunicationError(f"skill_server still busy {timeout:.0f} s after cancel")

    def _experiment(self) -> int:
        from mep_msgs_py.messages import GoalResult, TrainReport

        o = self.o
        self.results.update({"world": o.world, "seed": o.seed, "train_steps": o.train_steps, "episodes": [],
                             "namespace": self.ns, "domain_id": self.domain, "library": str(self.library)})
        if o.train_steps > 0:
            t0 = time.monotonic()
            for attempt in range(4):
                try:
                    ok, rep = self.call(names.SKILL_SERVER_TRAIN, TrainReport, o.train_timeout)
                    break
                except ChildDied:
                    if attempt == 3 or not o.restart:
                        raise
                    self.wait_ready()  # the restarted skill server loaded the last autosaved library
                    self._stop_running_request()  # another child died: the server still trains the old call
                    self.say("  training again after the restart")
            self.say("")
            if not isinstance(rep, TrainReport):
                raise MepError(f"training failed: {getattr(rep, 'message', rep)}")
            self.results["train"] = {"steps": rep.steps, "arms": rep.arms, "skills": len(rep.skills),
                                     "seconds": round(time.monotonic() - t0, 2), "learner_seconds": rep.seconds}
            self.say(f"  trained {rep.steps} steps in {time.monotonic() - t0:.1f} s: {len(rep.skills)} skills, "
                     f"{rep.arms} arms")
        self.say(f"  {'ep':>3} {'success':>7} {'steps':>5} {'calls':>5} {'seconds':>7}  message")
        wins = 0
        for ep in range(o.episodes):
            for attempt in range(2):
                try:
                    self.call(names.WORLD_RESET, None, 10.0)
                    ok, res = self.call(names.GOAL_EXECUTOR_RUN, GoalResult, o.episode_timeout)
                    break
                except ChildDied:
                    if attempt or not o.restart:
                        raise
                    self.wait_ready()
            if isinstance(res, GoalResult):
                row = {"episode": ep, "success": res.success, "steps": res.steps, "skill_calls": res.attempts,
                       "seconds": round(res.seconds, 3), "message": res.message, "skills": list(res.skills)}
            else:
                row = {"episode": ep, "success": False, "steps": 0, "skill_calls": 0, "seconds": 0.0,
                       "message": getattr(res, "message", str(res))}
            wins += bool(row["success"])
            self.results["episodes"].append(row)
            self.say(f"  {ep:>3} {'yes' if row['success'] else 'no':>7} {row['steps']:>5} {row['skill_calls']:>5} "
                     f"{row['seconds']:>7.2f}  {row['message'][:60]}   [{wins}/{ep + 1}]")
        n = o.episodes
        lo, hi = wilson(wins, n)
        steps = [r["steps"] for r in self.results["episodes"] if r["success"]]
        self.results["success_rate"] = wins / n if n else None
        self.results["success_ci95"] = [round(lo, 3), round(hi, 3)]
        self.results["mean_steps_success"] = (sum(steps) / len(steps)) if steps else None
        if n:
            self.say(f"  success {wins}/{n} = {wins / n:.0%} (95 % CI {lo:.0%}-{hi:.0%})"
                     + (f", mean steps when successful {sum(steps) / len(steps):.1f}" if steps else ""))
        self.caller.call_json(names.SKILL_SERVER_SAVE, None, timeout=30.0)
        self.results["status"] = "ok"
        return 0

    def _write_results(self) -> None:
        path = self.dir / "results.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(self.results, indent=2, default=str), encoding="utf-8")
        os.replace(tmp, path)
        if self.o.plot and self.results.get("episodes"):
            try:
                plot_results(self.results, self.dir / "results.png")
            except Exception as e:  # noqa: BLE001 - a plot must not fail the run
                self.say(f"  (no plot: {e})")


def plot_results(results: dict[str, Any], path: Path) -> None:
    """Steps per episode (green = success) and the running success rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eps = results["episodes"]
    x = [r["episode"] for r in eps]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.bar(x, [r["steps"] for r in eps], color=["tab:green" if r["success"] else "tab:red" for r in eps])
    ax.set_xlabel("evaluation episode")
    ax.set_ylabel("primitive steps")
    ax2 = ax.twinx()
    wins = 0
    rate = []
    for i, r in enumerate(eps):
        wins += bool(r["success"])
        rate.append(wins / (i + 1))
    ax2.plot(x, rate, color="black", marker="o", label="success rate so far")
    ax2.set_ylim(0, 1.05)
    ax2.set_ylabel("success rate")
    ax.set_title(f"mep run: {results.get('world')} ({results.get('train_steps')} training steps)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def out_dir(value: str) -> str:
    """``--out``: a directory that is empty or can be created (checked by creating and removing a probe in it).

    Raises:
        argparse.ArgumentTypeError: naming the path and the reason (argparse prints it on one line, exit 2).
    """
    if not value:
        return value  # the default, runs/<timestamp>
    path = Path(value)
    try:
        if path.exists():
            if not path.is_dir():
                raise argparse.ArgumentTypeError(f"{value}: exists and is not a directory")
            if any(path.iterdir()):
                raise argparse.ArgumentTypeError(f"{value}: exists and is not empty")
        parent = path
        while not parent.exists():  # the nearest existing folder, where the first new one would be created
            parent = parent.parent
        if not parent.is_dir():
            raise argparse.ArgumentTypeError(f"{value}: {parent} is not a directory")
    except OSError as e:
        raise argparse.ArgumentTypeError(f"{value}: cannot use it: {e.strerror}") from None
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".mep-out-probe-", dir=parent))
    except OSError as e:
        raise argparse.ArgumentTypeError(f"{value}: cannot create a directory in {parent}: {e.strerror}") from None
    return value


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``mep run`` / ``scripts/orchestrate.py``."""
    p.add_argument("--world", default="mining", help="built-in world or world file (default mining)")
    p.add_argument("--train-steps", type=int, default=5000, help="primitive steps of training (default 5000)")
    p.add_argument("--episodes", type=int, default=10, help="evaluation episodes (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of world noise and learner (default 0)")
    p.add_argument("--namespace", default=names.DEFAULT_NAMESPACE, help="ROS namespace (default /mep)")
    p.add_argument("--out", type=out_dir, help="output directory, new or empty (default runs/<timestamp>)")
    p.add_argument("--no-record", action="store_true", help="do not start the recorder")
    p.add_argument("--restart", action="store_true", help="restart skill_server/recorder when they die")
    p.add_argument("--goal", default="", help="goal feature=0|1[,...] (default: the world's test goal)")
    p.add_argument("--max-steps", type=int, default=0, help="step budget per episode (default: episode length)")
    p.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 10 + pid %% 90)")
    p.add_argument("--subnet", action="store_true", help="let DDS discover beyond this machine (default LOCALHOST)")
    p.add_argument("--ready-timeout", type=float, default=60.0, help="seconds to wait for the nodes (default 60)")
    p.add_argument("-p", "--param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                   help="extra node parameter, e.g. skill_server:gamma:=0.3 (repeatable)")
    p.add_argument("--no-plot", action="store_true", help="skip results.png")


def options_from_args(a: argparse.Namespace) -> Options:
    if a.domain_id is not None and not 0 <= a.domain_id <= MAX_DOMAIN_ID:
        raise ConfigError(f"--domain-id {a.domain_id}: expected 0..{MAX_DOMAIN_ID}")
    return Options(world=a.world, train_steps=a.train_steps, episodes=a.episodes, seed=a.seed,
                   namespace=a.namespace, out=a.out, record=not a.no_record, restart=a.restart, goal=a.goal,
                   max_steps=a.max_steps, domain_id=a.domain_id, discovery="SUBNET" if a.subnet else "LOCALHOST",
                   ready_timeout=a.ready_timeout, params=list(a.param), plot=not a.no_plot)


def main(argv: Sequence[str] | None = None) -> int:
    """``scripts/orchestrate.py`` entry point."""
    p = argparse.ArgumentParser(prog="orchestrate", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    a = p.parse_args(argv)
    try:
        return Orchestrator(options_from_args(a)).run()
    except MepError as e:
        print(f"orchestrate: error: {e}", file=sys.stderr)
        return 1
