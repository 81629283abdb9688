"""The Ray back end listens on 127.0.0.1 only, unless it is given a cluster's address."""

from __future__ import annotations

import os
import sys
import types
from pathlib import Path

import pytest

from learner.evaluate import RayEvaluator
from learner.tasks import TaskSpec

TASK = TaskSpec("abstract", {"function": 1, "noise": 0.0})


def _listening(pids: set[int]) -> set[str]:
    """Local addresses of the TCP sockets these processes listen on (from /proc)."""
    inodes = set()
    for pid in pids:
        try:
            for fd in Path(f"/proc/{pid}/fd").iterdir():
                target = os.readlink(fd)
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
        except OSError:
            continue
    out = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            f = line.split()
            if f[3] == "0A" and f[9] in inodes:  # 0A: LISTEN
                addr = f[1].split(":")[0]
                if len(addr) == 8:
                    ip = ".".join(str(int(addr[i:i + 2], 16)) for i in (6, 4, 2, 0))
                else:  # IPv6, or an IPv4-mapped one: keep the last word for ::ffff:a.b.c.d
                    words = [addr[i:i + 8] for i in range(0, 32, 8)]
                    ip = "::ffff:" + ".".join(str(int(words[3][i:i + 2], 16)) for i in (6, 4, 2, 0)) \
                        if words[:2] == ["0" * 8] * 2 and words[2] == "FFFF0000" else addr
                out.add(ip)
    return out


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads /proc")
def test_a_local_ray_runtime_listens_on_loopback_only(monkeypatch):
    ray = pytest.importorskip("ray")
    if ray.is_initialized():
        pytest.skip("a Ray runtime is already running in this process")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    with RayEvaluator(TASK, robots=1) as ev:
        node = ray._private.worker._global_node
        pids = {p.process.pid for infos in node.all_processes.values() for p in infos} | {os.getpid()}
        assert ev.evaluate([{f"x{j:02d}": 0.0 for j in range(12)}], 0)[0].score
        listening = _listening(pids)
        assert node.node_ip_address == "127.0.0.1"
    assert listening and listening <= {"127.0.0.1", "::ffff:127.0.0.1"}, listening
    assert os.environ.get("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER") is None


def test_an_address_joins_that_cluster_and_no_address_starts_on_loopback(monkeypatch):
    calls = []

    class FakeRay(types.ModuleType):
        def is_initialized(self):
            return False

        def init(self, **kw):
            calls.append((kw, os.environ.get("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER")))

        def remote(self, **kw):
            return lambda cls: types.SimpleNamespace(remote=lambda *a: object())

        def kill(self, actor):
            pass

        def shutdown(self):
            pass

    monkeypatch.setitem(sys.modules, "ray", FakeRay("ray"))
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    RayEvaluator(TASK, robots=2).close()
    RayEvaluator(TASK, robots=2, address="10.0.0.5:6379").close()
    monkeypatch.setenv("RAY_ADDRESS", "ray://head:10001")
    RayEvaluator(TASK, robots=2).close()
    assert calls[0][0]["num_cpus"] == 2 and "address" not in calls[0][0] and calls[0][1] == "0"
    assert calls[1][0]["address"] == "10.0.0.5:6379" and "num_cpus" not in calls[1][0] and calls[1][1] is None
    assert calls[2][0]["address"] == "ray://head:10001"
    assert os.environ.get("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER") is None
