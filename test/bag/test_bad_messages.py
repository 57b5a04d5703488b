"""Recordings one bad message cannot spoil, and offline learning as strict as live (real MCAP files,
the real CLI).

The bag is written by :class:`~mep_ros.bag.writer.BagWriter` as the recorder writes it: the world's
record (``world/record``), the topic copies as they came (``world/transitions``) with forged ones
among them, and one 126-byte-class raw ``Transition`` whose ``bool[]`` length field says 2^31 (its
bytes made here).
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import time
from pathlib import Path

import pytest

from ..kit.bags import world_session
from ..kit.procs import MEP

pytestmark = pytest.mark.ros

N = 300


def bad_transition_bytes(msg) -> bytes:
    """The CDR of ``msg`` with the length field of its ``before`` array set to 2^31 (its elements
    left as they are)."""
    from rclpy.serialization import serialize_message

    raw = bytearray(serialize_message(msg))
    n = len(msg.before)
    field = struct.pack("<I", n)
    for i in range(
        4, len(raw) - 4 - n, 4
    ):  # a uint32 n, n bytes of 0/1, padding to 4, the after array's n
        j = i + 4 + n
        j += -(j - 4) % 4  # CDR aligns to the data's start (after the 4-byte encapsulation header)
        if (
            raw[i : i + 4] == field
            and all(b in (0, 1) for b in raw[i + 4 : i + 4 + n])
            and raw[j : j + 4] == field
        ):
            raw[i : i + 4] = struct.pack("<I", 2**31)
            return bytes(raw)
    raise AssertionError("no bool[] length field found")


def forged_bag(path: Path) -> tuple[Path, list, dict]:
    """A bag of N real steps with forged copies and one undecodable message; what was put in it."""
    from rclpy.serialization import serialize_message

    from mep_ros.bag.writer import BagWriter, qos_dict

    iface, desc, real = world_session(N, session="s1")
    w = BagWriter(path)
    for rel, typ in (
        ("world/description", "mep_msgs/msg/WorldDescription"),
        ("world/transitions", "mep_msgs/msg/Transition"),
        ("world/record", "mep_msgs/msg/Transition"),
    ):
        w.add_topic(f"/mep/{rel}", typ, [qos_dict()])
    t = time.time_ns()
    w.write("/mep/world/description", t, serialize_message(desc))
    forged = []
    for k in range(
        1, 51
    ):  # the real session's seqs, other content, published before the real copies
        m = type(real[0])()
        m.__init__(**{f: getattr(real[k - 1], f) for f in real[0].get_fields_and_field_types()})
        m.action_index = (real[k - 1].action_index + 1) % iface.n_actions
        m.action = iface.actions[m.action_index]
        forged.append(m)
    for k in range(50):  # another session, and seqs the world never made
        m = type(real[0])()
        m.__init__(**{f: getattr(real[k], f) for f in real[0].get_fields_and_field_types()})
        if k % 2:
            m.session = "forger"
        else:
            m.seq = 10**6 + k
        forged.append(m)
    i = 1
    for m in forged[:50]:
        w.write("/mep/world/transitions", t + i, serialize_message(m))
        i += 1
    bad = bad_transition_bytes(real[0])
    for k, m in enumerate(real):
        w.write("/mep/world/transitions", t + i, serialize_message(m))
        w.write("/mep/world/record", t + i, serialize_message(m))
        i += 1
        if k == N // 2:
            w.write("/mep/world/transitions", t + i, bad)
            i += 1
    for m in forged[50:]:
        w.write("/mep/world/transitions", t + i, serialize_message(m))
        i += 1
    w.close()
    return path, real, {"forged": len(forged), "bad_index": 50 + N // 2 + 1, "bad_bytes": len(bad)}


def mep(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """The ``mep`` command in a process of its own."""
    return subprocess.run([*MEP, *args], capture_output=True, text=True, timeout=timeout)


def mep_here(capsys, *args: str) -> subprocess.CompletedProcess:
    """The ``mep`` command's main in this process (no interpreter start): its exit code and
    output."""
    from mep_ros.cli import main

    capsys.readouterr()
    code = main(list(args))
    out = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, out.out, out.err)


def test_one_bad_message_and_forgeries_spoil_nothing(tmp_path, capsys):
    """report, learn and recover read past the undecodable message (counted with its topic and
    index); learn takes exactly the world's record: the 100 forged copies are refused, the library
    equals observing the real steps."""
    from mep_ros.core.learner import MepAgent, MepConfig, load_library
    from mep_ros.core.port import WorldInterface
    from mep_ros.core.world_file import load_world
    from mep_ros.ros.world.messages import read_transition

    bag, real, put = forged_bag(tmp_path / "bag")
    rep = mep_here(capsys, "bag", "report", str(bag), "--json", "--png", str(tmp_path / "r.png"))
    assert rep.returncode == 0, rep.stderr
    r = json.loads(rep.stdout)
    assert r["undecodable"]["undecodable"] == 1 and r["undecodable"]["per_topic"] == {
        "/mep/world/transitions": 1
    }
    first = r["undecodable"]["first"][0]
    assert (first["topic"], first["index"], first["bytes"]) == (
        "/mep/world/transitions",
        put["bad_index"],
        put["bad_bytes"],
    )
    assert "2147483648" in first["error"]
    assert r["transitions"] == N + put["forged"]  # every decodable topic copy, as recorded
    ln = r["learnable"]
    assert ln["from_record"] and ln["transitions"] == N and ln["confirmed_copies"] == N
    assert ln["refused"] == put["forged"], ln

    lib = tmp_path / "lib.json"
    p = mep_here(capsys, "bag", "learn", str(bag), "--out", str(lib))
    assert p.returncode == 0, p.stderr
    print(p.stdout)
    assert f"learned from {N} transitions ({put['forged']} refused" in p.stdout
    assert "skipped 1 undecodable message(s): /mep/world/transitions 1" in p.stdout
    iface = WorldInterface.of(load_world("mining"))
    agent = MepAgent(iface, MepConfig(), seed=0)
    for m in real:
        st = read_transition(m, iface)
        agent.observe(st.before, st.action, st.after)
    learned = load_library(str(lib), iface)
    assert learned.snapshot()["totals"] == agent.snapshot()["totals"]

    rec = mep_here(capsys, "bag", "recover", str(bag), "--out", str(tmp_path / "rec"))
    assert rec.returncode == 0, rec.stderr
    assert (
        "1 undecodable left out" in rec.stdout
        and f"left out /mep/world/transitions message {put['bad_index']}" in rec.stdout
    ), rec.stdout
    from mep_ros.bag.cli import learn_from_bag

    r2 = learn_from_bag(str(tmp_path / "rec"), str(tmp_path / "lib2.json"))
    assert (
        r2["undecodable"]["undecodable"] == 0
        and r2["transitions"] == N
        and r2["refused"] == put["forged"]
    )


def test_a_bag_without_the_worlds_record_is_learned_only_when_asked(tmp_path, capsys):
    """Topic copies alone are hints nobody confirmed: refused in one line; --unconfirmed learns
    them, a seq whose copies disagree refused."""
    from rclpy.serialization import serialize_message

    from mep_ros.bag.writer import BagWriter, qos_dict

    _iface, desc, real = world_session(40)
    w = BagWriter(tmp_path / "b")
    w.add_topic("/mep/world/description", "mep_msgs/msg/WorldDescription", [qos_dict()])
    w.add_topic("/mep/world/transitions", "mep_msgs/msg/Transition", [qos_dict()])
    w.write("/mep/world/description", 1, serialize_message(desc))
    for k, m in enumerate(real):
        w.write("/mep/world/transitions", 2 + k, serialize_message(m))
    other = type(real[0])(**{f: getattr(real[5], f) for f in real[0].get_fields_and_field_types()})
    other.after = [not v for v in other.after]
    w.write("/mep/world/transitions", 100, serialize_message(other))
    w.close()
    p = mep_here(capsys, "bag", "learn", str(tmp_path / "b"), "--out", str(tmp_path / "l.json"))
    assert p.returncode == 1 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "no world/record in the bag" in p.stderr and "--unconfirmed" in p.stderr
    p = mep_here(
        capsys,
        "bag",
        "learn",
        str(tmp_path / "b"),
        "--out",
        str(tmp_path / "l.json"),
        "--unconfirmed",
    )
    assert p.returncode == 0, p.stderr
    assert "learned from 39 transitions (2 refused: 2 conflicting)" in p.stdout, p.stdout


def test_a_fifo_named_mcap_is_refused_at_once(tmp_path, capsys):
    """A FIFO named x.mcap in a bag folder (or given itself): every bag command says so in one line,
    exit 1, each within a second (in this process; the one run as a process of its own too)."""
    folder = tmp_path / "bag"
    folder.mkdir()
    os.mkfifo(folder / "x.mcap")
    p = mep("bag", "info", str(folder), timeout=30)
    assert p.returncode == 1 and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert "x.mcap: not a regular file (a FIFO)" in p.stderr
    for command in ("info", "learn", "report", "recover"):
        extra = ["--out", str(tmp_path / "o")] if command in ("learn", "recover") else []
        for target in (folder, folder / "x.mcap"):
            t0 = time.monotonic()
            r = mep_here(capsys, "bag", command, str(target), *extra)
            took = time.monotonic() - t0
            assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1, (
                command,
                r.stderr,
            )
            assert "not a regular file (a FIFO)" in r.stderr and took < 1.0, (
                command,
                r.stderr,
                took,
            )
