"""``mep library show|export`` and ``mep train``: learn, inspect and draw skill libraries."""

from __future__ import annotations

import argparse
import json
import sys

from ..core.errors import ConfigError
from ..core.learner import MepAgent, MepConfig, format_tree, load_library, render, save_library
from ..core.learner.library_files import read_library_json
from ..core.learner.library_read import interface_from_library
from ..core.learner.library_views import format_conditions
from ..core.learner.stopping import parse_budget
from ..core.port import LocalPort, WorldInterface
from ..core.world import parse_goal
from ..core.world_file import load_world


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``mep library`` (show, export) and ``mep train``."""
    p = sub.add_parser(
        "library",
        help="inspect and draw learned skill libraries",
        description="Inspect and draw skill libraries saved by 'mep train' or the skill server.",
    )
    ls = p.add_subparsers(dest="library_command", metavar="<action>")
    ls.required = True
    q = ls.add_parser("show", help="print the library as a tree: skill -> arms -> nested skills")
    q.add_argument("library", help="library file (JSON)")
    q.add_argument(
        "--world",
        help="world name or file to check the library against (default: its own signature)",
    )
    q.add_argument(
        "--state",
        help="state for P: 'initial' (needs --world), or features set to 1, e.g. wood,stick",
    )
    q.add_argument("--skill", help="root skill (default: every skill with arms)")
    q.add_argument("--depth", type=int, default=3, help="nesting depth shown (default 3)")
    q.add_argument(
        "--top", type=int, default=3, help="arms per skill, best first (0 = all; default 3)"
    )
    q.add_argument("--json", action="store_true", help="print the snapshot as JSON instead")
    q.set_defaults(func=cmd_show)
    q = ls.add_parser(
        "export",
        help="draw the learned model (.dot, .png, .svg), or export it as PDDL or a "
        "BehaviorTree.CPP tree",
        description="Draw the learned model as a graph (--out: one node per feature, an edge from "
        "each "
        "literal of a learned condition to the feature its action produces; with --world "
        "the true conditions overlaid; --skill NAME draws that skill's arms instead; see "
        "docs/report.md), write it as PDDL (--pddl DIR: domain.pddl, problem.pddl), or write "
        "a goal as a BehaviorTree.CPP v4 tree of its skills (--bt; see docs/stacks.md).",
    )
    q.add_argument("library", help="library file (JSON)")
    what = q.add_mutually_exclusive_group(required=True)
    what.add_argument("--out", help="output file: .dot, .png or .svg")
    what.add_argument(
        "--pddl",
        metavar="DIR",
        help="write DIR/domain.pddl and DIR/problem.pddl (the learned model)",
    )
    what.add_argument(
        "--bt",
        metavar="FILE",
        help="write the goal as a BehaviorTree.CPP v4 tree with the skill palette",
    )
    q.add_argument(
        "--goal",
        help="goal for --pddl/--bt, e.g. necklace=1,wood=0 (default: the --world's goal); "
        "--out: draw only the goal's features and what their conditions need",
    )
    q.add_argument(
        "--durative", action="store_true", help="--pddl: unit-duration durative actions (PlanSys2)"
    )
    q.add_argument(
        "--names",
        choices=("auto", "pddl", "world"),
        default="auto",
        help="--pddl: 'pddl' = a world imported from PDDL (--world FILE) in its original names: "
        "atoms (on a b), ground action (stack a b) as the action stack-a-b; 'world' = world names "
        "(on_a_b, stack_a_b); 'auto' (default) = pddl where the --world has them, else world",
    )
    q.add_argument(
        "--no-check",
        action="store_true",
        help="--pddl: write without planning first (default: refuse a goal Fast Downward cannot "
        "reach)",
    )
    q.add_argument(
        "--world",
        help="world name or file to check the library against; --out: overlay its true "
        "conditions (learned and true, learned but not true, true but not learned)",
    )
    q.add_argument("--state", help="--skill: state for P (as for show)")
    q.add_argument(
        "--skill",
        help="--out: draw this skill's arms (skill -> arms -> nested skills) instead of the model",
    )
    q.add_argument(
        "--depth",
        type=int,
        default=None,
        help="--out: conditions drawn back from --goal, or without it the deepest feature drawn "
        "(default "
        "all); --skill: nesting depth (default 2)",
    )
    q.add_argument("--top", type=int, default=2, help="--skill: arms per skill (default 2)")
    q.set_defaults(func=cmd_export)

    q = ls.add_parser(
        "compare",
        help="the learned conditions against a world's true ones (precision, recall, exact)",
        description="Per action, the learned and the true condition; in total the literal "
        "precision "
        "and recall over (action, literal) pairs and the count of exactly learned "
        "conditions.",
    )
    q.add_argument("library", help="library JSON file")
    q.add_argument(
        "--world",
        required=True,
        help="the world the library was learned on (name or file: its true conditions are read)",
    )
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.add_argument(
        "--all",
        action="store_true",
        help="list every action (default: the ones not learned exactly)",
    )
    q.set_defaults(func=cmd_compare)

    t = sub.add_parser(
        "train",
        help="train an MEP agent on a world and save its skill library",
        description="Train an MEP agent in process and save its library (JSON).",
    )
    t.add_argument("--world", required=True, help="world name or file")
    t.add_argument(
        "--steps",
        default="5000",
        help="primitive training steps (default 5000); 'auto' or 'auto:CAP' = until learned, at "
        "most CAP "
        "steps (default 5000)",
    )
    t.add_argument(
        "--seed", type=int, default=0, help="seed of the agent and the world (default 0)"
    )
    t.add_argument("--out", required=True, help="library file to write")
    t.add_argument("--config", help="learner config overrides as JSON, e.g. '{\"gamma\": 0.3}'")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(func=cmd_train)


def _agent(args: argparse.Namespace) -> MepAgent:
    if args.world:
        return load_library(args.library, WorldInterface.of(load_world(args.world)))
    d = read_library_json(args.library)
    return MepAgent.from_dict(d, interface_from_library(d))


def _state(agent: MepAgent, text: str | None, world_name: str | None) -> int | None:
    if text is None:
        return None
    if text == "initial":
        if not world_name:
            raise ConfigError("--state initial needs --world")
        return load_world(world_name).initial_state
    s = 0
    for name in (t.strip() for t in text.split(",")):
        if name:
            if name not in agent.interface.features:
                raise ConfigError(
                    f"--state: world {agent.interface.name!r} has no feature {name!r}"
                )
            s |= 1 << agent.interface.features.index(name)
    return s


def cmd_show(args: argparse.Namespace) -> int:
    agent = _agent(args)
    if args.json:
        print(json.dumps(agent.snapshot(), indent=1))
        return 0
    print(
        format_tree(agent, args.skill, _state(agent, args.state, args.world), args.depth, args.top)
    )
    if agent.config.conditions:
        names = None
        if args.skill is not None:  # the conditions of the skill's own primitive actions
            sk = agent.skills[agent.effect_of(args.skill)]
            names = {agent.element_name(st.arm[0]) for st in sk.arms.values() if st.initial}
        print()
        print(format_conditions(agent, names))
    return 0


def _goal(agent: MepAgent, args: argparse.Namespace) -> dict[str, int]:
    if args.goal:
        return parse_goal(args.goal)
    if args.world:
        return dict(load_world(args.world).goal)
    raise ConfigError("--goal is needed (or --world, whose goal is the default)")


def _export_stacks(agent: MepAgent, args: argparse.Namespace) -> int:
    from ..core.stacks.export import export_bt, export_pddl
    from ..core.stacks.pddl import learned_model

    goal = _goal(agent, args)
    if args.pddl:
        state = _state(agent, args.state or ("initial" if args.world else None), args.world) or 0
        model = learned_model(agent.interface, agent.preconditions)
        mapping = load_world(args.world).pddl if args.world else {}
        if args.names == "pddl" or (args.names == "auto" and mapping):
            if not args.world:
                raise ConfigError("--names pddl needs --world (the imported world file)")
            model = model.with_pddl_names(mapping)
        rep = export_pddl(model, state, goal, args.pddl, args.durative, check=not args.no_check)
        left = (
            f", {len(rep.left_out)} left out (condition unknown or no known effect)"
            if rep.left_out
            else ""
        )
        plan = (
            f"; Fast Downward plan: {len(rep.plan.actions)} step(s)" if rep.plan is not None else ""
        )
        named = " in the original PDDL names" if model.pddl_names is not None else ""
        print(
            f"wrote {', '.join(map(str, rep.files))}: {rep.actions} action(s){named}{left}{plan}",
            file=sys.stderr,
        )
        return 0
    palette = [sk.name for sk in agent.skills.values() if sk.arms]
    desc = {
        sk.name: f"{agent.interface.features[sk.effect[0]]} := {sk.effect[1]}; {len(sk.arms)} "
        f"arm(s), "
        f"{sk.successes}/{sk.attempts} successes"
        for sk in agent.skills.values()
        if sk.arms
    }
    out = export_bt(agent.interface.features, goal, palette, args.bt, desc)
    print(
        f"wrote {out}: {len(goal)} goal skill(s), {len(palette)} skill node type(s)",
        file=sys.stderr,
    )
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    agent = _agent(args)
    if args.pddl or args.bt:
        return _export_stacks(agent, args)
    if args.skill is not None:  # the arms view of one skill
        agent.effect_of(args.skill)  # an unknown skill: one line naming it
        depth = 2 if args.depth is None else args.depth
        out = render(
            agent, args.out, args.skill, _state(agent, args.state, args.world), depth, args.top
        )
        print(f"wrote {out}", file=sys.stderr)
        return 0
    from ..report.graph import write_graph

    world = load_world(args.world) if args.world else None
    goal = list(parse_goal(args.goal)) if args.goal else None
    print(write_graph(agent, args.out, world, goal, args.depth), file=sys.stderr)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from ..core.model_compare import compare

    world = load_world(args.world)
    agent = load_library(args.library, WorldInterface.of(world))
    c = compare(agent.conditions(), world)
    if args.json:
        print(json.dumps({"library": args.library, "world": world.name, **c.to_dict()}))
        return 0

    def pct(x: float | None) -> str:
        return "-" if x is None else f"{x:.1%}"

    rows = [a for a in c.actions if args.all or not a.exact]
    if rows:
        width = max(len(a.action) for a in rows)
        print(f"{'action':<{width}}  exact  learned{'':<28} true")
        for a in rows:
            lt = (" and " if a.learned_form == "all" else " or ").join(
                f"{f}=={v}" for f, v in sorted(a.learned)
            )
            learned = {"unknown": "(unknown)", "none": "(none)"}.get(a.learned_form, lt or "(none)")
            print(
                f"{a.action:<{width}}  {'yes' if a.exact else 'no':<5}  {learned:<35} "
                f"{a.true_text or '(none)'}"
            )
    print(
        f"{world.name}: {c.exact} of {len(c.actions)} conditions learned exactly; literal "
        f"precision "
        f"{pct(c.precision)}, recall {pct(c.recall)} ({c.both} literals learned and true)"
    )
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    world = load_world(args.world)
    overrides = {}
    if args.config:
        try:
            overrides = json.loads(args.config)
        except json.JSONDecodeError as e:
            raise ConfigError(f"--config: not JSON: {e}") from e
    steps, until = parse_budget(args.steps, "--steps")
    steps = 5000 if steps is None else steps
    config = MepConfig.from_dict(
        {**MepConfig().to_dict(), "train_steps": steps, "until_learned": until, **overrides}
    )
    world.reset(seed=args.seed)
    port = LocalPort(world)
    agent = MepAgent(port.interface, config, args.seed)
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=steps, unit="step", desc=f"train {world.name}", file=sys.stderr)

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.update(done - bar.n)

    rep = agent.train(port, steps, callback=progress)
    if bar is not None:
        bar.close()
    save_library(agent, args.out)
    print(
        f"wrote {args.out}: {rep.skills} skills, {rep.arms} arms, {rep.steps} steps in "
        f"{rep.seconds:.1f} s "
        f"(stopped: {rep.stop})",
        file=sys.stderr,
    )
    return 0
