"""Two rclpy processes on two simulated hosts find each other: SUBNET discovery, and LOCALHOST +
ROS_STATIC_PEERS."""

from __future__ import annotations

import subprocess

import pytest

from ...conftest import domain_id
from .conftest import last_json, peer_argv, ros_env
from .netns import our_namespaces

pytestmark = pytest.mark.ros
DOMAIN = domain_id()


def _talk_listen(net, tmp_path, talker_env, listener_env):
    net.spawn("A", peer_argv("talk"), env=talker_env, log=tmp_path / "talk.log")
    listener = net.spawn(
        "B", peer_argv("listen", "20"), env=listener_env, log=tmp_path / "listen.log"
    )
    try:
        listener.wait(timeout=90)
    except subprocess.TimeoutExpired:
        pytest.fail("listener did not finish in 90 s")
    res = last_json(tmp_path / "listen.log")
    print(
        f"\nlistener on {res['host']}: {res['received']} messages, first after {res['discovery_s']}"
    )
    return res


def test_hosts_are_separate_machines(hosts, tmp_path):
    net = hosts(("A", "B"))
    assert net.ping("A", "B", timeout=5)
    p = net.spawn(
        "B",
        ["sh", "-c", "hostname; ls /dev/shm | wc -l; echo $$"],
        stdout=subprocess.PIPE,
        text=True,
    )
    out, _ = p.communicate(timeout=30)
    name, shm, pid = out.split()
    assert (
        name == "B" and shm == "0" and int(pid) == p.pid
    )  # exec'd: the PID we hold is the program's
    # a pulled cable: B's bridge port down, then up again
    net.link("B", up=False)
    assert not net.ping("A", "B", timeout=1)
    net.link("B", up=True)
    assert net.ping("A", "B", timeout=5)


def test_subnet_discovery_across_hosts(hosts, tmp_path):
    net = hosts(("A", "B"))
    env = ros_env(DOMAIN, "SUBNET")
    res = _talk_listen(net, tmp_path, env, env)
    assert res["received"] == 20 and res["host"] == "B" and res["seqs_in_order"]


def test_localhost_range_with_static_peers_across_hosts(hosts, tmp_path):
    net = hosts(("A", "B"))
    res = _talk_listen(
        net,
        tmp_path,
        ros_env(DOMAIN, "LOCALHOST"),
        ros_env(DOMAIN, "LOCALHOST", peers=net.addr("A")),
    )
    assert res["received"] == 20 and res["seqs_in_order"]


def test_localhost_range_without_peers_stays_isolated(hosts, tmp_path):
    net = hosts(("A", "B"))
    env = ros_env(DOMAIN, "LOCALHOST", MEP_PEER_DEADLINE="8")
    res = _talk_listen(net, tmp_path, env, env)
    assert res["received"] == 0


def test_teardown_deletes_the_namespaces_even_when_the_body_fails(tmp_path):
    from .conftest import require
    from .netns import Hosts, root_reason

    require(root_reason())
    with pytest.raises(ZeroDivisionError), Hosts(("A", "B")) as net:
        net.spawn("A", ["sleep", "300"])
        assert len(our_namespaces()) == 3
        1 / 0
    assert our_namespaces() == []
    assert all(p.poll() is not None for p in net.procs)
