"""Train until learned never stops while the learned model plans no way to the goal from where
episodes start."""

from __future__ import annotations

from mep_ros.core.learner import MepAgent, MepConfig
from mep_ros.core.port import LocalPort, WorldInterface
from mep_ros.core.world_file import world_from_dict

# 'seal' (the goal) consumes 'wax', so before it ever works its condition is presumed (wax == 1); it
# really needs 'key', which no action sets: it never works, and the model is never learned
LOCKED = {
    "name": "locked",
    "features": ["wax", "key", "seal", "lamp"],
    "actions": [
        {"name": "melt", "effects": {"wax": 1}},
        {"name": "light", "effects": {"lamp": 1}, "condition": "wax == 1"},
        {"name": "dim", "effects": {"lamp": 0}},
        {"name": "seal_it", "effects": {"seal": 1, "wax": 0}, "condition": "key == 1 and wax == 1"},
    ],
    "noise": {"model": "none"},
    "episode_length": 10,
    "goal": {"seal": 1},
}


def test_until_learned_waits_for_the_goal_producer_to_work() -> None:
    w = world_from_dict(LOCKED)
    agent = MepAgent(WorldInterface.of(w), MepConfig(until_learned=True, stable_steps=25), seed=0)
    report = agent.train(LocalPort(w.copy()), steps=800)
    assert report.stop == "budget" and report.steps == 800, report
    cond = {c["action"]: c for c in agent.conditions()}["seal_it"]
    assert cond["successes"] == 0 and cond["failures"] > 0
