"""A Ray cluster of several nodes on this machine, for tests and the bench: ``ray start --head`` and one
``ray start --address`` per further node, each with its own ports and temp dir, all under one fresh folder in
``/tmp``; stopped (every process it started, by id) on the way out, on failure too.

>>> with local_ray_cluster(nodes=2) as address:            # doctest: +SKIP
...     run_sweep(cfg, out, executor="ray", address=address)
"""
from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Iterator

from neurodob.errors import InputError
from neurodob.experiments.parallel import THREAD_VARS
from neurodob.experiments.sweep.config import ExecutorUnavailable

STARTED = "Ray runtime started"        # what `ray start` prints once its node is up
WORKER_PORTS_PER_NODE = 32             # ports for the node's worker processes (one each, while it lives)
STOP_TIMEOUT_S = 30.0                  # a node drains, then stops its processes; killed past this


def ray_executable() -> str:
    """The ``ray`` command beside this Python (the venv's), else the one on PATH; ExecutorUnavailable if none."""
    here = Path(sys.executable).with_name("ray")
    if here.is_file() and os.access(here, os.X_OK):
        return str(here)
    found = shutil.which("ray")
    if found is None:
        raise ExecutorUnavailable("a local Ray cluster needs the `ray` command (pip install 'ray[default]')")
    return found


def free_ports(n: int) -> list[int]:
    """``n`` distinct TCP ports free on 127.0.0.1 right now (bound together, then released)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket()
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


class _Node:
    """One ``ray start --block`` process (it supervises the node's processes and stops them on SIGTERM)."""

    def __init__(self, args: list[str], log: Path, env: dict, what: str):
        self.what, self.log = what, log
        with open(log, "wb") as fh:
            self.proc = subprocess.Popen(args, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
                                         start_new_session=True)   # its own process group: stopped by its id

    def wait_started(self, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            text = self.log.read_text(errors="replace")
            if STARTED in text:
                return
            if self.proc.poll() is not None:
                raise ExecutorUnavailable(f"local Ray cluster: the {self.what} exited ({_last_line(text)}; log {self.log})")
            time.sleep(0.2)
        raise ExecutorUnavailable(f"local Ray cluster: the {self.what} did not start in {timeout_s:g} s (log {self.log})")

    def stop(self) -> None:
        """SIGTERM to the ``ray start`` process alone (it drains the node through the head and stops what it
        started; signalling its whole group would kill the head's GCS first and make the drain wait 30 s),
        then SIGKILL to its process group if it outlives :data:`STOP_TIMEOUT_S`."""
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                pass
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)   # anything of its group still there (pgid = its pid)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(5.0)


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    return lines[-1][:200] if lines else "no output"


def processes_under(root: Path) -> list[int]:
    """Ids of the processes whose command line names ``root`` (Linux ``/proc``; empty elsewhere)."""
    key, found = str(root).encode(), []
    proc = Path("/proc")
    if not proc.is_dir():
        return found
    for d in proc.iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            if key in (d / "cmdline").read_bytes():
                found.append(int(d.name))
        except OSError:
            continue
    return found


@contextlib.contextmanager
def local_ray_cluster(nodes: int = 2, cpus_per_node: int = 1, start_timeout_s: float = 120.0) -> Iterator[str]:
    """Start ``nodes`` Ray nodes on this machine (the head and ``nodes - 1`` more joining it), each with
    ``cpus_per_node`` CPUs, its own free ports and its own temp dir, all under a new folder in ``/tmp``; the
    node processes run with one thread (:data:`~neurodob.experiments.parallel.THREAD_VARS`). Yields the head's
    address (``127.0.0.1:<port>``) for ``ray.init(address=...)`` or ``run_sweep(..., executor="ray",
    address=...)``. On the way out, normal or not, every node is stopped (the further nodes first), any process
    left whose command line names the folder is killed by its id, and the folder is removed.

    Raises :class:`ExecutorUnavailable` (one line, naming the log) when Ray is not installed or a node does
    not start."""
    if nodes < 1 or cpus_per_node < 1:
        raise InputError(f"local_ray_cluster: nodes = {nodes}, cpus_per_node = {cpus_per_node}; allowed >= 1 each")
    ray = ray_executable()
    root = Path(tempfile.mkdtemp(prefix="ndray", dir="/tmp"))   # short: Ray's socket paths must fit 107 bytes
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", **THREAD_VARS)
    started: list[_Node] = []
    try:
        per = 7 + WORKER_PORTS_PER_NODE
        ports = free_ports(per * nodes)
        address = f"127.0.0.1:{ports[0]}"
        for i in range(nodes):
            p = ports[i * per:(i + 1) * per]
            args = [ray, "start", "--block", "--disable-usage-stats", f"--num-cpus={cpus_per_node}",
                    "--node-ip-address=127.0.0.1", f"--temp-dir={root}/node{i}",
                    f"--node-manager-port={p[1]}", f"--object-manager-port={p[2]}",
                    f"--dashboard-agent-listen-port={p[3]}", f"--dashboard-agent-grpc-port={p[4]}",
                    f"--runtime-env-agent-port={p[5]}", f"--metrics-export-port={p[6]}",
                    "--worker-port-list=" + ",".join(map(str, p[7:]))]
            args += ["--head", f"--port={ports[0]}", "--include-dashboard=false"] if i == 0 else [f"--address={address}"]
            node = _Node(args, root / f"node{i}.log", env, "head node" if i == 0 else f"node {i}")
            started.append(node)
            node.wait_started(start_timeout_s)
        yield address
    finally:
        for node in reversed(started):
            node.stop()
        for pid in processes_under(root):   # ours: started under this folder
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(pid, signal.SIGKILL)
        shutil.rmtree(root, ignore_errors=True)
