"""Emulated hosts on one machine: Linux network namespaces joined by veth links to one bridge.

Each host is a network namespace with one interface (``10.231.0.<n>/24``) whose other end
sits on a bridge in a hub namespace; :meth:`HostLab.cut` and :meth:`HostLab.restore` take a
host's link down and up (``ip link set ... down``), as a pulled cable would. Start a node on
a host with :meth:`HostLab.prefix` as its launch prefix (``ip netns exec <ns>``), and run
Fast DDS over UDP only (``run_system(..., discovery_range='SUBNET', udp_only=True)``): the
namespaces share the machine's ``/dev/shm``, and shared-memory transport would carry the
data past a cut link.

Needs root (or CAP_NET_ADMIN) and the ``ip`` tool; :func:`unavailable` says why not.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import uuid
from collections.abc import Sequence

__all__ = ['HostLab', 'unavailable']

SUBNET = '10.231.0'


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    result = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=20)
    if check and result.returncode != 0:
        raise RuntimeError(f'ip {" ".join(args)}: {result.stderr.strip() or "exit code " + str(result.returncode)}')
    return result


def unavailable() -> str | None:
    """Why network namespaces cannot be used here, or ``None`` if they can (tries one)."""
    if shutil.which('ip') is None:
        return 'the ip tool (iproute2) is not installed'
    if hasattr(os, 'geteuid') and os.geteuid() != 0:
        return 'creating network namespaces needs root'
    probe = f'hsprobe{uuid.uuid4().hex[:6]}'
    made = _ip('netns', 'add', probe, check=False)
    if made.returncode != 0:
        return f'ip netns add failed: {made.stderr.strip()}'
    try:
        link = _ip('-n', probe, 'link', 'add', 'p0', 'type', 'veth', 'peer', 'name', 'p1', check=False)
        if link.returncode != 0:
            return f'veth links cannot be created: {link.stderr.strip()}'
        bridge = _ip('-n', probe, 'link', 'add', 'b0', 'type', 'bridge', check=False)
        if bridge.returncode != 0:
            return f'bridges cannot be created: {bridge.stderr.strip()}'
    finally:
        _ip('netns', 'del', probe, check=False)
    return None


class HostLab:
    """Hosts ``names`` as network namespaces on one bridge; a context manager that removes them all."""

    def __init__(self, names: Sequence[str]) -> None:
        if len(set(names)) != len(names) or not names:
            raise ValueError('host names must be distinct and at least one')
        if len(names) > 250:
            raise ValueError('at most 250 hosts')
        self.tag = f'hs{uuid.uuid4().hex[:6]}'
        self.hub = f'{self.tag}hub'
        self.names = list(names)
        self.namespaces = {name: f'{self.tag}h{n}' for n, name in enumerate(self.names)}
        self.addresses = {name: f'{SUBNET}.{n + 1}' for n, name in enumerate(self.names)}
        self._made: list[str] = []

    def _hub_end(self, host: str) -> str:
        return f'{self.tag}b{self.names.index(host)}'

    def up(self) -> HostLab:
        try:
            self._add(self.hub)
            _ip('-n', self.hub, 'link', 'add', 'br0', 'type', 'bridge')
            _ip('-n', self.hub, 'link', 'set', 'br0', 'up')
            for host in self.names:
                ns, dev, peer = self.namespaces[host], 'eth0', self._hub_end(host)
                self._add(ns)
                _ip('-n', ns, 'link', 'add', dev, 'type', 'veth', 'peer', 'name', peer, 'netns', self.hub)
                _ip('-n', ns, 'link', 'set', 'lo', 'up')
                _ip('-n', ns, 'addr', 'add', f'{self.addresses[host]}/24', 'dev', dev)
                _ip('-n', ns, 'link', 'set', dev, 'up', 'multicast', 'on')
                _ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev)  # DDS discovery is multicast
                _ip('-n', self.hub, 'link', 'set', peer, 'master', 'br0')
                _ip('-n', self.hub, 'link', 'set', peer, 'up')
        except BaseException:
            self.down()
            raise
        return self

    def _add(self, ns: str) -> None:
        _ip('netns', 'add', ns)
        self._made.append(ns)

    def down(self) -> None:
        """Remove every namespace made (their interfaces go with them)."""
        for ns in reversed(self._made):
            _ip('netns', 'del', ns, check=False)
        self._made.clear()

    def prefix(self, host: str) -> list[str]:
        """Launch prefix that runs a command on ``host`` (``ip netns exec`` keeps the process id)."""
        return ['ip', 'netns', 'exec', self.namespaces[host]]

    def cut(self, host: str) -> None:
        """Take ``host``'s link down (at the bridge end)."""
        _ip('-n', self.hub, 'link', 'set', self._hub_end(host), 'down')

    def restore(self, host: str) -> None:
        _ip('-n', self.hub, 'link', 'set', self._hub_end(host), 'up')

    def __enter__(self) -> HostLab:
        return self.up()

    def __exit__(self, *exc: object) -> None:
        self.down()
