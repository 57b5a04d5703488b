"""What a run reports: the rows of results.json (training, episodes), the lines it prints,
results.json and results.png."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable

from mep_msgs_py import names
from mep_ros.core.errors import MepError
from mep_ros.core.safe_files import atomic_write
from mep_ros.experiment.table import wilson_interval


def train_row(rep: Any, seconds: float, stop: str) -> dict[str, Any]:
    """``results["train"]`` from a ``skill_server/train`` report: steps, arms, skills, seconds, why
    it stopped (``stop``: the server's reason, or ``time`` when the robot file's minutes ran
    out)."""
    return {
        "steps": rep.steps,
        "arms": rep.arms,
        "skills": len(rep.skills),
        "seconds": round(seconds, 2),
        "learner_seconds": rep.seconds,
        "until_learned": bool(rep.until_learned),
        "max_steps": int(rep.budget),
        "stop": stop,
    }


def train_line(row: dict[str, Any]) -> str:
    """``  trained 300 steps in 2.1 s: 12 skills, 40 arms`` (and why it stopped, when until learned
    or early)."""
    return (
        f"  trained {row['steps']} steps in {row['seconds']:.1f} s: {row['skills']} skills, "
        f"{row['arms']} arms"
        + (f" (stopped: {row['stop']})" if row["until_learned"] or row["stop"] != "budget" else "")
    )


def episode_row(episode: int, res: Any) -> dict[str, Any]:
    """One row of ``results["episodes"]`` from a ``goal_executor/run`` result."""
    return {
        "episode": episode,
        "success": bool(res.success),
        "steps": int(res.steps),
        "skill_calls": int(res.attempts),
        "seconds": round(float(res.seconds), 3),
        "message": str(res.reply.message),
        "skills": list(res.skills),
    }


def summary(episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate, its 95 % Wilson interval and the mean steps of the successful episodes."""
    n = len(episodes)
    wins = sum(bool(r["success"]) for r in episodes)
    lo, hi = wilson_interval(wins, n)
    steps = [r["steps"] for r in episodes if r["success"]]
    return {
        "successes": wins,
        "success_rate": wins / n if n else None,
        "success_ci95": [round(lo, 3), round(hi, 3)],
        "mean_steps_success": (sum(steps) / len(steps)) if steps else None,
    }


def summary_line(s: dict[str, Any], n: int) -> str:
    """``success 9/10 = 90% (95 % CI 60%-98%), mean steps when successful 18.1``."""
    lo, hi = s["success_ci95"]
    line = f"success {s['successes']}/{n} = {s['successes'] / n:.0%} (95 % CI {lo:.0%}-{hi:.0%})"
    if s["mean_steps_success"] is not None:
        line += f", mean steps when successful {s['mean_steps_success']:.1f}"
    return line


HEADER = f"{'ep':>3} {'success':>7} {'steps':>5} {'calls':>5} {'seconds':>7}  message"


def episode_line(row: dict[str, Any], wins: int) -> str:
    return (
        f"{row['episode']:>3} {'yes' if row['success'] else 'no':>7} {row['steps']:>5} "
        f"{row['skill_calls']:>5} {row['seconds']:>7.2f}  {row['message'][:60]}   "
        f"[{wins}/{row['episode'] + 1}]"
    )


def serve_lines(namespace: str, skills: list[str]) -> list[str]:
    """What ``mep serve`` prints about the actions and services a task stack calls, and the
    skills."""
    ns = namespace.rstrip("/")
    lines = [
        f"  action  {ns}/{names.SKILL_SERVER_EXECUTE_SKILL}  mep_msgs/action/ExecuteSkill  "
        "{skill: <name>, budget: <steps>}",
        f"  action  {ns}/{names.GOAL_EXECUTOR_RUN_GOAL}  mep_msgs/action/RunGoal  "
        "{goal: [{feature: <f>, value: true}], budget: <steps>}",
    ]
    for svc, typ in (
        (names.SKILL_SERVER_EXECUTE, "Execute"),
        (names.SKILL_SERVER_LIST, "ListSkills"),
        (names.SKILL_SERVER_PROPOSE, "Propose"),
        (names.GOAL_EXECUTOR_RUN, "Run"),
        (names.WORLD_RESET, "Reset"),
        (names.WORLD_OBSERVE, "Observe"),
    ):
        lines.append(f"  service {ns}/{svc}  mep_msgs/srv/{typ}")
    return lines + [f"  skills: {', '.join(skills[:12])}{' ...' if len(skills) > 12 else ''}"]


