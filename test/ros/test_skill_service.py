"""SkillService in process: the skill server's behaviour over a core world, with no ROS node and no
messages."""

from __future__ import annotations

import subprocess
import sys
import threading

import pytest

from mep_ros.core.errors import (
    BusyError,
    CommunicationError,
    LibraryError,
    MepError,
    UnknownNameError,
)
from mep_ros.core.learner import MepConfig
from mep_ros.core.port import LocalPort
from mep_ros.ros.skill.autosave import AutosavePolicy
from mep_ros.ros.skill.collaborators import FixedParams
from mep_ros.ros.skill.service import SkillService
from mep_ros.ros.skill.values import (
    DEFAULT,
    EXPLORE,
    GREEDY,
    NAME_SHOWN,
    StaticParams,
    event_filter,
)

from ..kit.worlds import chain_world

pytestmark = pytest.mark.timeout(120)


class InProcessPort(LocalPort):
    """A LivePort over an in-process world; ``cut_at`` makes the step after that many fail as a lost
    link would, and the world then stays silent for ``silent`` refreshes."""

    def __init__(self, world, cut_at: int = -1, silent: int = 0) -> None:
        super().__init__(world)
        self.cut_at, self.silent, self.refreshes = cut_at, silent, 0

    def refresh(self) -> int:
        self.refreshes += 1
        if self.cut_at == -2 and self.silent > 0:
            self.silent -= 1
            raise CommunicationError("world/observe did not answer")
        return self.observe()

    def act(self, action: int) -> int:
        if self.steps == self.cut_at:
            self.cut_at = -2  # cut once; silent from now until `silent` refreshes have failed
            raise CommunicationError("world/act did not answer within 0.5 s")
        return super().act(action)


class Recorder:
    """The service's outputs and log, kept for the assertions."""

    def __init__(self) -> None:
        self.events, self.snapshots, self.progress, self.warnings = [], [], [], []

    def event(self, ev, _features) -> None:
        self.events.append(ev)

    def library(self, snapshot, _observations) -> None:
        self.snapshots.append(snapshot)

    def feedback(self, *f) -> None:
        self.progress.append(f)

    def warning(self, text) -> None:
        self.warnings.append(text)

    warn = warning

    def outputs(self) -> dict:
        return {"outputs": self, "log": self}


class Intake:
    """The intake's part: steps others caused, taught to the learner (``learn(agent, limit)``)."""

    def __init__(self, learn) -> None:
        self.learn, self.learned = learn, 0

    def attach(self, interface, port) -> None:
        return None


def service(
    tmp_path=None, port=None, rec=None, config=None, **settings
) -> tuple[SkillService, InProcessPort]:
    port = port or InProcessPort(chain_world())
    if tmp_path is not None:
        settings.setdefault("allowed", [tmp_path])
    s = SkillService(
        config or MepConfig(),
        StaticParams(seed=3, **settings),
        autosave=AutosavePolicy(0.0, 0),
        **(rec.outputs() if rec else {}),
    )
    s.connect(port)
    return s, port


