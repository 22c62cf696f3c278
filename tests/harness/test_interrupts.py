"""Ctrl-C, SIGTERM and SIGKILL of a real `harness` process: one line, no traceback from
any child, nothing left running, and the same command resumes (harness/interrupts.py,
harness/sim/isolation.py)."""

from __future__ import annotations

import atexit
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest


@pytest.fixture(autouse=True)
def sigint_not_ignored():
    """A shell without job control starts a background job (`pytest ... &`) with SIGINT
    ignored, and the harness keeps an ignored SIGINT ignored, as `nohup` asks
    (harness/interrupts.py): these tests would then find no interrupt to handle. They
    run with Python's own SIGINT handler, here and in the processes they start."""
    before = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


LINE = re.compile(r"harness: interrupted; (\d+) episodes? recorded in (.+); rerun the same "
                  r"command to resume")


def _eval(out: Path, cache: Path, workers: int = 1) -> list[str]:
    return [sys.executable, "-m", "harness.cli", "eval", "--method", "noop", "--task",
            "corner", "--preset", "tiny", "--episodes", "3", "--split", "si", "--workers",
            str(workers), "--no-progress", "--out", str(out), "--cache", str(cache)]


def _env(tmp_path: Path) -> dict[str, str]:
    """A private TMPDIR: the simulators' scratch directories there must all be removed.

    It is a short directory of the system's temporary one, reached as tmp_path / "tmp":
    multiprocessing's forkserver puts its socket under TMPDIR, and a socket path may not
    exceed 107 bytes, which pytest's own tmp_path (with xdist's worker directory and a
    long test name) can.
    """
    link = tmp_path / "tmp"
    if not link.exists():
        scratch = Path(tempfile.mkdtemp(prefix="fh-"))
        atexit.register(shutil.rmtree, scratch, True)
        link.symlink_to(scratch, target_is_directory=True)
    return {**os.environ, "TMPDIR": str(link.resolve())}


def _start(argv: list[str], tmp_path: Path, env: dict | None = None):
    """The command in a process group of its own, as a shell's foreground job is; its
    stderr, which its children share, goes to a file."""
    err = tmp_path / "stderr.txt"
    with open(err, "w") as handle:
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=handle,
                                env=env or _env(tmp_path), start_new_session=True)
    return proc, err


def _records(out: Path) -> list[str]:
    path = out / "records.jsonl"
    return path.read_text().splitlines() if path.exists() else []


def _wait_for(condition, proc, what: str, timeout_s: float = 300) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError(f"{what} did not happen before the command ended (rc {proc.poll()})")


def _group(pgid: int) -> list[str]:
    """The live (not zombie) processes of a process group, by /proc: 'pid name' each."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:  # gone meanwhile
            continue
        name, rest = stat[stat.index("(") + 1:stat.rindex(")")], stat[stat.rindex(")") + 2:]
        state, _, group = rest.split()[:3]
        if int(group) == pgid and state != "Z":
            found.append(f"{entry.name} {name}")
    return found


def _wait_until_gone(pgid: int, timeout_s: float = 60) -> None:
    deadline = time.monotonic() + timeout_s
    while _group(pgid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _group(pgid), f"still running after {timeout_s} s: {_group(pgid)}"


pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="finds a process group's members in /proc")


@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
@pytest.mark.slow
def test_an_interrupt_prints_one_line_and_the_same_command_resumes(sig, status, tmp_path,
                                                                   shared_cache):
    """Ctrl-C reaches the whole foreground group, children included (a terminal sends
    SIGINT to every process of it); so does `kill -TERM -PGID`."""
    out = tmp_path / "run"
    proc, err = _start(_eval(out, shared_cache), tmp_path)
    _wait_for(lambda: len(_records(out)) >= 1, proc, "a first record")
    os.killpg(proc.pid, sig)
    assert proc.wait(timeout=60) == status
    lines = err.read_text().splitlines()
    assert len(lines) == 1, "\n".join(lines)
    match = LINE.fullmatch(lines[0])
    assert match is not None, lines[0]
    before = _records(out)
    assert 1 <= len(before) < 3, "the run should have been interrupted midway"
    assert int(match.group(1)) == len(before) and match.group(2) == str(out)
    _wait_until_gone(proc.pid)
    assert list((tmp_path / "tmp").glob("fold-harness-sim-*")) == []
    assert not (out / "summary.json").exists()

    again = subprocess.run(_eval(out, shared_cache), capture_output=True, text=True,
                           env=_env(tmp_path))
    assert again.returncode == 0, again.stderr
    after = _records(out)
    assert after[:len(before)] == before and len(after) == 3
    assert sorted(json.loads(line)["episode"] for line in after) == [0, 1, 2]


def test_the_children_of_a_killed_harness_exit_quietly(tmp_path, shared_cache):
    """kill -9 of the harness alone: its episode processes, waiting for an action or in
    the middle of a step, end at once, print nothing (they printed EOFError and
    BrokenPipeError tracebacks) and remove their simulators' scratch directories."""
    out = tmp_path / "run"
    proc, err = _start(_eval(out, shared_cache, workers=2), tmp_path)
    _wait_for(lambda: len(_records(out)) >= 1, proc, "a first record")
    children = [member for member in _group(proc.pid)
                if not member.startswith(f"{proc.pid} ")]
    assert children, "the harness should have children (forkserver, episode servers)"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    _wait_until_gone(proc.pid, timeout_s=30)
    assert err.read_text() == ""
    assert list((tmp_path / "tmp").glob("fold-harness-sim-*")) == []


