"""One run per output folder: the lock of reproduce, benchmark and end-to-end."""

import json
import os
import socket
import subprocess
import sys
import threading

import pytest

from sksiam import cli
from sksiam.classification import TrivialWindowClassifier, WindowClassifier
from sksiam.datasets import make_surgical_kinematics
from sksiam.experiments import (
    _e2e_eval,
    _end_to_end,
    _leaderboard,
    _report,
    _runner,
    evaluate_end_to_end,
    run_experiments,
    run_leaderboard,
)
from sksiam.experiments._runner import RUN_LOCK, RUN_MARKER, run_lock


def _reproduce(Xy, out, **kwargs):
    kwargs = {"setups": ["G*T*"], "networks": ["all-erroneous"], **kwargs}
    return run_experiments(*Xy, out, profile="demo", progress=False, **kwargs)


def _benchmark(Xy, out):
    return run_leaderboard(
        *Xy,
        out,
        setups=["G*T*"],
        cv=["loso"],
        detectors=["all-erroneous"],
        profile="demo",
        tune_threshold="none",
        n_bootstraps=10,
        progress=False,
        figures=False,
    )


def _end_to_end_run(Xy, out):
    bunch = make_surgical_kinematics(
        n_surgeons=2, n_trials=2, tasks="Suturing", random_state=0
    )
    return evaluate_end_to_end(
        bunch,
        detector=TrivialWindowClassifier(),
        gesture_classifier=TrivialWindowClassifier(strategy="majority"),
        out_dir=out,
    )


RUNS = {"reproduce": _reproduce, "benchmark": _benchmark, "end-to-end": _end_to_end_run}


@pytest.fixture
def units_run(monkeypatch):
    """The units and end-to-end folds that run, in this process."""
    ran = []

    def recording(real):
        def run(*args, **kwargs):
            ran.append(args[0])
            return real(*args, **kwargs)

        return run

    monkeypatch.setattr(_runner, "_run_unit", recording(_runner._run_unit))
    monkeypatch.setattr(_leaderboard, "_run_unit", recording(_leaderboard._run_unit))
    monkeypatch.setattr(_e2e_eval, "_fold_job", recording(_e2e_eval._fold_job))
    return ran


@pytest.fixture
def live_pid():
    """The pid of a process that runs until the test ends."""
    child = subprocess.Popen(
        [sys.executable, "-c", "import sys; sys.stdin.read()"], stdin=subprocess.PIPE
    )
    yield child.pid
    child.communicate()


@pytest.fixture
def dead_pid():
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def _hold(folder, pid, host=None, run="reproduce"):
    """A lock file as another run of `run` writes it."""
    folder.mkdir(parents=True, exist_ok=True)
    record = {
        "run": run,
        "pid": pid,
        "host": socket.gethostname() if host is None else host,
        "command": f"sksiam {run} --out {folder}",
        "started": "2024-05-01T09:30:00+02:00",
        "token": "0",
    }
    (folder / RUN_LOCK).write_text(json.dumps(record))
    return record


