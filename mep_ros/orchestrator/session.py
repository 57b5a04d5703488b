"""One run of the ROS 2 system and its phases: start the nodes (or attach to running ones), wait
until ready, train, evaluate or serve, stop, report.

No launch files. Each node is a separate process (its command line from :mod:`.plan`, run by
:mod:`.supervision`) in an isolated DDS domain, under one namespace (default ``/mep``). The
session waits for readiness with timeouts (:mod:`.link`), trains through ``skill_server/train``,
resets the world (training leaves it wherever it ended), evaluates N episodes (``world/reset``
then ``goal_executor/run``) and prints the table while it works (:mod:`.report`); in serve mode
it keeps the skills up until Ctrl-C instead. Ctrl-C at any point still leaves a finished bag.

Attach mode (``Session(opts, attach=True)``): the nodes run elsewhere, started from
:func:`.plan.node_commands` (the same command lines); the session starts and stops none of them,
waits until they are ready and then trains, evaluates or serves and writes results.json as usual.
``after_training`` / ``after_evaluation`` are hooks ``(session) -> None`` run after those phases:
they may call services (:meth:`Session.call`), make clients on :attr:`Session.node` and add
entries to :attr:`Session.results`.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path
from typing import Any, Callable

from mep_ros.core.errors import ConfigError, MepError

from . import report
from .link import NodeLink
from .options import Options, check_out_dir
from .phases import Phases
from .plan import make_plan
from .supervision import RESTARTABLE, Child, ChildDied, pick_domain_id, sigterm_as_interrupt, tail

#: a hook run after a phase, given the session
Hook = Callable[["Session"], None]

#: the order the nodes are stopped in (the recorder last: it records the others' last messages)
STOP_ORDER = ("goal_executor", "skill_server", "world_sim", "robot_bridge", "robot", "recorder")


class Session(Phases):
    """Runs one session; see the module doc. ``opts`` is read, never changed."""

    def __init__(
        self,
        opts: Options,
        out_stream: Any = None,
        *,
        attach: bool = False,
        after_training: Hook | None = None,
        after_evaluation: Hook | None = None,
    ) -> None:
        if attach and opts.restart:
            raise ConfigError(
                "--restart: an attached session starts no node, so it cannot restart one"
            )
        if attach and opts.library:
            raise ConfigError(
                f"--library {opts.library}: an attached session starts no skill_server; put the "
                "library at the library_path of the skill_server that was started"
            )
        self.options = opts
        self.attach = attach
        self.after_training = after_training
        self.after_evaluation = after_evaluation
        self.out = out_stream or sys.stdout
        self.plan = make_plan(opts)
        self.robot = self.plan.robot
        self.world = self.plan.world
        self.ns = self.plan.namespace
        self.domain = opts.domain_id if opts.domain_id is not None else pick_domain_id()
        self.dir = self.plan.directory
        check_out_dir(self.dir, attach)
        try:
            (self.dir / "logs").mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ConfigError(f"--out {self.dir}: cannot create it: {e.strerror}") from e
        self.bag = self.plan.bag
        self.bags: list[Path] = []  # earlier bags (the recorder died and was restarted)
        self.library = self.plan.library
        if opts.library:
            src = Path(opts.library)
            if not src.is_file():
                raise ConfigError(f"--library {opts.library}: no such file")
            # the server loads it at start and saves into the run
            self.library.write_bytes(src.read_bytes())
        self.env = dict(os.environ)
        self.env["ROS_DOMAIN_ID"] = str(self.domain)
        self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = opts.discovery
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        self.children: dict[str, Child] = {}
        self.failures: list[str] = []
        self.results: dict[str, Any] = {}
        self._output_closed = False
        self.link = NodeLink(
            self.ns,
            opts.ready_timeout,
            self.say,
            getattr(self.out, "isatty", lambda: False)(),
            check=self.check,
            stop_waiting=self._stop_waiting,
        )

    # ------------------------------------------------------------------------------ output
    def say(self, text: str = "", end: str = "\n") -> None:
        """Print progress; a closed output (``mep run | head``) silences it but never stops the
        run's cleanup."""
        if self.options.quiet or self._output_closed:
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

    # ------------------------------------------------------------------------------ the nodes
    def node_commands(self) -> dict[str, list[str]]:
        """The command line of every node this session starts (attached: expects), in start
        order."""
        return self.plan.commands()

    def start(self) -> None:
        """Start every node of :meth:`node_commands` (attached: none, they run elsewhere)."""
        if self.attach:
            return
        for name, cmd in self.node_commands().items():
            c = Child(name, cmd, self.dir / "logs" / f"{name}.log")
            c.start(self.env)
            self.children[name] = c

    def dead(self) -> Child | None:
        return next((c for c in self.children.values() if not c.alive()), None)

    def _stop_waiting(self) -> bool:
        return self.dead() is not None

    def check(self) -> None:
        """Raise :class:`ChildDied` when a node this session started has died (or restart it with
        ``--restart``)."""
        c = self.dead()
        if c is None:
            return
        pid = c.proc.pid if c.proc else "?"
        msg = f"{c.name} (pid {pid}) died: {c.status()}; last log lines:\n{tail(c.log)}"
        if self.options.restart and c.name in RESTARTABLE and c.restarts < 3:
            self.say(f"\n! {msg}\n! restarting {c.name}")
            self.failures.append(msg)
            c.restarts += 1
            # a crashed recorder leaves a bag to recover; record on in a new one
            if c.name == "recorder":
                self.bags.append(self.bag)
                self.bag = self.dir / f"bag_{c.restarts}"
                c.cmd = self.plan.command("recorder", bag=self.bag)
            c.start(self.env)
            raise ChildDied(f"{c.name} restarted")
        raise ChildDied(msg)

    def connect(self) -> None:
        """Open the session's own ROS link (its rclpy context in the run's domain)."""
        self.link.open(self.domain, self.options.discovery)

    def stop(self) -> None:
        """Close the ROS link, then stop the nodes this session started, in :data:`STOP_ORDER`
        (attached: none)."""
        try:
            self.link.close()
        finally:
            for name in [n for n in STOP_ORDER if n in self.children]:
                how = self.children[name].stop()
                self.say(f"  {name}: {how}")

    @property
    def node(self) -> Any:
        """The session's rclpy node, for more clients in a hook (None before :meth:`connect`)."""
        return self.link.node

    def call(
        self,
        srv: Any,
        service: str,
        request: Any = None,
        timeout: float = 10.0,
        resend: float | None = None,
    ) -> Any:
        """Call a mep service; a node's death abandons the wait (ChildDied). ``resend``: see
        ServiceCaller.call."""
        return self.link.call(srv, service, request, timeout, resend)

    # ------------------------------------------------------------------------------ the phases
    def wait_ready(self) -> None:
        """Every node answers (and the recorder records the world topics) within ``ready_timeout``.

        A child that dies and is restarted (``--restart``) meanwhile is waited for again.
        """
        for _ in range(4):
            try:
                return self.link.wait_ready(self.robot is not None, self.options.record)
            except ChildDied as e:
                if not str(e).endswith(" restarted"):
                    raise
        return self.link.wait_ready(self.robot is not None, self.options.record)

    def _fields(self) -> dict[str, Any]:
        """What results.json says about the run before any phase."""
        o = self.options
        if o.serve:
            return {
                "world": self.world,
                "seed": o.seed,
                "namespace": self.ns,
                "domain_id": self.domain,
                "library": str(self.library),
                "mode": "serve",
            }
        return {
            "world": self.world,
            "seed": o.seed,
            "train_steps": o.train_steps,
            "episodes": [],
            "namespace": self.ns,
            "domain_id": self.domain,
            "library": str(self.library),
        }

    # ------------------------------------------------------------------------------ the run
    def run(self) -> int:
        """The whole run: start (or attach), ready, train, evaluate or serve, stop, results.json.
        The exit code: 0 done (serve: stopped by Ctrl-C), 1 an error, 3 a node died, 130
        interrupted."""
        o = self.options
        t_start = time.monotonic()
        what = "serve" if o.serve else "run"
        budget = f"{o.train_steps} training steps" + (
            " at most (until learned)" if o.until_learned else ""
        )
        self.say(
            f"mep {what}: {'robot ' + o.robot if o.robot else 'world ' + o.world}, {budget}"
            + ("" if o.serve else f", {o.episodes} episodes")
            + f", seed {o.seed}"
        )
        self.say(
            f"  output {self.dir}  (ROS_DOMAIN_ID={self.domain}, discovery {o.discovery}, "
            f"namespace {self.ns})"
            + ("  attached to nodes started elsewhere" if self.attach else "")
        )
        code = 0
        interrupted = False
        self.view = None
        # bound before any node starts: a port in use ends the run here (one line, exit 1)
        if o.view:
            self.view = report.LiveView(
                f"mep {what}: {'robot ' + o.robot if o.robot else 'world ' + self.world} (live)",
                [(k, str(v)) for k, v in self._fields().items() if k != "episodes"],
                None if self.robot else o.world,
                o.view_port,
            )
        previous = sigterm_as_interrupt()
        try:
            self.start()
            self.connect()
            if self.view is not None:
                self.view.start(self.node)
                self.say(f"  live view: {self.view.url}  (127.0.0.1 only)")
            self.wait_ready()
            self.results.update(self._fields())
            if o.train_steps > 0:
                self._phase("training")
                self.train()
            if o.serve:
                self._phase("serving")
                self.serve()
            else:
                self._phase("evaluating")
                code = self.evaluate()
        except KeyboardInterrupt:
            interrupted = True
            code = 0 if o.serve else 130
            self.say(
                "\n  interrupted: "
                + (
                    "the nodes started elsewhere keep running"
                    if self.attach
                    else "stopping the nodes (the bag is finished on the way out)"
                )
            )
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
            self._phase("stopping")
            self.stop()
            self._finish(interrupted, code, time.monotonic() - t_start)
            if self.view is not None:
                self.view.close()
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
        return code

    def _phase(self, text: str) -> None:
        if self.view is not None:
            self.view.phase(text)

    def _finish(self, interrupted: bool, code: int, seconds: float) -> None:
        """Complete and write results.json (and results.png), then report.html (which never fails
        the run)."""
        o = self.options
        self.results.setdefault(
            "status", "interrupted" if interrupted else ("ok" if code == 0 else "failed")
        )
        self.results["failures"] = self.failures
        self.results["seconds_total"] = round(seconds, 2)
        self.results["bag"] = str(self.bag) if o.record else None
        if self.bags:
            self.results["bags"] = report.recover_bags(self.bags, self.say) + [str(self.bag)]
        self.results["logs"] = str(self.dir / "logs")
        err = report.write_results(self.results, self.dir, o.plot)
        if err:
            self.say(f"  (no plot: {err})")
        self.say(
            f"results: {self.dir / 'results.json'}"
            + (f"   bag: {self.bag}" if o.record else "")
            + f"   total {self.results['seconds_total']:.1f} s"
        )
        if o.report:
            self.say(report.write_report(self.dir))