def test_the_files_of_a_run_directory_have_the_umask_mode(tmp_path, shared_cache):
    """One mode for every file, the umask's (run.json and summary.json were 0600, from
    tempfile, beside a 0644 records.jsonl); 027 tells the umask's mode from a fixed one."""
    out = tmp_path / "run"
    done = subprocess.run(_eval(out, shared_cache), capture_output=True, text=True,
                          env=_env(tmp_path), umask=0o027)
    assert done.returncode == 0, done.stderr
    names = {"run.json", "summary.json", "records.jsonl", "timings.json", "timings.jsonl"}
    assert names <= {p.name for p in out.iterdir()}
    modes = {p.name: oct(p.stat().st_mode & 0o777) for p in out.rglob("*")}
    assert modes == {name: ("0o750" if (out / name).is_dir() else "0o640")
                     for name in modes}, modes


@pytest.mark.slow
def test_an_interrupted_dataset_says_it_is_not_kept(tmp_path, shared_cache):
    """Demonstrations are written whole or not at all (harness/data/writer.py): the line
    says so, and nothing of the dataset is left."""
    out = tmp_path / "demos"
    argv = [sys.executable, "-m", "harness.cli", "demos", "--task", "corner", "--episodes",
            "3", "--preset", "tiny", "--out", str(out), "--cache", str(shared_cache),
            "--no-progress", "--workers", "1"]
    proc, err = _start(argv, tmp_path)
    _wait_for(lambda: any(".partial-" in p.name for p in tmp_path.iterdir()), proc,
              "a partial dataset")
    os.killpg(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=60) == 130
    assert err.read_text() == ("harness: interrupted; nothing of the unfinished dataset is "
                               "kept; rerun the same command to make it again\n")
    assert not out.exists() and not [p for p in tmp_path.iterdir() if ".partial-" in p.name]
    _wait_until_gone(proc.pid)


EPOCHS = 20


@pytest.mark.slow
def test_an_interrupted_training_names_its_last_epoch_and_resumes(tmp_path, shared_cache,
                                                                  plugin_env):
    out = tmp_path / "ckpt"
    argv = [sys.executable, "-m", "harness.cli", "train", "--method", "tiny_heatmap",
            "--task", "corner", "--episodes", "1", "--preset", "tiny", "--device", "cpu",
            "--method-config", json.dumps({"epochs": EPOCHS}), "--out", str(out), "--cache",
            str(shared_cache), "--no-progress"]
    env = {**plugin_env, "TMPDIR": _env(tmp_path)["TMPDIR"]}
    proc, err = _start(argv, tmp_path, env)
    state = out / "checkpoints" / "last" / "state.json"
    _wait_for(state.exists, proc, "a first epoch's checkpoint")
    os.killpg(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=60) == 130
    epoch = json.loads(state.read_text())["epoch"]
    assert 1 <= epoch < EPOCHS
    last = err.read_text().splitlines()[-1]
    assert last == (f"harness: interrupted; training is saved after epoch {epoch} in {out}; "
                    "rerun the same command to resume")
    assert "Traceback" not in err.read_text()
    again = subprocess.run(argv, capture_output=True, text=True, env=env)
    assert again.returncode == 0, again.stderr
    assert json.loads(state.read_text())["epoch"] == EPOCHS


def test_an_interrupt_lost_in_a_destructor_is_sent_again():
    """A signal handler's exception raised in a `__del__` (or an at-fork hook: a DataLoader
    forking its workers) is ignored by Python, and the command went on to exit 0."""
    from harness.interrupts import INSIST_S, Terminated, signals_raise

    class Swallows:
        def __del__(self) -> None:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.2)  # the handler runs here, and what it raises is ignored

    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    started = time.monotonic()
    try:
        with pytest.raises(Terminated), signals_raise():
            Swallows()
            while time.monotonic() - started < 5 * INSIST_S:
                time.sleep(0.01)
        assert time.monotonic() - started < INSIST_S
        os.kill(os.getpid(), signal.SIGTERM)  # afterwards: quiet, the line is printed
        time.sleep(0.1)
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)


def test_a_repeated_signal_does_not_cut_the_cleanup_short():
    """The cleanups an interrupt runs (a partial dataset removed, children stopped) finish
    even when the signal comes again meanwhile, as a redelivery or an impatient Ctrl-C."""
    from harness.interrupts import signals_raise

    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    cleaned = []
    try:
        with pytest.raises(KeyboardInterrupt), signals_raise():
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(5)  # interrupted here
            finally:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.2)  # the repeat's handler runs here and must not raise
                cleaned.append(True)
        assert cleaned == [True]
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)


def test_an_interrupt_waits_until_a_child_has_started():
    """An interrupt in the middle of `Process.start` left the child reading half of its
    start-up message: it printed an EOFError traceback from inside multiprocessing."""
    from harness.interrupts import signals_raise
    from harness.sim.isolation import start_process

    class SlowStart:
        started = False

        def start(self) -> None:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)  # the handler runs here: held, not raised
            self.started = True

    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    process = SlowStart()
    try:
        with pytest.raises(KeyboardInterrupt), signals_raise():
            start_process(process)
            time.sleep(5)  # raised here, once the start is done
        assert process.started
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
