"""A sweep on a real Dask cluster: ``dask scheduler`` and two ``dask worker`` processes, as an administrator
starts them, all bound to 127.0.0.1; ``python3 -m compare sweep --executor dask=tcp://127.0.0.1:PORT``.

One worker (its nanny and worker process, and the task it runs) is killed while it runs a task, after another
point has finished: the sweep still completes every point on the remaining worker, and the runs finished
before the kill are not run again. Every process of the cluster is killed at the end, whatever the outcome.
The scene and sweep are those of tests/test_sweep.py (tests/support/sweeps.py: 40 discs sheared by the
sidewalls), with six points long enough (1500–2000 steps) that a task is still running when the first one finishes.
"""
import json
import os
import signal
import socket
import subprocess
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from compare.execution import sweep as sw
from reference.outputs import read_meta
from tests.support.cli import environment, python_m
from tests.support.lammps import needs_lammps
from tests.support.processes import loopback_only
from tests.support.sweeps import SWEEP_SCENE, sweep_text

pytestmark = pytest.mark.slow
psutil = pytest.importorskip("psutil")

ROOT = Path(__file__).resolve().parents[1]
DASK = "/usr/bin/dask"  # Debian 12's python3-distributed: `dask scheduler`, `dask worker` (and dask-scheduler)
START_TIMEOUT_S = 60      # a cold start of python3 + distributed on a loaded 2-core machine takes a few seconds
SWEEP_TIMEOUT_S = 180     # generous bound for a sweep of about 30 s, so a hung cluster fails instead of blocking


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def spawn(argv, log: Path, **kwargs) -> subprocess.Popen:
    """Start a process in its own session (so that its whole group can be killed), output to ``log``."""
    with open(log, "w") as fh:
        return subprocess.Popen(argv, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True, **kwargs)


