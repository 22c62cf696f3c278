"""A real two-node Ray cluster on localhost: `ray start --head`, then `ray start --address`.

The fixture starts both nodes (one CPU each) with `--block`, so that terminating the two
commands it started stops everything they started; a last sweep kills only processes that
carry this fixture's marker in their environment. The harness runs as a user runs it, a
CLI driver joining the cluster by address. Each run is compared, byte for byte, with a
local run of the same parameters:

* two nodes give the local summary (one policy actor per node answers the batched plugin);
* a Ray worker killed in the middle of an episode: Ray runs the episode again, and the
  records hold every episode exactly once;
* the driver killed mid-run: rerunning the command resumes from its records;
* a worker node that dies mid-run: its episodes and its policy actor move to the head.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

pytest.importorskip("ray")
# one Ray at a time (`pytest --dist loadgroup`); minutes of real Ray (README, "Tests")
pytestmark = [pytest.mark.xdist_group("ray"), pytest.mark.slow]

MARK = "FOLD_HARNESS_TEST_RAY_CLUSTER"
RAY = str(Path(sys.executable).parent / "ray")
EPISODES = 2  # per split; si and ut
TOTAL = 2 * EPISODES


@dataclass
class Cluster:
    address: str
    env: dict[str, str]
    head: subprocess.Popen
    worker: subprocess.Popen
    marker: str


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _start_node(args: list[str], env: dict[str, str], log: Path,
                started: list[subprocess.Popen]) -> subprocess.Popen:
    """`ray start ARGS --block`, once it says it is up; added to `started` at once, so
    that a node that never comes up is stopped too."""
    with open(log, "wb") as handle:
        node = subprocess.Popen(
            [RAY, "start", *args, "--node-ip-address", "127.0.0.1", "--num-cpus", "1",
             "--disable-usage-stats", "--block"], stdout=handle, stderr=subprocess.STDOUT, env=env)
    started.append(node)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        text = log.read_text(errors="replace")
        if "block forever" in text:
            return node
        if node.poll() is not None:
            pytest.fail(f"`ray start {' '.join(args)}` exited: {text[-2000:]}")
        time.sleep(0.2)
    pytest.fail(f"`ray start {' '.join(args)}` did not come up: {log.read_text()[-2000:]}")


def _processes_marked(marker: str) -> list[int]:
    """Pids of this machine's processes started with our marker in their environment."""
    found = []
    needle = f"{MARK}={marker}".encode()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if needle in (entry / "environ").read_bytes().split(b"\0"):
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


def _stop(node: subprocess.Popen) -> None:
    if node.poll() is None:
        node.terminate()  # `ray start --block` then stops the node's processes
        try:
            node.wait(timeout=60)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()


@pytest.fixture(scope="module")
def cluster(plugin_env):
    temp = tempfile.mkdtemp(prefix="fh-rayc-", dir="/tmp")  # short: Ray's socket paths
    token = Path(temp) / "auth_token"
    token.write_text(secrets.token_hex(32))
    env = {**plugin_env, "RAY_AUTH_TOKEN_PATH": str(token), "RAY_USAGE_STATS_ENABLED": "0",
           MARK: temp}
    port = _free_port()
    started: list[subprocess.Popen] = []
    try:
        head = _start_node(["--head", "--port", str(port), "--include-dashboard=false",
                            "--ray-client-server-port", str(_free_port()), "--temp-dir", temp],
                           env, Path(temp) / "head.log", started)
        worker = _start_node(["--address", f"127.0.0.1:{port}"], env,
                             Path(temp) / "worker.log", started)
        yield Cluster(f"127.0.0.1:{port}", env, head, worker, temp)
    finally:
        for node in reversed(started):  # the worker node first
            _stop(node)
        for pid in _processes_marked(temp):  # anything the nodes left behind, ours only
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        shutil.rmtree(temp, ignore_errors=True)


def _eval_args(method: str, out: Path, cache: Path, *extra: str) -> list[str]:
    return ["eval", "--method", method, "--task", "triangle", "--split", "si,ut",
            "--episodes", str(EPISODES), "--preset", "tiny", "--out", str(out),
            "--cache", str(cache), "--no-progress", *extra]


def _eval(method: str, out: Path, cache: Path, *extra: str) -> list[str]:
    """The driver's command line, as a user runs it."""
    return [sys.executable, "-m", "harness.cli", *_eval_args(method, out, cache, *extra)]


def _on(cluster: Cluster) -> list[str]:
    return ["--executor", "ray", "--ray-address", cluster.address]


@pytest.fixture(scope="module")
def local_runs(tmp_path_factory, shared_cache, plugin_site) -> dict[str, Path]:
    """The local runs every cluster run must match: the batched plugin and `random`, run in
    this process (`harness.cli.main`) with the plugin on sys.path."""
    from harness.cli import main

    base = tmp_path_factory.mktemp("local")
    runs = {}
    with pytest.MonkeyPatch.context() as patch:
        patch.syspath_prepend(str(plugin_site))
        for method in ("batched_centre", "random"):
            assert main(_eval_args(method, base / method, shared_cache, "--workers", "2")) == 0
            runs[method] = base / method
    return runs


def _records(out: Path) -> list[tuple[str, int]]:
    return sorted((r["split"], r["episode"]) for r in map(
        json.loads, (out / "records.jsonl").read_text().splitlines()))


