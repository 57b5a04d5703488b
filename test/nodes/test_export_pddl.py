"""skill_server/export_pddl: the running system's learned model as PDDL text, read by two parsers
and planned."""

from __future__ import annotations

import pytest

from mep_msgs.msg import Reply
from mep_msgs.srv import Act, ExportPddl
from mep_msgs_py import names
from mep_ros.core.learner import MepAgent, save_library
from mep_ros.core.port import LocalPort
from mep_ros.core.world_file import load_world
from mep_ros.nodes.skill_server import SkillServer
from mep_ros.nodes.world_sim import WorldSim

from ..kit.calls import wait_server

up = pytest.importorskip("unified_planning")
pddl = pytest.importorskip("pddl")
pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def test_export_pddl_service(ros, tmp_path):
    world = load_world("mining")
    world.reset(seed=4)
    port = LocalPort(world)
    agent = MepAgent(port.interface, seed=4)
    agent.train(port, 3000)
    lib = save_library(agent, tmp_path / "mining.json")
    ros.start(WorldSim, world="mining", seed=0, noise=0.0)
    ros.start(
        SkillServer,
        seed=0,
        library_path=str(lib),
        allowed_dirs=str(tmp_path),
        autosave_period=0.0,
        autosave_observations=0,
    )
    c = ros.caller()
    wait_server(c, 30)
    assert (
        c.call(Act, names.WORLD_ACT, Act.Request(action="get_wood")).reply.code == Reply.OK
    )  # wood := 1
    res = c.call(
        ExportPddl, names.SKILL_SERVER_EXPORT_PDDL, ExportPddl.Request(goal="stone_pickaxe=1")
    )
    assert res.reply.code == Reply.OK, res.reply.message
    assert "(:init (wood))" in res.problem  # the world's current state, not its initial one
    assert "(:goal (and (stone_pickaxe)))" in res.problem
    (tmp_path / "domain.pddl").write_text(res.domain)
    (tmp_path / "problem.pddl").write_text(res.problem)
    from unified_planning.environment import Environment
    from unified_planning.io import PDDLReader

    problem = PDDLReader(environment=Environment()).parse_problem(
        str(tmp_path / "domain.pddl"), str(tmp_path / "problem.pddl")
    )
    assert (
        len(problem.actions)
        == len(pddl.parse_domain(str(tmp_path / "domain.pddl")).actions)
        == world.n_actions - len(res.left_out)
    )
    from mep_ros.core.stacks.pddl import learned_model
    from mep_ros.core.stacks.planning import solve

    plan = solve(learned_model(agent.interface, agent.preconditions), 1, {"stone_pickaxe": 1})
    s = 1
    for a in plan.actions:
        s = world.apply(s, a)
    assert world.satisfies(s, {"stone_pickaxe": 1})

    default = c.call(ExportPddl, names.SKILL_SERVER_EXPORT_PDDL, ExportPddl.Request(durative=True))
    assert default.reply.code == Reply.OK and "(:goal (and (necklace)))" in default.problem
    assert ":durative-actions" in default.domain and "(at end" in default.domain
    for goal, part in (
        ("unobtainium=1", "no feature 'unobtainium'"),
        ("wood=2", "expected feature=0|1"),
    ):
        bad = c.call(ExportPddl, names.SKILL_SERVER_EXPORT_PDDL, ExportPddl.Request(goal=goal))
        assert (
            bad.reply.code == Reply.BAD_REQUEST
            and part in bad.reply.message
            and "\n" not in bad.reply.message
        )
        assert bad.domain == "" and bad.problem == ""
