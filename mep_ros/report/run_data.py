"""What a run's report shows, gathered from its folder: results.json (parameters, the evaluation
table), the bag (training over time, each evaluation episode's steps) and library.json (the learned
model graph).

:func:`run_data` returns plain data that :mod:`.page` turns into HTML; the live view (:mod:`.live`)
builds the same shape from the topics while the run goes on. Imports no rclpy: the bag is read with
the project's rosbags reader (:class:`mep_ros.bag.reader.Bag`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mep_ros.core.errors import BagError, ConfigError, MepError

from .messages import step_outcome

#: the keys of results.json shown as the run's parameters, in this order
PARAMETERS = (
    "world",
    "mode",
    "seed",
    "train_steps",
    "namespace",
    "domain_id",
    "status",
    "seconds_total",
)


def read_results(directory: Path) -> dict[str, Any] | None:
    """results.json of a run folder (None when there is none).

    Raises:
        ConfigError: it is not a JSON object.
    """
    path = directory / "results.json"
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ConfigError(f"{path}: not readable as JSON: {str(e)[:120]}") from e
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


def parameters(results: dict[str, Any]) -> list[tuple[str, str]]:
    """The run's parameters and its training row, as (name, value) text pairs."""
    rows = [(k, str(results[k])) for k in PARAMETERS if k in results]
    train = results.get("train") or {}
    for k in ("steps", "max_steps", "until_learned", "stop", "skills", "arms", "seconds"):
        if k in train:
            rows.append((f"training {k}", str(train[k])))
    return rows


def bag_data(bag_path: Path) -> dict[str, Any]:
    """Training over time and the evaluation episodes' steps from a bag.

    Returns ``{"training": [points], "strips": [episodes], "transitions": n}``: a point per training
    feedback or library snapshot (``t`` seconds from the first, ``steps``, ``arms``, and from
    snapshots ``working`` skills and the ``success`` estimate); a strip per goal_executor result,
    its steps in order (``action``, ``outcome``: ok / failed / noop, ``skill``: the skill the goal
    executor called).

    Raises:
        BagError: the bag cannot be opened or decoded.
    """
    from mep_msgs_py import names
    from mep_ros.bag.reader import Bag
    from mep_ros.bag.types import MEP_TOPICS, suffix_of

    from .messages import snapshot_point

    with Bag(bag_path) as b:
        wanted = {
            names.WORLD_DESCRIPTION,
            names.SKILL_SERVER_FEEDBACK,
            names.SKILL_SERVER_LIBRARY,
            names.SKILL_SERVER_EVENTS,
            names.WORLD_TRANSITIONS,
            names.GOAL_EXECUTOR_RESULT,
        }
        topics = {
            c.topic: suffix_of(c.topic)
            for c in b.connections
            if suffix_of(c.topic) in wanted and c.msgtype == MEP_TOPICS[suffix_of(c.topic)]
        }
        desc = None
        feedback, snaps, arm_events, executed, raw_transitions, results = [], [], [], [], [], []
        for topic, msgtype, t, raw in b.messages(list(topics)):
            rel = topics[topic]
            if (
                rel == names.WORLD_TRANSITIONS
            ):  # decoded below, only those of the evaluation (most are training's)
                raw_transitions.append((t, raw, msgtype))
                continue
            m = b.deserialize(raw, msgtype)
            if rel == names.WORLD_DESCRIPTION:
                desc = m
            elif rel == names.SKILL_SERVER_FEEDBACK and m.kind == "train":
                feedback.append((t, int(m.done), int(m.total)))
            elif rel == names.SKILL_SERVER_LIBRARY:
                snaps.append((t, snapshot_point(m)))
            elif rel == names.SKILL_SERVER_EVENTS and m.event in (
                "arm_created",
                "arm_refined",
                "arm_retired",
            ):
                arm_events.append((t, str(m.event)))
            elif rel == names.SKILL_SERVER_EVENTS and m.event == "skill_executed":
                if {kv.key: kv.value for kv in m.data}.get("depth", "0") == "0":
                    executed.append((t, str(m.skill)))
            elif rel == names.GOAL_EXECUTOR_RESULT:
                results.append((t, m))
        after = (
            feedback[-1][0] if feedback else 0
        )  # the evaluation's steps come after the last training feedback
        transitions = [
            (t, b.deserialize(raw, msgtype)) for t, raw, msgtype in raw_transitions if t > after
        ]
        n_transitions = len(raw_transitions)
    effects: dict[int, list[tuple[int, int]]] = {}
    if desc is not None:
        index = {str(f): i for i, f in enumerate(desc.features)}
        for a, act in enumerate(desc.actions):
            effects[a] = [
                (index[str(e.feature)], int(e.value))
                for e in act.effects
                if str(e.feature) in index and int(e.value) in (0, 1)
            ]
    return {
        "training": _training(feedback, snaps, arm_events),
        "strips": _strips(transitions, results, executed, effects),
        "transitions": n_transitions,
    }


