"""Who may teach, and nothing lost: a skill server learns others' steps as the world recorded them.

Real processes: a forger publishes on ``world/transitions`` the world's real session and its next
500 seqs before a third party makes 500 real steps (the forged seqs used to pre-empt the real ones:
0 of 500 learned); a flood of 20,000 forged messages beside 5,000 real steps made in bursts.
"""

from __future__ import annotations

import threading
import time

import pytest

from mep_msgs_py import names

from ..conftest import wait_until
from ..kit.calls import skill_list
from .test_bad_input import describe, good_transition, observations, publisher, start_mining

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(400)]


def _real_steps(c, n: int, burst: int = 500) -> int:
    """``n`` world/act calls of a third party, ``burst`` in flight at a time; the steps the world
    made."""
    from mep_msgs.msg import Reply
    from mep_msgs.srv import Act

    assert c.wait_for(Act, names.WORLD_ACT, 30)
    made = 0
    for start in range(0, n, burst):
        futs = [
            c.call_async(
                Act, names.WORLD_ACT, Act.Request(action="get_wood" if k % 2 else "get_stone")
            )
            for k in range(start, min(n, start + burst))
        ]
        end = time.monotonic() + 60
        while not all(f.done() for f in futs) and time.monotonic() < end:
            c.poll(futs[-1], 0.05)
        made += sum(1 for f in futs if f.done() and f.result().reply.code == Reply.OK)
    return made


def test_forged_future_seqs_are_not_learned_and_the_real_steps_are(procs):
    from mep_msgs.msg import Transition
    from mep_msgs.srv import Observe
    from mep_msgs_py.qos import LOSSLESS

    c = start_mining(procs, seed=5)
    desc = describe(c)
    state = c.call(Observe, names.WORLD_OBSERVE, timeout=5).state
    _, pub = publisher(procs, Transition, names.WORLD_TRANSITIONS, LOSSLESS)
    for k in range(
        1, 501
    ):  # in bursts no deeper than the skill server's hint reader (HINTS, 250): each is read
        pub.publish(
            good_transition(desc, session=state.session, seq=int(state.seq) + k, action=k % 3)
        )
        if k % 100 == 0:
            wait_until(lambda k=k: skill_list(c).rejected >= k, 30, what=f"{k} forged seqs counted")
    third = procs.caller()  # a third party acting on the world directly
    assert _real_steps(third, 500, burst=1) == 500
    wait_until(lambda: observations(c) >= 500, 30, what="the 500 real steps learned")
    time.sleep(1.0)  # the absence of more: nothing to wait for (4 housekeeping ticks)
    lst = skill_list(c)
    print(
        f"\nforged 500 future seqs: rejected {lst.rejected}; real steps learned "
        f"{lst.observations}/500"
    )
    assert lst.observations == 500 and lst.rejected == 500 and lst.unrecovered == 0


@pytest.mark.long
def test_a_flood_of_forgeries_beside_real_bursts_loses_nothing_and_teaches_nothing(procs):
    from mep_msgs.msg import Transition
    from mep_msgs.srv import Observe
    from mep_msgs_py.qos import LOSSLESS

    c = start_mining(procs, seed=6)
    desc = describe(c)
    session = c.call(Observe, names.WORLD_OBSERVE, timeout=5).state.session
    _, pub = publisher(procs, Transition, names.WORLD_TRANSITIONS, LOSSLESS)
    done = threading.Event()

    def flood() -> None:
        for k in range(20_000):
            pub.publish(
                good_transition(
                    desc, session=session if k % 2 else "forger", seq=1 + k % 7000, action=k % 5
                )
            )
        done.set()

    th = threading.Thread(target=flood, daemon=True)
    t0 = time.monotonic()
    th.start()
    made = _real_steps(procs.caller(), 5000)
    th.join(120)
    flood_s = time.monotonic() - t0
    assert done.is_set() and made == 5000
    wait_until(lambda: observations(c) >= 5000, 60, what="the 5,000 real steps learned")
    lst = skill_list(c)
    print(
        f"\n20,000 forged messages + 5,000 real steps in {flood_s:.1f} s: learned "
        f"{lst.observations}, "
        f"rejected {lst.rejected}, unrecovered {lst.unrecovered}"
    )
    assert lst.observations == 5000 and lst.unrecovered == 0
