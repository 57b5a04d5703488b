"""``mep worlds ...``: list, show, check, stats, plan and generate worlds."""

from __future__ import annotations

import argparse
import json
import sys

from ..core.errors import ConfigError
from ..core.generator import DEEP_DEFAULTS, deep_world_dict, random_world_dict
from ..core.oracle import shortest_plan
from ..core.pddl_worlds import ACTION_PREDICATES, EPISODE_FACTOR, import_world
from ..core.stats import structure_stats
from ..core.world import parse_goal
from ..core.world_file import builtin_worlds, dump_world, load_world, world_from_dict


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``mep worlds`` and its sub-commands."""
    p = sub.add_parser(
        "worlds",
        help="inspect, validate and generate world files",
        description="Inspect, validate and generate world files (YAML).",
    )
    ws = p.add_subparsers(dest="worlds_command", metavar="<action>")
    ws.required = True

    q = ws.add_parser("list", help="list the built-in worlds")
    q.set_defaults(func=cmd_list)

    q = ws.add_parser("show", help="print a world: features, actions, conditions, goal")
    q.add_argument("world", help="built-in world name or path to a world file")
    q.add_argument("--yaml", action="store_true", help="print the normalised world file instead")
    q.set_defaults(func=cmd_show)

    q = ws.add_parser("check", help="validate a world file (exit 1 with the error)")
    q.add_argument("file", help="path to a world file (or a built-in name)")
    q.set_defaults(func=cmd_check)

    q = ws.add_parser("stats", help="structure statistics (seed paper Table 1)")
    q.add_argument("world", help="built-in world name or path to a world file")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=cmd_stats)

    q = ws.add_parser("plan", help="the oracle's shortest plan (knows the hidden conditions)")
    q.add_argument("world", help="built-in world name or path to a world file")
    q.add_argument(
        "--goal", help="goal as feature=value[,feature=value] (default: the world's test goal)"
    )
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=cmd_plan)

    q = ws.add_parser(
        "generate",
        help="write a seeded generated world (deep layered by default; --nodes: the "
        "Random world's procedure)",
    )
    q.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    q.add_argument(
        "--nodes",
        type=int,
        help="the published Random procedure with this many nodes (goals 1-5 steps)",
    )
    q.add_argument(
        "--lam",
        type=float,
        default=2.0,
        help="with --nodes: Poisson rate of parents per node (default 2)",
    )
    d = DEEP_DEFAULTS
    q.add_argument(
        "--depth",
        type=int,
        default=d["depth"],
        help=f"deep: layers above the raw materials; longest required chain = depth + 1 (default "
        f"{d['depth']})",
    )
    q.add_argument(
        "--width",
        type=int,
        default=d["width"],
        help=f"deep: features per layer (default {d['width']})",
    )
    q.add_argument(
        "--and-share",
        type=float,
        default=d["and_share"],
        help=f"deep: share of AND conditions, the rest OR (default {d['and_share']})",
    )
    q.add_argument(
        "--max-parents",
        type=int,
        default=d["max_parents"],
        help=f"deep: most literals per condition (default {d['max_parents']})",
    )
    q.add_argument(
        "--consume",
        type=float,
        default=d["consume"],
        help=f"deep: chance an AND action uses up one ingredient (default {d['consume']})",
    )
    q.add_argument(
        "--irrelevant",
        type=int,
        default=d["irrelevant"],
        help=f"deep: features the goal never needs (default {d['irrelevant']})",
    )
    q.add_argument(
        "--noise",
        type=float,
        default=d["noise"],
        help=f"deep: single-flip noise (default {d['noise']})",
    )
    q.add_argument(
        "--min-plan",
        type=int,
        default=d["min_plan"],
        help=f"deep: shortest oracle plan accepted (default {d['min_plan']})",
    )
    q.add_argument(
        "--max-plan",
        type=int,
        default=d["max_plan"],
        help=f"deep: longest oracle plan accepted (default {d['max_plan']})",
    )
    q.add_argument("--out", help="write to this file instead of stdout")
    q.set_defaults(func=cmd_generate)

    q = ws.add_parser(
        "import",
        help="a world file from a PDDL domain and problem (grounded)",
        description="Ground a PDDL problem into a world file: STRIPS with typing, negative "
        "preconditions, equality, constants, disjunctive and quantified preconditions. "
        "Refused with one line (nothing written): conditional effects, numeric fluents, "
        "derived predicates, probabilistic effects, disjunctive goals, a goal no plan "
        "reaches. See docs/pddl.md.",
    )
    q.add_argument("domain", help="the PDDL domain file")
    q.add_argument("problem", help="the PDDL problem file")
    q.add_argument("--out", help="write the world file here (default: print it)")
    q.add_argument("--name", help="the world's name (default: DOMAIN_PROBLEM)")
    q.add_argument(
        "--noise",
        default="none",
        help="none (default), P (single_flip with probability P), or MODEL:P",
    )
    q.add_argument(
        "--episode-factor",
        type=float,
        default=EPISODE_FACTOR,
        help=f"episode length = this times the shortest plan, at least 10 (default "
        f"{EPISODE_FACTOR:g})",
    )
    q.add_argument(
        "--action-predicates",
        choices=ACTION_PREDICATES,
        default="auto",
        help="PDDLGym's action predicates (named in a '; (:actions ...)' comment of the domain) "
        "hold "
        "for every typed grounding: auto (when the comment is there, default), pddlgym, none",
    )
    q.set_defaults(func=cmd_import)


def cmd_list(args: argparse.Namespace) -> int:
    for name, path in sorted(builtin_worlds().items()):
        w = load_world(path)
        goal = ",".join(f"{f}={v}" for f, v in w.goal)
        print(
            f"{name:<12} {w.n_features:>4} features  episode {w.episode_length:>4}  goal "
            f"{goal:<24} {path}"
        )
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    w = load_world(args.world)
    if args.yaml:
        sys.stdout.write(dump_world(w))
        return 0
    print(f"world {w.name} ({w.source})")
    if w.description:
        print(f"  {w.description}")
    print(f"  features ({w.n_features}): {', '.join(w.features)}")
    print(f"  initial state: {w.describe_state(w.initial_state)}")
    print(f"  noise: {w.noise.model} p={w.noise.p}   episode length: {w.episode_length}")
    print(f"  goal: {', '.join(f'{f}={v}' for f, v in w.goal)}")
    if w.curriculum:
        print(
            "  curriculum: " + " -> ".join(",".join(f"{f}={v}" for f, v in g) for g in w.curriculum)
        )
    print(f"  actions ({w.n_actions}):")
    width = max(len(a.name) for a in w.actions)
    for a in w.actions:
        print(f"    {a.name:<{width}}  effect: {a.effect}   condition (hidden): {a.condition}")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    w = load_world(args.file)
    print(f"{w.source}: ok: world {w.name!r}, {w.n_features} features, {w.n_actions} actions")
    return 0


def cmd_stats(args: argparse.Namespace) -> int:
    s = structure_stats(load_world(args.world))
    if args.json:
        d = s.to_dict()
        print(
            json.dumps(
                {
                    k: d[k]
                    for k in (
                        "name",
                        "nodes",
                        "actions",
                        "edges_per_node_mean",
                        "edges_per_node_std",
                        "state_space",
                    )
                }
            )
        )
        return 0
    print(
        f"{s.name}: {s.nodes} nodes, {s.actions} actions, edges per node "
        f"{s.edges_per_node_mean:.2f} ± {s.edges_per_node_std:.2f}, state space "
        f"{float(s.state_space):.3g}"
    )
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    w = load_world(args.world)
    goal = parse_goal(args.goal) if args.goal else dict(w.goal)
    for f in goal:
        w.feature_id(f)
    plan = shortest_plan(w, w.initial_state, goal)
    names = [w.actions[a].name for a in plan]
    if args.json:
        print(json.dumps({"world": w.name, "goal": goal, "length": len(plan), "actions": names}))
        return 0
    print(
        f"{w.name}: shortest plan to {', '.join(f'{f}={v}' for f, v in goal.items())}: "
        f"{len(plan)} actions"
    )
    for i, n in enumerate(names, 1):
        print(f"  {i:>3}. {n}")
    return 0


def cmd_generate(args: argparse.Namespace) -> int:
    if args.nodes is not None:
        d = random_world_dict(args.nodes, args.seed, args.lam)
        w = world_from_dict(d, "<generated>")
        n = len(shortest_plan(w, w.initial_state, dict(w.goal)))
        what = f"{args.nodes} nodes"
    else:
        d, n = deep_world_dict(
            args.seed,
            depth=args.depth,
            width=args.width,
            and_share=args.and_share,
            max_parents=args.max_parents,
            consume=args.consume,
            irrelevant=args.irrelevant,
            noise=args.noise,
            min_plan=args.min_plan,
            max_plan=args.max_plan,
        )
        w = world_from_dict(d, "<generated>")
        what = f"{w.n_features} features, depth {args.depth}"
    text = dump_world(w)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            f.write(text)
        print(
            f"wrote {args.out}: world {d['name']!r}, {what}; oracle plan {n} steps", file=sys.stderr
        )
    else:
        sys.stdout.write(text)
        print(f"world {d['name']!r}, {what}; oracle plan {n} steps", file=sys.stderr)
    return 0


def _noise(text: str) -> dict:
    """``none``, ``P`` or ``MODEL:P`` -> a world file's noise mapping."""
    if text == "none":
        return {"model": "none"}
    model, _, p = text.rpartition(":")
    try:
        return {"model": model or "single_flip", "p": float(p)}
    except ValueError:
        raise ConfigError(
            f"--noise: expected none, P or MODEL:P (e.g. 0.05, independent_flip:0.01), "
            f"got {text[:60]!r}"
        ) from None


def cmd_import(args: argparse.Namespace) -> int:
    import time

    t0 = time.perf_counter()
    data = import_world(
        args.domain,
        args.problem,
        noise=_noise(args.noise),
        episode_factor=args.episode_factor,
        action_predicates=args.action_predicates,
        name=args.name,
    )
    w = world_from_dict(data, args.problem)  # the file as written must load
    text = dump_world(w)
    what = (
        f"world {w.name!r}: {w.n_features} features, {w.n_actions} actions, goal of {len(w.goal)} "
        f"literal(s), "
        f"episode {w.episode_length} ({time.perf_counter() - t0:.2f} s)"
    )
    if args.out:
        from pathlib import Path

        out = Path(args.out)
        if out.is_dir():
            raise ConfigError(f"--out {args.out}: is a folder; give the world file's path")
        out.parent.mkdir(parents=True, exist_ok=True)  # as mep experiment --out does
        out.write_text(text, encoding="utf-8")
        print(f"wrote {args.out}: {what}", file=sys.stderr)
    else:
        sys.stdout.write(text)
        print(what, file=sys.stderr)
    return 0