def kill_group(proc: subprocess.Popen) -> None:
    """SIGKILL the process group of ``proc`` (the nanny, its worker and the worker's task children) and reap."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def process_tree(proc: subprocess.Popen) -> list:
    """psutil processes of ``proc`` and all its descendants (empty when it is gone)."""
    try:
        parent = psutil.Process(proc.pid)
        return [parent] + parent.children(recursive=True)
    except psutil.NoSuchProcess:
        return []


@contextmanager
def cluster(tmp: Path, n_workers: int = 2):
    """(scheduler address, scheduler Popen, worker Popens): ``dask scheduler`` and ``n_workers`` ``dask worker``
    processes (one single-threaded worker each, behind its nanny), every server and dashboard on 127.0.0.1.
    Workers run from this checkout (cwd and PYTHONPATH), as a cluster's workers must. All are killed on exit."""
    procs = []
    try:
        info = tmp / "scheduler.json"
        procs.append(spawn([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(free_port()),
                            "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(info)],
                           tmp / "scheduler.log", cwd=tmp))
        deadline = time.time() + START_TIMEOUT_S
        while not info.exists() and time.time() < deadline and procs[0].poll() is None:
            time.sleep(0.1)
        assert info.exists(), (tmp / "scheduler.log").read_text()
        address = json.loads(info.read_text())["address"]
        env = environment()
        for k in range(n_workers):
            procs.append(spawn([DASK, "worker", address, "--host", "127.0.0.1", "--nworkers", "1", "--nthreads",
                                "1", "--dashboard-address", "127.0.0.1:0", "--name", f"w{k}", "--local-directory",
                                str(tmp / f"w{k}"), "--death-timeout", "30"], tmp / f"worker{k}.log",
                               cwd=ROOT, env=env))
        from distributed import Client
        with Client(address, timeout=START_TIMEOUT_S) as client:
            client.wait_for_workers(n_workers, timeout=START_TIMEOUT_S)
            assert all(a.startswith("tcp://127.0.0.1:") for a in client.scheduler_info()["workers"])
        yield address, procs[0], procs[1:]
    finally:
        for proc in reversed(procs):
            kill_group(proc)


def running_task(worker: subprocess.Popen) -> bool:
    """Whether a worker runs a sweep task now: a ``reference batch`` child in its process tree."""
    for p in process_tree(worker):
        try:
            command = p.cmdline()
        except psutil.NoSuchProcess:
            continue
        if "reference" in command and "batch" in command:
            return True
    return False


@pytest.fixture
def sweep_file(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(SWEEP_SCENE)
    path = tmp_path / "sweep-test.toml"
    path.write_text(sweep_text(scene, [(v, 1500 + round(500 * v)) for v in (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)]))
    return path


def test_sweep_survives_a_killed_worker(sweep_file, tmp_path):
    root = tmp_path / "out"
    sweep_spec = sw.build_sweep([str(sweep_file)], "reference")
    jobs = sweep_spec.jobs
    with cluster(tmp_path) as (address, scheduler, workers):
        assert address.startswith("tcp://127.0.0.1:")
        sweep = spawn(python_m("compare", "sweep", sweep_file, "--engine", "reference", "--executor",
                               f"dask={address}", "--out", root), tmp_path / "sweep.log", cwd=ROOT)
        procs = [scheduler, *workers, sweep]
        try:
            killed, finished_before, listening = None, {}, []
            deadline = time.time() + SWEEP_TIMEOUT_S
            while sweep.poll() is None and time.time() < deadline:
                busy = [w for w in workers if running_task(w)]
                done = [j for j in jobs if j.done(root)]
                if killed is None and busy and done:
                    listening = loopback_only([p.pid for proc in procs for p in process_tree(proc)])
                    finished_before = {j: (j.run_dir(root) / "meta.json").stat().st_mtime_ns for j in done}
                    killed = busy[0]
                    kill_group(killed)
                time.sleep(0.05)
            rc = sweep.wait(timeout=max(1.0, deadline - time.time()))
        finally:
            kill_group(sweep)
        log = (tmp_path / "sweep.log").read_text()
        assert killed is not None, "no worker was killed (the sweep finished too fast?)\n" + log
        assert listening == [], listening  # every server of the cluster and of the sweep on loopback
        assert process_tree(killed) == []  # the killed worker's nanny, worker process and task are gone
        assert rc == 0, log
        assert all(j.done(root) for j in jobs)
        assert 0 < len(finished_before) < len(jobs)
        for job, mtime in finished_before.items():  # not run again after the kill
            assert (job.run_dir(root) / "meta.json").stat().st_mtime_ns == mtime
        results = sw.collect(sweep_spec, root)
        assert [r.status for r in results] == ["complete"] * len(jobs)
        assert (root / "sweep-reference-lee1993.csv").read_text().count(",complete,") == len(jobs)
    assert all(process_tree(p) == [] for p in procs)  # the whole cluster is gone


@pytest.mark.lammps
@needs_lammps
def test_a_lammps_sweep_on_the_cluster(tmp_path):
    """``--engine lammps --executor dask=ADDRESS``: two short points, one worker, every point complete."""
    scene = tmp_path / "scene.toml"
    scene.write_text(SWEEP_SCENE)
    path = tmp_path / "sweep-test.toml"
    path.write_text(sweep_text(scene, [(0.5, 300), (1.0, 300)]))
    root = tmp_path / "out"
    with cluster(tmp_path, n_workers=1) as (address, _, _):
        done = subprocess.run(python_m("compare", "sweep", path, "--engine", "lammps", "--executor",
                                       f"dask={address}", "--out", root), cwd=ROOT, capture_output=True, text=True,
                              timeout=SWEEP_TIMEOUT_S)
    assert done.returncode == 0, done.stderr
    assert (root / "sweep-lammps-lee1993.csv").read_text().count(",complete,") == 2
    assert all(read_meta(j.run_dir(root))["engine"] == "lammps" for j in sw.build_sweep([str(path)], "lammps").jobs)