def _training(
    feedback: list[tuple[int, int, int]],
    snaps: list[tuple[int, dict[str, Any]]],
    arm_events: list[tuple[int, str]],
) -> list[dict[str, Any]]:
    if not feedback:
        return []
    t0, t_end = feedback[0][0], feedback[-1][0]
    points: list[dict[str, Any]] = []
    arms = 0
    ev = iter(arm_events)
    nxt = next(ev, None)
    for t, done, _total in feedback:
        while nxt is not None and nxt[0] <= t:
            arms += -1 if nxt[1] == "arm_retired" else 1
            nxt = next(ev, None)
        points.append({"t": round((t - t0) / 1e9, 3), "steps": done, "arms": arms})
    for t, snap in snaps:
        if (
            t0 <= t <= t_end + 5e9
        ):  # the snapshots of the training (one may come just after its last feedback)
            done = max((d for tf, d, _ in feedback if tf <= t), default=0)
            points.append({"t": round((t - t0) / 1e9, 3), "steps": done, **snap})
    points.sort(key=lambda p: (p["t"], "working" in p))
    return points


def _strips(
    transitions: list[tuple[int, Any]],
    results: list[tuple[int, Any]],
    executed: list[tuple[int, str]],
    effects: dict[int, list[tuple[int, int]]],
) -> list[dict[str, Any]]:
    strips = []
    prev = 0
    for k, (t_res, res) in enumerate(results):
        window = [m for t, m in transitions if prev < t <= t_res]
        episode = window[-1].episode if window else None
        steps = []
        for t, m in transitions:
            if not prev < t <= t_res or m.episode != episode:
                continue
            skill = next((s for te, s in executed if te >= t), "")
            steps.append(
                {
                    "action": str(m.action),
                    "skill": skill,
                    "outcome": step_outcome(
                        effects.get(int(m.action_index)), list(m.before), list(m.after)
                    ),
                }
            )
        strips.append(
            {
                "episode": k,
                "success": bool(res.success),
                "steps": steps,
                "message": str(res.reply.message),
            }
        )
        prev = t_res
    return strips


def library_graph(
    library: Path, world_name: str | None, goal: list[str] | None = None
) -> dict[str, Any]:
    """The learned model graph of a library file as inline SVG (``svg``), its caption and
    precision/recall; with the world's true conditions overlaid when ``world_name`` is a world that
    loads (a robot's run has none). ``{"error": text}`` when it cannot be drawn (no library, no
    ``dot``)."""
    from mep_ros.core.learner import MepAgent
    from mep_ros.core.learner.library_files import read_library_json
    from mep_ros.core.learner.library_read import interface_from_library
    from mep_ros.core.port import WorldInterface
    from mep_ros.core.world_file import load_world

    from .dot import svg_inline
    from .graph import agent_graph

    if not library.is_file():
        return {"error": f"no library at {library}"}
    try:
        world = None
        if world_name:
            try:
                world = load_world(world_name)
            except MepError:
                world = None
        d = read_library_json(library)
        if world is not None:
            try:
                agent = MepAgent.from_dict(d, WorldInterface.of(world))
            except MepError:
                world = None
        if world is None:
            agent = MepAgent.from_dict(d, interface_from_library(d))
        g = agent_graph(agent, world, goal)
        return {
            "svg": svg_inline(g.source),
            "caption": g.caption,
            "precision": g.precision,
            "recall": g.recall,
            "counts": g.counts(),
            "dot": g.source,
        }
    except MepError as e:
        return {"error": str(e)}


def run_data(directory: str | Path, graph: bool = True) -> dict[str, Any]:
    """Everything :func:`mep_ros.report.page.render_page` shows about the run in ``directory``.

    Raises:
        ConfigError: not a folder, or a folder with neither results.json nor a bag.
        BagError: its bag cannot be read.
    """
    d = Path(directory)
    if not d.is_dir():
        raise ConfigError(f"{str(directory)[:200]}: no such folder")
    results = read_results(d)
    # the bag inside the folder (results.json's path names it; the folder may have moved since)
    names_ = [Path(str(results["bag"])).name] if results and results.get("bag") else []
    bag = next((d / n for n in [*names_, "bag"] if (d / n).exists()), None)
    if (
        bag is None
        and results is None
        and ((d / "metadata.yaml").is_file() or any(d.glob("*.mcap")))
    ):
        bag = d  # a bag folder given on its own: its report without results.json's table
    if results is None and bag is None:
        raise ConfigError(f"{str(directory)[:200]}: no results.json and no bag: not a run folder")
    results = results or {}
    out: dict[str, Any] = {
        "title": f"mep {results.get('mode', 'run')}: world {results.get('world', '?')}",
        "params": parameters(results),
        "results": results,
        "training": [],
        "strips": [],
        "links": [],
        "notes": [],
    }
    if bag is not None:
        try:
            out.update(bag_data(bag))
        except (
            BagError
        ) as e:  # it names the bag; the reader's message may quote a parser's lines: one line here
            raise BagError(" ".join(str(e).split())[:400]) from e
        out["links"].append(("bag", _rel(bag, d)))
    else:
        out["notes"].append(
            "no bag recorded (--no-record): no training timeline and no episode steps"
        )
    library = d / "library.json"
    if bag == d and not library.is_file():
        library = d.parent / "library.json"  # a bag folder inside its run folder
    if library.is_file():
        out["links"].append(("library", _rel(library, d)))
    for name in ("results.json", "results.png"):
        if (d / name).is_file():
            out["links"].append((name, name))
    if graph:
        out["graph"] = library_graph(library, results.get("world"))
    return out


def _rel(path: Path, directory: Path) -> str:
    try:
        return str(path.resolve().relative_to(directory.resolve()))
    except ValueError:
        return str(path)