def _assert_matches(out: Path, local: Path) -> None:
    """Every episode recorded once, and the local summary and records, byte for byte."""
    assert _records(out) == sorted((s, e) for s in ("si", "ut") for e in range(EPISODES))
    assert (out / "summary.json").read_bytes() == (local / "summary.json").read_bytes()
    assert _contents(out / "records.jsonl") == _contents(local / "records.jsonl")


def _contents(path: Path) -> list[str]:
    """The records, digests left out: each chains to the line before it, in finishing
    order (harness/protocol/records.py), so only the content is order-free."""
    return sorted(json.dumps({k: v for k, v in json.loads(line).items() if k != "digest"},
                             sort_keys=True) for line in path.read_text().splitlines())


def _lines(path: Path) -> int:
    return len(path.read_text().splitlines()) if path.exists() else 0


def _finish(driver: subprocess.Popen) -> str:
    """The driver's stderr once it ends; killed if it outlives the limit (a hang)."""
    try:
        return driver.communicate(timeout=1800)[1]
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait()


def test_two_nodes_give_the_local_summary(cluster, local_runs, tmp_path, shared_cache):
    done = subprocess.run(_eval("batched_centre", tmp_path / "out", shared_cache,
                                *_on(cluster)), capture_output=True, text=True,
                          env=cluster.env)
    assert done.returncode == 0, done.stderr
    assert f"ray: {TOTAL} episodes ran on" in done.stderr
    _assert_matches(tmp_path / "out", local_runs["batched_centre"])


def test_no_address_joins_the_cluster_ray_address_names(cluster, local_runs, tmp_path,
                                                       shared_cache):
    """No --ray-address: as `ray.init()`, the driver joins RAY_ADDRESS's cluster. Its two
    one-CPU nodes both run episodes (a Ray started for the run would be one node)."""
    env = {**cluster.env, "RAY_ADDRESS": cluster.address}
    done = subprocess.run(_eval("random", tmp_path / "out", shared_cache, "--executor", "ray"),
                          capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    assert f"ray: {TOTAL} episodes ran on 2 nodes" in done.stderr
    _assert_matches(tmp_path / "out", local_runs["random"])


def _episode_workers(marker: str) -> list[int]:
    """Ray workers of our cluster running an episode task now (Ray titles a busy worker
    `ray::<task name>`)."""
    busy = []
    for pid in _processes_marked(marker):
        try:
            title = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if title.startswith(b"ray::play_episode"):
            busy.append(pid)
    return busy


def _episode_task_starts(cluster: Cluster) -> int:
    """How many times an episode task has started on the cluster: each Ray worker writes
    `:task_name:<name>` to its log as it starts a task (Ray's log monitor reads it)."""
    logs = Path(cluster.marker) / "session_latest" / "logs"
    return sum(path.read_text(errors="replace").count(":task_name:play_episode\n")
               for path in logs.glob("worker-*.out"))


def test_a_worker_killed_mid_episode_is_retried_and_counted_once(cluster, local_runs,
                                                                 tmp_path, shared_cache):
    out = tmp_path / "out"
    started = _episode_task_starts(cluster)
    driver = subprocess.Popen(_eval("random", out, shared_cache, *_on(cluster)),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=cluster.env)
    killed = None
    deadline = time.monotonic() + 1800
    while killed is None and driver.poll() is None and time.monotonic() < deadline:
        busy = _episode_workers(cluster.marker)
        if busy and _lines(out / "records.jsonl") >= 1:  # mid-run: some done, some running
            os.kill(busy[0], signal.SIGKILL)
            killed = busy[0]
        time.sleep(0.05)
    err = _finish(driver)
    assert killed is not None, f"no episode was seen running: {err}"
    assert driver.returncode == 0, err
    assert _episode_task_starts(cluster) - started == TOTAL + 1  # the killed one, again
    assert f"ray: {TOTAL} episodes ran on 2 nodes" in err
    _assert_matches(out, local_runs["random"])


def test_a_killed_driver_resumes_from_its_records(cluster, local_runs, tmp_path,
                                                  shared_cache):
    out = tmp_path / "out"
    command = _eval("batched_centre", out, shared_cache, *_on(cluster))
    driver = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=cluster.env, start_new_session=True)
    deadline = time.monotonic() + 1800
    while driver.poll() is None and time.monotonic() < deadline:
        if _lines(out / "records.jsonl") >= 1:
            break
        time.sleep(0.05)
    os.killpg(driver.pid, signal.SIGKILL)
    driver.wait()
    before = _lines(out / "records.jsonl")
    assert 1 <= before < TOTAL, f"killed with {before} of {TOTAL} records"
    done = subprocess.run(command, capture_output=True, text=True, env=cluster.env)
    assert done.returncode == 0, done.stderr
    assert f"ray: {TOTAL - before} episodes ran on" in done.stderr  # only the missing ones
    _assert_matches(out, local_runs["batched_centre"])


def test_a_worker_node_that_dies_mid_run_moves_its_work_to_the_head(cluster, local_runs,
                                                                    tmp_path, shared_cache):
    """Last in this module: it takes the worker node away."""
    out = tmp_path / "out"
    driver = subprocess.Popen(_eval("batched_centre", out, shared_cache, *_on(cluster)),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=cluster.env)
    deadline = time.monotonic() + 1800
    while driver.poll() is None and time.monotonic() < deadline:
        if _lines(out / "records.jsonl") >= 1:
            break
        time.sleep(0.05)
    assert _lines(out / "records.jsonl") < TOTAL
    _stop(cluster.worker)
    err = _finish(driver)
    assert driver.returncode == 0, err
    _assert_matches(out, local_runs["batched_centre"])
