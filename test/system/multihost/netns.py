"""Simulated hosts on one machine: network namespaces on a private bridge, as docs/fleet.md
("Simulated hosts") describes them.

Topology: every host ``X`` is a namespace ``<prefix>X`` whose ``eth0`` is one end of a veth; the
other end (``pX``) is a port of ``br0`` in a fourth namespace ``<prefix>BR``. Nothing is created in
the root namespace, so no packet can leave through the machine's own interface. Processes start with
``ip netns exec NS unshare --uts sh -c 'mount --bind SHM_X /dev/shm; hostname X; exec "$@"'`` so
each host has its own hostname and ``/dev/shm`` (a directory ``/dev/shm/<prefix>X`` shared by that
host's processes: Fast DDS's shared memory works within a host, never across) and ``Popen.pid`` is
the program's own PID. Faults: :meth:`Hosts.link` takes a host's bridge port down/up (a pulled
cable), :meth:`Hosts.loss` drops a share of the host's outgoing packets with nftables.

Teardown (``with Hosts(...)`` or :meth:`Hosts.close`) always ends the processes it started, by PID,
and deletes every namespace it created, also when the body raised. Every namespace name starts with
:func:`prefix` (``mepT<pid>_``), so a session-end check can find leftovers.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Self

#: The private /24 the hosts live in (only inside our own bridge namespace; never routed anywhere).
SUBNET = "10.213.7"

_serial = [0]

#: ICMP echo in Python (no ping binary needed; raw sockets need root, as everything here).
_PING = r"""
import socket, struct, sys, time
def csum(b):
    s = sum(struct.unpack("!%dH" % (len(b) // 2), b))
    s = (s >> 16) + (s & 0xffff)
    return ~(s + (s >> 16)) & 0xffff
hdr = struct.pack("!BBHHH", 8, 0, 0, 4242, 1) + b"mep-ping"
pkt = hdr[:2] + struct.pack("!H", csum(hdr)) + hdr[4:]
s = socket.socket(socket.AF_INET, socket.SOCK_RAW, socket.IPPROTO_ICMP)
s.sendto(pkt, (sys.argv[1], 0)); end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < end:
    s.settimeout(max(0.01, end - time.monotonic()))
    try:
        data, (addr, _) = s.recvfrom(2048)
    except OSError:
        break
    if addr == sys.argv[1] and data[20] == 0 and data[24:26] == struct.pack("!H", 4242):
        sys.exit(0)
sys.exit(1)
"""


def prefix(pid: int | None = None) -> str:
    """The name prefix of every namespace this process creates."""
    return f"mepT{os.getpid() if pid is None else pid}_"


def root_reason() -> str | None:
    """Why namespaces cannot be built here (``None`` when they can)."""
    if os.geteuid() != 0:
        return "needs root (ip netns, veth, bridge, tmpfs mounts); CI runs as root"
    for tool in ("ip", "unshare"):
        if shutil.which(tool) is None:
            return f"needs the {tool!r} command"
    return None


def nft_reason() -> str | None:
    """Why packet loss cannot be injected here (``None`` when it can)."""
    return root_reason() or (
        None if shutil.which("nft") else "needs nftables ('apt-get install nftables')"
    )


def our_namespaces(pid: int | None = None) -> list[str]:
    """The namespaces of ``ip netns list`` that this process (or ``pid``) created."""
    out = subprocess.run(
        ["ip", "netns", "list"], capture_output=True, text=True, check=False
    ).stdout
    mine = prefix(pid)
    return [line.split()[0] for line in out.splitlines() if line.strip().startswith(mine)]


def remove_orphans() -> list[str]:
    """Delete the namespaces and host /dev/shm directories of test processes that no longer run
    (killed, e.g. by a timeout or kill -9, before their teardown); the names it deleted."""
    out = subprocess.run(
        ["ip", "netns", "list"], capture_output=True, text=True, check=False
    ).stdout
    names = [line.split()[0] for line in out.splitlines() if line.startswith("mepT")]
    shm = [p for p in Path("/dev/shm").glob("mepT*_*") if p.is_dir()]
    gone = []
    for item in names + [str(p) for p in shm]:
        pid = Path(item).name[len("mepT") :].split("_", 1)[0]
        if not pid.isdigit() or Path(f"/proc/{pid}").exists():
            continue
        if item.startswith("/dev/shm/"):
            shutil.rmtree(item, ignore_errors=True)
        else:
            subprocess.run(
                ["ip", "netns", "del", item], capture_output=True, timeout=30, check=False
            )
        gone.append(item)
    return gone


def _ip(*args: str) -> None:
    r = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30, check=False)
    if r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")


class Hosts:
    """Hosts ``names`` (e.g. A, B, C) on one bridge; ``addr(name)`` is a host's address."""

    def __init__(self, names: Sequence[str] = ("A", "B", "C")) -> None:
        reason = root_reason()
        if reason:
            raise RuntimeError(reason)
        _serial[0] += 1
        self.tag = f"{prefix()}{_serial[0]}"
        self.names = list(names)
        self.bridge = f"{self.tag}BR"
        self.ns = {n: f"{self.tag}{n}" for n in self.names}
        self._addr = {n: f"{SUBNET}.{i + 1}" for i, n in enumerate(self.names)}
        #: each host's /dev/shm: one directory (on the machine's tmpfs) shared by all its processes,
        #: so Fast DDS's shared-memory transport works within a host and never across hosts
        self.shm = {n: f"/dev/shm/{self.tag}{n}" for n in self.names}
        self.procs: list[subprocess.Popen] = []
        self._created: list[str] = []
        self._logs: list[IO[bytes]] = []

    # ------------------------------------------------------------------ build / teardown
    def __enter__(self) -> Self:
        try:
            self._build()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _add_ns(self, name: str) -> None:
        _ip("netns", "add", name)
        self._created.append(name)
        _ip("-n", name, "link", "set", "lo", "up")

    def _build(self) -> None:
        self._add_ns(self.bridge)
        _ip("-n", self.bridge, "link", "add", "br0", "type", "bridge")
        # no IGMP querier on this LAN: multicast (SPDP discovery) must flood
        _ip("-n", self.bridge, "link", "set", "br0", "type", "bridge", "mcast_snooping", "0")
        _ip("-n", self.bridge, "link", "set", "br0", "up")
        for n in self.names:
            os.makedirs(self.shm[n], mode=0o1777)
            os.chmod(self.shm[n], 0o1777)
            ns = self.ns[n]
            self._add_ns(ns)
            _ip(
                "link",
                "add",
                "eth0",
                "netns",
                ns,
                "type",
                "veth",
                "peer",
                "name",
                f"p{n}",
                "netns",
                self.bridge,
            )
            _ip("-n", self.bridge, "link", "set", f"p{n}", "master", "br0")
            _ip("-n", self.bridge, "link", "set", f"p{n}", "up")
            _ip("-n", ns, "addr", "add", f"{self._addr[n]}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")

    def close(self) -> None:
        """End every process started here (SIGTERM, then SIGKILL, by PID) and delete the
        namespaces."""
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 10
        for p in self.procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        for f in self._logs:
            f.close()
        for name in reversed(self._created):
            subprocess.run(
                ["ip", "netns", "del", name], capture_output=True, timeout=30, check=False
            )
        self._created.clear()
        for d in self.shm.values():
            shutil.rmtree(d, ignore_errors=True)

    # ------------------------------------------------------------------ use
    def addr(self, name: str) -> str:
        """The address of host ``name`` on the bridge."""
        return self._addr[name]

    def command(self, name: str, argv: Sequence[str]) -> list[str]:
        """The argv that runs ``argv`` on host ``name``: own hostname and /dev/shm, exec'd (so its
        PID is ours)."""
        script = f'mount --bind {self.shm[name]} /dev/shm && hostname {name} && exec "$@"'
        return [
            "ip",
            "netns",
            "exec",
            self.ns[name],
            "unshare",
            "--uts",
            "sh",
            "-c",
            script,
            "_",
            *argv,
        ]

    def spawn(
        self,
        name: str,
        argv: Sequence[str],
        env: dict[str, str] | None = None,
        log: str | os.PathLike[str] | None = None,
        **kw: object,
    ) -> subprocess.Popen:
        """Start ``argv`` on host ``name``; it is ended at teardown. Output goes to ``log`` if
        given."""
        if log is not None:
            out = open(log, "wb")
            self._logs.append(out)
            kw.setdefault("stdout", out)
            kw.setdefault("stderr", subprocess.STDOUT)
        kw.setdefault("stdin", subprocess.DEVNULL)
        p = subprocess.Popen(self.command(name, argv), env=env, **kw)  # type: ignore[call-overload]
        self.procs.append(p)
        return p

    def run(
        self, name: str, argv: Sequence[str], timeout: float = 60, **kw: object
    ) -> subprocess.CompletedProcess:
        """Run ``argv`` in host ``name``'s network namespace to completion (no own /dev/shm; for
        tools)."""
        return subprocess.run(
            ["ip", "netns", "exec", self.ns[name], *argv],
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
            **kw,
        )  # type: ignore[call-overload]

    def ping(self, src: str, dst: str, timeout: float = 1.0) -> bool:
        """Whether host ``src`` gets an ICMP echo reply from host ``dst`` within ``timeout``
        seconds."""
        r = self.run(
            src, [sys.executable, "-c", _PING, self.addr(dst), str(timeout)], timeout=timeout + 30
        )
        return r.returncode == 0

    def link(self, name: str, up: bool) -> None:
        """Take host ``name``'s bridge port down (a pulled cable) or up again."""
        _ip("-n", self.bridge, "link", "set", f"p{name}", "up" if up else "down")

    def loss(self, name: str, percent: int) -> None:
        """Drop ``percent`` % of host ``name``'s outgoing packets at random (nftables; 0 removes the
        rule)."""
        reason = nft_reason()
        if reason:
            raise RuntimeError(reason)
        self.run(name, ["nft", "delete", "table", "inet", "meploss"])
        if percent <= 0:
            return
        rules = (
            "table inet meploss {\n chain out {\n  type filter hook output priority 0; policy "
            "accept;\n"
            f'  oifname "eth0" numgen random mod 100 < {int(percent)} drop\n }}\n}}\n'
        )
        r = subprocess.run(
            ["ip", "netns", "exec", self.ns[name], "nft", "-f", "-"],
            input=rules,
            text=True,
            capture_output=True,
            timeout=30,
            check=False,
        )
        if r.returncode != 0:
            raise RuntimeError(f"nft in {name}: {r.stderr.strip()}")
