"""Tests of the goal loop shared by the learner's pursue and the goal executor node, on hand-made
skill calls."""

from __future__ import annotations

from mep_ros.core.goal_loop import Attempt, GoalRun, pursue_goal

GOAL = [(0, 1), (1, 1)]


def never(run: GoalRun) -> str | None:
    return None


def setting(state: int, lit: tuple[int, int]) -> int:
    f, v = lit
    return (state | (1 << f)) if v else (state & ~(1 << f))


def test_first_unmet_literal_each_round_until_the_goal_holds():
    calls = []

    def attempt(lit, run):
        calls.append((lit, run.attempts, run.steps))
        return Attempt(setting(run.state, lit), 3, True)

    run = pursue_goal(GOAL, 0b10, attempt, stopped=never)
    assert run.stop == "reached" and run.state == 0b11 and run.steps == 3
    assert calls == [((0, 1), 1, 0)]  # f1 held already: only f0's skill, counted before it runs
    assert pursue_goal(GOAL, 0b11, attempt, stopped=never).called == []


def test_limits_stop_the_loop_in_their_order():
    def failing(lit, run):
        return Attempt(run.state, 1, False)

    run = pursue_goal(
        GOAL, 0, failing, stopped=lambda r: "budget" if r.steps >= 5 else None, max_attempts=3
    )
    assert (run.stop, run.attempts, run.steps) == ("attempts", 3, 3)
    run = pursue_goal(
        GOAL, 0, failing, stopped=lambda r: "budget" if r.steps >= 2 else None, max_attempts=3
    )
    assert (run.stop, run.attempts, run.steps) == ("budget", 2, 2)
    assert run.called == [(0, 1), (0, 1)]


def test_idle_calls_in_a_row_end_the_loop_and_a_step_resets_the_count():
    steps = iter([0, 0, 1, 0, 0, 0])

    def attempt(lit, run):
        return Attempt(run.state, next(steps), False)

    run = pursue_goal(GOAL, 0, attempt, stopped=never, max_idle=3)
    assert (run.stop, run.attempts, run.steps) == ("idle", 6, 1)


def test_an_uncounted_attempt_stops_without_counting():
    def busy(lit, run):
        return Attempt(run.state, 0, stop="server", made=False)

    run = pursue_goal(GOAL, 0, busy, stopped=never)
    assert (run.stop, run.state, run.steps, run.attempts, run.called) == ("server", 0, 0, 0, [])


def test_an_attempt_that_says_stop_ends_the_loop_with_its_steps_and_state():
    def cancelled(lit, run):
        return Attempt(0b01, 4, True, stop="cancelled")

    run = pursue_goal(GOAL, 0, cancelled, stopped=never)
    assert (run.stop, run.state, run.steps, run.attempts) == ("cancelled", 0b01, 4, 1)
    assert run.unmet(GOAL) == [(1, 1)]