def test_importing_the_service_imports_no_ros_and_no_messages():
    code = (
        "import sys, mep_ros.ros.skill.service; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'mep_msgs', "
        "'mep_msgs_py')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]"


def test_modes_are_the_message_constants():
    from mep_msgs.srv import Execute
    from mep_msgs_py.values import MAX_TEXT

    assert (DEFAULT, GREEDY, EXPLORE) == (
        Execute.Request.DEFAULT,
        Execute.Request.GREEDY,
        Execute.Request.EXPLORE,
    )
    assert NAME_SHOWN == MAX_TEXT


def test_train_then_execute_succeeds_on_an_easy_world():
    rec = Recorder()
    s, port = service(rec=rec)
    r = s.call("train", lambda: s.train(600))
    assert r.steps == 600 == port.steps and not r.cancelled and r.interruptions == 0
    assert rec.snapshots and rec.snapshots[-1]["totals"]["steps"] >= 600
    assert ("train", 600, 600, "") in rec.progress
    port.world.reset(seed=1)
    steps = []
    ex = s.call("execute f2_to_1", lambda: s.execute("f2_to_1", on_step=steps.append))
    assert ex.result.success, ex.result.message
    assert ex.error is None and ex.budget == 12 and 3 <= ex.result.steps <= 12
    assert port.world.state & 0b100  # f2 holds in the world itself
    assert steps and steps[-1].steps_done == ex.result.steps and steps[-1].action == "a2"
    assert rec.progress[-1] == ("execute", ex.result.steps, 12, "f2_to_1: effect reached")
    assert any(
        e["event"] == "skill_executed" for e in rec.events
    )  # executions publish every event kind


def test_a_training_until_learned_stops_before_its_cap_and_says_why_a_fixed_one_spends_its_budget():
    s, port = service()
    r = s.call("train", lambda: s.train(5000, until_learned=True))
    assert r.stop == "learned" and r.until_learned and r.budget == 5000
    assert 0 < r.steps < 5000 and r.steps == port.steps
    r = s.call(
        "train", lambda: s.train(300)
    )  # as before the request had a say: the config decides (a fixed budget)
    assert (r.stop, r.steps, r.budget, r.until_learned) == ("budget", 300, 300, False)
    s2, _ = service(
        config=MepConfig(until_learned=True)
    )  # what the node parameter until_learned sets
    r = s2.call("train", lambda: s2.train(5000))
    assert r.stop == "learned" and r.until_learned and r.steps < 5000
    r = s2.call("train", lambda: s2.train(400, until_learned=False))  # the request overrides it
    assert (r.stop, r.steps, r.until_learned) == ("budget", 400, False)


def test_a_time_budget_stops_training_with_stop_time():
    """Parameter train_seconds (the robot file's minutes): a stop rule of the training itself."""
    port = InProcessPort(chain_world())
    s = SkillService(MepConfig(), StaticParams(seed=3), params=FixedParams(5000, seconds=0.3))
    s.connect(port)
    r = s.call("train", lambda: s.train(10**6))
    assert r.stop == "time" and not r.cancelled and 0 < r.steps == port.steps < 10**6


def test_a_request_while_another_runs_is_refused_and_a_cancel_stops_training_at_a_step():
    s, port = service()
    running = threading.Event()
    out: dict = {}

    def train() -> None:
        out["report"] = s.call(
            "train", lambda: s.train(10**6, on_progress=lambda done, _t: running.set())
        )

    t = threading.Thread(target=train)
    t.start()
    assert running.wait(60), "the training reported no progress"
    with pytest.raises(BusyError, match="busy: train is running"):
        s.call("execute f0_to_1", lambda: s.execute("f0_to_1"))
    assert s.cancel() == "train"
    t.join(60)
    report = out["report"]
    assert report.cancelled and 0 < report.steps < 10**6
    assert report.steps == port.steps  # every step taken is counted: it stopped between two steps
    assert s.cancel() == "" and not s.slot.busy()


def test_an_unknown_skill_is_named_and_the_skills_there_are_listed():
    s, _port = service()
    with pytest.raises(UnknownNameError) as e:
        s.execute("unicorn_to_1")
    text = str(e.value)
    assert (
        text
        == "no skill 'unicorn_to_1' (skill_server/list has the 3 skills: f0_to_1, f1_to_1, f2_to_1)"
    )
    big, _ = service(port=InProcessPort(chain_world(14)))
    with pytest.raises(UnknownNameError, match=r"the 14 skills: f0_to_1, .*, f11_to_1, \.\.\.\)$"):
        big.execute("unicorn_to_1")  # the first twelve
    with pytest.raises(UnknownNameError, match="x" * NAME_SHOWN + "'"):  # a long name is clipped
        s.propose("x" * 10_000)
    with pytest.raises(
        MepError, match=r"mode: got 7, expected 0 \(DEFAULT\), 1 \(GREEDY\) or 2 \(EXPLORE\)"
    ):
        s.execute("f0_to_1", mode=7)


def test_mode_default_follows_greedy_eval_and_propose_changes_nothing():
    s, port = service()
    assert s.greedy(DEFAULT) and s.greedy(GREEDY) and not s.greedy(EXPLORE)
    s.config = MepConfig(greedy_eval=False)
    assert not s.greedy(DEFAULT)
    state, prop = s.propose("f0_to_1", GREEDY)
    assert state == port.world.state and prop.arm == ["a0"] and port.steps == 0


def test_save_then_load_round_trips_the_library(tmp_path):
    lib = tmp_path / "chain.json"
    s, _port = service(tmp_path, library_path=str(lib))
    s.call("train", lambda: s.train(300))
    assert s.save() == lib and lib.exists()
    before = s.agent.snapshot()
    s.call("train", lambda: s.train(200))
    assert s.agent.snapshot()["totals"]["steps"] == 500
    assert s.load() == (str(lib), len(before["skills"]))
    assert s.agent.snapshot() == before  # the saved learner, not the one trained since
    fresh, _ = service(
        tmp_path, library_path=str(lib)
    )  # a server starting with the library loads it
    assert fresh.agent.snapshot() == before
    empty, _ = service(tmp_path)
    assert (
        empty.save() is None and empty.load() is None
    )  # no path: nothing to do (the node answers CONFIG)
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(LibraryError):
        s.load(str(tmp_path / "bad.json"))
    assert s.agent.snapshot() == before  # nothing changes on an error


def test_autosave_when_due_and_a_failure_is_warned_not_raised(tmp_path):
    rec = Recorder()
    port = InProcessPort(chain_world())
    s = SkillService(
        MepConfig(),
        StaticParams(library_path=str(tmp_path / "lib.json"), allowed=[tmp_path]),
        autosave=AutosavePolicy(0.0, 100),
        **rec.outputs(),
    )
    s.connect(port)
    s.call("train", lambda: s.train(250))
    assert (tmp_path / "lib.json").exists() and s.autosave.unsaved < 100
    blocked = tmp_path / "blocked.json"
    failing = SkillService(
        MepConfig(),
        StaticParams(library_path=str(blocked), allowed=[tmp_path]),
        autosave=AutosavePolicy(0.0, 1),
        **rec.outputs(),
    )
    failing.connect(InProcessPort(chain_world()))
    blocked.mkdir()  # a folder where the file should be: every save fails
    failing.call("train", lambda: failing.train(150))
    assert any(w.startswith(f"autosave to {blocked} failed") for w in rec.warnings), rec.warnings


def test_a_training_resumes_after_an_outage_and_reports_it():
    rec = Recorder()
    port = InProcessPort(chain_world(), cut_at=120, silent=3)
    s, _ = service(rec=rec, port=port, outage_timeout=60.0)
    r = s.call("train", lambda: s.train(400))
    assert r.steps == 400 == port.steps and r.interruptions == 1 and not r.cancelled
    messages = [f[3] for f in rec.progress if f[0] == "train" and f[3]]
    assert (
        messages[0].startswith("training step failed: world/act did not answer")
        and "60 s" in messages[0]
    )
    assert messages[1] == "the world answers again: training resumes (280 steps left)"
    assert rec.warnings == [messages[0]]


def test_a_training_whose_world_stays_silent_fails_and_an_execution_is_not_resumed():
    s, port = service(
        port=InProcessPort(chain_world(), cut_at=50, silent=10**9), outage_timeout=0.0
    )
    with pytest.raises(CommunicationError, match="world/act did not answer"):
        s.call("train", lambda: s.train(400))
    assert not s.slot.busy()
    s2, port2 = service(port=InProcessPort(chain_world(), cut_at=0))
    ex = s2.execute("f0_to_1")
    assert (
        isinstance(ex.error, CommunicationError) and not ex.result.success and ex.result.steps == 0
    )
    assert ex.result.message == (
        "f0_to_1: step 1 failed, execution stopped after 0 steps: "
        "world/act did not answer within 0.5 s"
    )


def test_events_during_training_are_filtered_and_others_steps_are_learned_between_requests():
    rec = Recorder()
    learned = []

    def learn(agent, limit):  # the intake's part: steps others caused, taught to the learner
        if not learned:
            agent.observe(0, 0, 1)
            learned.append(limit)
            return 1
        return 0

    port = InProcessPort(chain_world())
    s = SkillService(MepConfig(), StaticParams(), intake=Intake(learn), **rec.outputs())
    s.connect(port)
    s.call("train", lambda: s.train(200))
    assert learned == [20000]  # learned before the request
    kinds = {e["event"] for e in rec.events}
    assert kinds <= {
        "arm_created",
        "arm_refined",
        "arm_retired",
    }  # train_events: no selections or executions
    assert event_filter("all", "events") is None and event_filter(" none ", "events") == frozenset()
    with pytest.raises(MepError, match="parameter train_events: unknown event 'bogus'"):
        event_filter("arm_created,bogus", "train_events")