def _files(folder):
    """Every file under `folder` with its bytes and modification time."""
    return {
        p: (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize("command", RUNS)
def test_a_folder_in_use_is_refused_at_once_and_left_untouched(
    command, Xy, tmp_path, live_pid, units_run
):
    record = _hold(tmp_path, live_pid, run=command)
    (tmp_path / RUN_MARKER).write_text(json.dumps({"run": command}))
    before = _files(tmp_path)
    with pytest.raises(ValueError, match="is in use by another run") as info:
        RUNS[command](Xy, tmp_path)
    message = str(info.value)
    for part in (repr(str(tmp_path)), f"pid {live_pid}", record["host"]):
        assert part in message
    assert record["command"] in message and record["started"] in message
    assert "choose another output folder" in message
    assert units_run == []
    assert _files(tmp_path) == before


@pytest.mark.parametrize("command", ["reproduce", "benchmark", "end-to-end"])
def test_the_commands_refuse_a_folder_in_use_before_loading_data(
    command, tmp_path, live_pid, capsys
):
    out = tmp_path / "out"
    _hold(out, live_pid, run=command)
    before = _files(out)
    # A missing data folder: a command that did not check the lock first
    # would fail on it instead.
    argv = [command, "--data-home", str(tmp_path / "nowhere"), "--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"sksiam {command}: error: {str(out)!r} is in use by")
    assert f"pid {live_pid} on host {socket.gethostname()}" in err
    assert _files(out) == before


def test_a_lock_held_by_another_thread_is_refused(Xy, tmp_path, units_run):
    taken, done = threading.Event(), threading.Event()

    def hold():
        with run_lock(tmp_path, "benchmark"):
            taken.set()
            done.wait(30)

    holder = threading.Thread(target=hold)
    holder.start()
    try:
        assert taken.wait(30)
        with pytest.raises(ValueError, match=f"sksiam benchmark \\(pid {os.getpid()}"):
            _reproduce(Xy, tmp_path)
    finally:
        done.set()
        holder.join()
    assert units_run == [] and not (tmp_path / RUN_LOCK).exists()


def test_the_lock_is_held_while_units_run_and_released_after(Xy, tmp_path, monkeypatch):
    seen = []
    real = _runner._run_unit

    def run_unit(*args, **kwargs):
        seen.append(json.loads((tmp_path / RUN_LOCK).read_text()))
        return real(*args, **kwargs)

    monkeypatch.setattr(_runner, "_run_unit", run_unit)
    _reproduce(Xy, tmp_path)
    assert len(seen) == 3  # one unit per fold
    record = seen[0]
    assert record["run"] == "reproduce" and record["pid"] == os.getpid()
    assert record["host"] == socket.gethostname()
    assert record["command"] and record["started"]
    assert not (tmp_path / RUN_LOCK).exists()
    # The next run into the folder is not refused for a lock.
    assert _reproduce(Xy, tmp_path, resume=True).attrs["n_run"] == 0


def test_the_lock_is_released_after_an_exception(Xy, tmp_path):
    held = []

    class Failing(WindowClassifier):
        def fit(self, X, y):
            held.append((tmp_path / RUN_LOCK).exists())
            raise RuntimeError("broken detector")

    with pytest.raises(RuntimeError, match="broken detector"):
        _reproduce(Xy, tmp_path, networks=["bad"], detectors={"bad": Failing()})
    assert held == [True]
    assert not (tmp_path / RUN_LOCK).exists()
    _reproduce(Xy, tmp_path)


@pytest.mark.parametrize(
    "command, module, name",
    [
        ("reproduce", _report, "load_jigsaws"),
        ("benchmark", _leaderboard, "load_jigsaws"),
        ("end-to-end", _end_to_end, "evaluate_end_to_end"),
    ],
)
def test_ctrl_c_releases_the_lock_and_returns_130(
    command, module, name, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "out"
    held = []

    def interrupted(*args, **kwargs):
        held.append((out / RUN_LOCK).exists())
        raise KeyboardInterrupt

    monkeypatch.setattr(module, name, interrupted)
    argv = [command, "--out", str(out)]
    if command == "end-to-end":
        argv += ["--synthetic", "--tasks", "Suturing"]
    assert cli.main(argv) == 130
    assert "interrupted" in capsys.readouterr().err
    assert held == [True]
    assert not (out / RUN_LOCK).exists()


def test_a_stale_lock_is_taken_over_with_a_warning(Xy, tmp_path, dead_pid):
    _hold(tmp_path, dead_pid)
    with pytest.warns(UserWarning, match="no longer runs") as caught:
        _reproduce(Xy, tmp_path)
    message = str(caught[0].message)
    assert f"pid {dead_pid} on host {socket.gethostname()}" in message
    assert "stopped without releasing it" in message
    assert (tmp_path / "results.csv").exists()
    assert not (tmp_path / RUN_LOCK).exists()


def test_a_command_shows_the_takeover_warning_as_one_line(tmp_path, dead_pid):
    # It was Python's "<file>:<line>: UserWarning: ..." with a line of source.
    out = tmp_path / "out"
    _hold(out, dead_pid, run="benchmark")
    argv = ["benchmark", "--data-home", str(tmp_path / "nowhere"), "--out", str(out)]
    proc = subprocess.run(
        [sys.executable, "-m", "sksiam", *argv],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2  # the data folder is missing
    first = proc.stderr.splitlines()[0]
    assert first.startswith(
        f"sksiam benchmark: warning: {str(out)!r}: took over its lock"
    )
    assert "no longer runs" in first
    assert "UserWarning" not in proc.stderr and ".py:" not in proc.stderr


@pytest.mark.parametrize(
    "text",
    ["", "{not json", "[1, 2]", '{"pid": "12", "host": "h"}', '{"host": "h"}'],
)
def test_a_corrupt_lock_file_is_taken_over_with_a_warning(text, tmp_path):
    (tmp_path / RUN_LOCK).write_text(text)
    with pytest.warns(UserWarning, match="unreadable or not a lock sksiam writes"):
        with run_lock(tmp_path, "reproduce"):
            record = json.loads((tmp_path / RUN_LOCK).read_text())
            assert record["pid"] == os.getpid()
    assert not (tmp_path / RUN_LOCK).exists()


def test_a_lock_from_another_host_is_never_taken_over(tmp_path, dead_pid):
    # Even with a pid that runs nowhere here: the other host is not checked.
    _hold(tmp_path, dead_pid, host="elsewhere.example.org")
    before = _files(tmp_path)
    with pytest.raises(ValueError, match="in use by a run on another host") as info:
        with run_lock(tmp_path, "reproduce"):
            pass
    message = str(info.value)
    assert f"pid {dead_pid} on host elsewhere.example.org" in message
    assert f"delete {tmp_path / RUN_LOCK}" in message
    assert _files(tmp_path) == before


def test_a_command_holding_the_folder_runs_its_parts_in_it(Xy, tmp_path):
    with run_lock(tmp_path, "reproduce"):
        _reproduce(Xy, tmp_path)
        assert (tmp_path / RUN_LOCK).exists()
    assert not (tmp_path / RUN_LOCK).exists()


def test_a_refused_run_leaves_no_folder_or_lock_behind(Xy, tmp_path, capsys):
    # A folder of another kind stays as it was.
    (tmp_path / RUN_MARKER).write_text(json.dumps({"run": "end-to-end"}))
    before = _files(tmp_path)
    with pytest.raises(ValueError, match="holds a run of sksiam end-to-end"):
        _reproduce(Xy, tmp_path)
    assert _files(tmp_path) == before
    # A folder the lock created is removed when the run fails before writing.
    new = tmp_path / "new" / "out"
    argv = ["reproduce", "--data-home", str(tmp_path / "nowhere"), "--out", str(new)]
    assert cli.main(argv) == 2
    assert "nowhere" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


def _second_run(lock, monkeypatch, link):
    # Another process of this host, as _take_lock sees it.
    with monkeypatch.context() as m:
        m.setattr(os, "getpid", lambda: 1)
        m.setattr(os, "link", link)
        record = {"run": "benchmark", "pid": 1, "token": "0" * 32}
        with pytest.raises(ValueError, match="is in use by another run"):
            _runner._take_lock(lock, record)


def test_a_lock_never_appears_without_its_content(tmp_path, monkeypatch):
    # A second run that looked at the folder while the first was between
    # creating its lock and writing it read an empty file, took it for a
    # corrupt one and took the folder over.
    lock = tmp_path / RUN_LOCK
    seen = []
    real_link = os.link

    def link_then_look(src, dst):
        real_link(src, dst)
        seen.append(json.loads(lock.read_text()))
        _second_run(lock, monkeypatch, real_link)

    monkeypatch.setattr(os, "link", link_then_look)
    with run_lock(tmp_path, "reproduce"):
        pass
    assert [record["run"] for record in seen] == ["reproduce"]
    assert sorted(tmp_path.iterdir()) == []  # no temporary file left


def test_the_lock_is_taken_without_hard_links(tmp_path, monkeypatch):
    def no_link(src, dst):
        raise OSError("hard links not supported")

    monkeypatch.setattr(os, "link", no_link)
    with run_lock(tmp_path, "reproduce"):
        assert json.loads((tmp_path / RUN_LOCK).read_text())["pid"] == os.getpid()
        _second_run(tmp_path / RUN_LOCK, monkeypatch, no_link)
    assert sorted(tmp_path.iterdir()) == []