def recover_bags(bags: list[Path], say: Callable[[str], None]) -> list[str]:
    """The bags of recorders that died: each recovered into a finished bag (``<bag>_recovered``)
    when it can be.

    A restarted recorder records the world's transitions from the oldest its ``world/history`` holds
    (``fill_from_oldest``), so the bags together hold every step; ``mep bag learn`` drops the
    overlap.
    """
    from mep_ros.bag.recover import recover

    out = []
    for bag in bags:
        try:
            out.append(recover(bag).out)
            say(f"  recovered the bag of the recorder that died: {out[-1]}")
        except MepError as e:
            say(f"  could not recover {bag}: {e}")
            out.append(str(bag))
    return out


def write_results(results: dict[str, Any], directory: Path, plot: bool = True) -> str | None:
    """Write results.json atomically (and results.png); the plot error, if any."""
    atomic_write(directory / "results.json", json.dumps(results, indent=2, default=str))
    if plot and results.get("episodes"):
        try:
            plot_results(results, directory / "results.png")
        except Exception as e:  # a plot must not fail the run
            return str(e)
    return None


def plot_results(results: dict[str, Any], path: Path) -> None:
    """Steps per episode (green = success) and the running success rate."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eps = results["episodes"]
    x = [r["episode"] for r in eps]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.bar(
        x,
        [r["steps"] for r in eps],
        color=["tab:green" if r["success"] else "tab:red" for r in eps],
    )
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


def write_report(directory: Path) -> str:
    """Write ``directory/report.html`` (:mod:`mep_ros.report`) and return the line to print. Never
    raises: a run is never failed by its report (a bag it cannot read, no ``dot``: the line says
    so)."""
    try:
        from mep_ros.report.page import write_page
        from mep_ros.report.run_data import run_data

        data = run_data(directory)
        out = write_page(data, directory / "report.html")
        g = data.get("graph") or {}
        return f"report: {out}" + (
            f"  (model graph not drawn: {g['error'][:120]})" if "error" in g else ""
        )
    except Exception as e:  # the report must not fail the run
        return f"  (no report.html: {type(e).__name__}: {str(e)[:200]})"


class LiveView:
    """The live view of one run (``--view``): its state, fed from the session's node, served on
    127.0.0.1.

    Made before the nodes start, so a port that cannot be bound ends the run at once (ConfigError
    naming it).
    """

    def __init__(
        self, title: str, params: list[tuple[str, str]], world: str | None, port: int
    ) -> None:
        from mep_ros.report.live import LiveServer, LiveState

        w = None
        if world:
            from mep_ros.core.world_file import load_world

            try:
                w = load_world(world)
            except MepError:
                w = None
        self.state = LiveState(title, params, w)
        self.server = LiveServer(self.state, port)
        self.subscriptions: list[Any] = []
        self.steps: list[Any] = []
        self.node: Any = None

    @property
    def url(self) -> str:
        return self.server.url

    def start(self, node: Any) -> None:
        """Subscribe ``node`` (the session's rclpy node) to the topics and start serving."""
        from mep_ros.report.live import subscribe

        self.node = node
        self.subscriptions = subscribe(node, self.state)
        self.server.start()

    def phase(self, text: str) -> None:
        """The run's phase (training, evaluating, serving, stopping); after training, the episodes'
        steps too."""
        from mep_ros.report.live import subscribe

        self.state.set_phase(text)
        if text in ("evaluating", "serving") and self.node is not None and not self.steps:
            self.steps = subscribe(self.node, self.state, steps=True)

    def close(self) -> None:
        self.server.close()
