"""Sweeps (compare/execution/sweep.py and its parts): table → jobs → executor (local pool, dask LocalCluster, yade-batch) → results.

Small and deterministic: 40 discs sheared by the sidewalls, 4 points of a few hundred steps, one seed. The
points differ in ``run.steps`` as well as in v_s, so that every point is its own batched task under both
executors (the same tasks, hence bit-identical series and equal tables), and a killed worker has several
tasks to lose. One shared packing (walls do not shape it) is settled once and copied into each sweep root.
"""
import os
import shutil
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from compare.execution import executors as ex
from compare.execution import jobs as jobmod
from compare.execution import sweep as sw
from compare.execution import sweep_jobs as sj
from compare.execution import sweep_results as sr
from tests.support.lammps import needs_lammps
from tests.support.processes import loopback_only
from tests.support.sweeps import SWEEP_SCENE, sweep_text
from tests.support.yade import needs_yade
from yade_scenes.batch.tables import read_table

# A plate driven up at 20 m/s moves a disc radius per step: the run blows up (overlap bound) at once.
BAD_POINT = ('[[points]]\nlabel = "v_b=2000"\nset = { "walls.bottom.motion" = "velocity", '
             '"walls.bottom.velocity" = [0.0, 2000.0], "run.steps" = 400 }\n')


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    scene = d / "scene.toml"
    scene.write_text(SWEEP_SCENE)
    good = d / "sweep-test.toml"
    good.write_text(sweep_text(scene, [(0.2, 300), (0.5, 320), (1.0, 340), (2.0, 360)]))
    bad = d / "sweep-fail.toml"
    bad.write_text(sweep_text(scene, [(0.5, 300)], BAD_POINT).replace('"sweep-test"', '"sweep-fail"'))
    shared = d / "shared"
    job = sj.build_sweep([str(good)], "reference").jobs[0]
    (shared / "logs").mkdir(parents=True)
    assert jobmod.pack_in_subprocess(job, shared, shared / "logs").exists()
    return {"dir": d, "sweep": good, "fail": bad, "packings": shared / "packings"}


def fresh_root(files, name) -> Path:
    root = files["dir"] / name
    shutil.copytree(files["packings"], root / "packings")
    return root


def table_of(results):
    """The results table without the run directories (which name the root)."""
    cols = sr.result_columns(results)
    cols.pop("run_dirs")
    return cols


def assert_same_table(a, b):
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key][0], float):
            np.testing.assert_array_equal(np.array(a[key], float), np.array(b[key], float), err_msg=key)
        else:
            assert a[key] == b[key], key


@pytest.fixture(scope="module")
def local(files):
    root = fresh_root(files, "local")
    sweep = sj.build_sweep([str(files["sweep"])], "reference", out_dir=root)
    execution = ex.run_sweep(sweep, root, "local", workers=2)
    return root, sweep, execution, sr.collect(sweep, root, execution.report)


def test_table_round_trip(files, tmp_path):
    """TOML → table file → the same jobs; the yade-batch column format is what tables.py writes."""
    rows, table = sj.sweep_table(str(files["sweep"]), "lee1993", out_dir=tmp_path)
    assert table.exists() and len(read_table(table)) == 4
    from_toml = sj.build_sweep([str(files["sweep"])], "reference").jobs
    from_table = sj.build_sweep([str(table)], "reference").jobs
    assert from_toml == from_table and len(set(from_table)) == 4
    assert [j.label for j in from_table] == ["v_s=0.2", "v_s=0.5", "v_s=1.0", "v_s=2.0"]
    assert sr.label_params("Gamma=2,f=20") == {"Gamma": 2.0, "f": 20.0}
    stale = tmp_path / "stale.table"
    stale.write_text(table.read_text().replace("'v_s=0.2'", "'v_s=9.9'"))
    with pytest.raises(sj.SweepError, match="regenerate"):
        sj.build_sweep([str(stale)], "reference")


def test_local_sweep_results(local):
    root, sweep, execution, results = local
    assert execution.tasks_run == 4 and not execution.report.failed
    assert [r.status for r in results] == ["complete"] * 4
    assert all(r.n_done == 1 and np.isfinite(r.theta.mean) and np.isfinite(r.theta_block_se) for r in results)
    # θ comes from the snapshots (every 100 steps): the window runs from the transient to the last snapshot
    assert all(r.window == (100.0, float(100 * ((300 + 20 * k) // 100))) for k, r in enumerate(results))
    assert all(r.c_dmu is None for r in results)  # no vibration


def own_processes() -> list[int]:
    import psutil
    return [os.getpid()] + [p.pid for p in psutil.Process().children(recursive=True)]


def test_dask_matches_local_and_reports_failures(files, local):
    """A 2-worker loopback LocalCluster gives the local pool's table; a failing point is retried once and
    reported, the other point of its sweep completes."""
    client, cluster = ex.dask_client(None, 2)
    try:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        assert len(client.scheduler_info()["workers"]) == 2
        assert all(a.startswith("tcp://127.0.0.1:") for a in client.scheduler_info()["workers"])
        assert loopback_only(own_processes()) == []
        root = fresh_root(files, "dask")
        sweep = sj.build_sweep([str(files["sweep"])], "reference")
        execution = ex.run_sweep(sweep, root, "dask", address=client)
        assert execution.tasks_run == 4 and not execution.report.failed
        assert_same_table(table_of(sr.collect(sweep, root)), table_of(local[3]))
        assert loopback_only(own_processes()) == []

        bad = sj.build_sweep([str(files["fail"])], "reference")
        execution = ex.run_sweep(bad, root, "dask", address=client)
        failed = execution.report.failed
        assert [o.job.label for o in failed] == ["v_b=2000"] and failed[0].attempts == 2
        assert "overlap" in failed[0].message or "exit 1" in failed[0].message
        assert execution.tasks_run == 3  # good point, bad point, its retry
        statuses = [r.status for r in sr.collect(bad, root, execution.report)]
        assert statuses[0] == "complete" and statuses[1].startswith("failed")
    finally:
        client.close()
        cluster.close()


def test_killed_worker_loses_nothing(files, local):
    """Kill one worker process while it runs a task, after another point finished: the sweep completes,
    the finished point is not run again, and the table equals the local pool's."""
    root = fresh_root(files, "killed")
    sweep = sj.build_sweep([str(files["sweep"])], "reference")
    client, cluster = ex.dask_client(None, 2)
    killed, before = {}, {}

    def killer():
        deadline = time.time() + 60
        while time.time() < deadline and not killed:
            done = [j for j in sweep.jobs if j.done(root)]
            busy = {w: keys for w, keys in client.processing().items() if keys}
            if done and busy:
                for j in done:
                    before[j] = (j.run_dir(root) / "meta.json").stat().st_mtime_ns
                address = next(iter(busy))
                pid = client.run(os.getpid, workers=[address])[address]
                os.kill(pid, signal.SIGKILL)
                killed[address] = pid
                return
            time.sleep(0.05)

    thread = threading.Thread(target=killer)
    try:
        thread.start()
        execution = ex.run_sweep(sweep, root, "dask", address=client)
        thread.join()
    finally:
        client.close()
        cluster.close()
    assert killed, "no worker was killed (the sweep finished too fast?)"
    assert before and len(before) < 4
    assert not execution.report.failed and all(j.done(root) for j in sweep.jobs)
    for job, mtime in before.items():  # finished before the kill: untouched since
        assert (job.run_dir(root) / "meta.json").stat().st_mtime_ns == mtime
    assert_same_table(table_of(sr.collect(sweep, root)), table_of(local[3]))


def test_restart_skips_finished_points(files, local, capsys):
    """Run again: nothing is executed (no cluster either); with one run removed, exactly that one is run."""
    root, sweep, _, results = local
    again = ex.run_sweep(sweep, root, "dask")
    assert again.tasks_run == 0 and all(o.attempts == 0 for o in again.report.outcomes)
    assert ex.run_sweep(sweep, root, "local").tasks_run == 0
    victim = sweep.jobs[2]
    mtimes = {j: (j.run_dir(root) / "meta.json").stat().st_mtime_ns for j in sweep.jobs}
    shutil.rmtree(victim.run_dir(root))
    execution = ex.run_sweep(sweep, root, "local")
    assert execution.tasks_run == 1
    assert [o.job for o in execution.report.outcomes if o.attempts > 0] == [victim]
    assert all((j.run_dir(root) / "meta.json").stat().st_mtime_ns == mtimes[j] for j in sweep.jobs if j != victim)
    assert_same_table(table_of(sr.collect(sweep, root)), table_of(results))


def test_cli_writes_table_and_plot(files, local, capsys):
    root = local[0]
    table = root / "tables" / "sweep-test.table"
    assert table.exists()  # written by build_sweep(out_dir=root) when the TOML was converted
    rc = sw.cli([str(table), "--engine", "reference", "--executor", "local", "--out", str(root)])
    assert rc == 0
    out = capsys.readouterr()
    assert "v_s=2.0" in out.out and "0 task(s) run" in out.err
    csv_text = (root / "sweep-reference-lee1993.csv").read_text().splitlines()
    assert len(csv_text) == 5 and csv_text[0].startswith("sweep,point,label,param_v_s,engine,law,n_seeds,n_done")
    data = np.load(root / "sweep-reference-lee1993.npz")
    np.testing.assert_array_equal(data["theta_mean_deg"], [r.theta.mean for r in local[3]])
    assert (root / "sweep-reference-lee1993.png").stat().st_size > 1000


@pytest.mark.parametrize("argv, message", [
    (["--engine", "reference", "--executor", "yade-batch"], "YADE jobs only"),
    (["--engine", "reference", "--executor", "pool"], "unknown executor"),
    (["--engine", "reference", "--executor", "local=tcp://x:1"], "takes no address"),
    (["--engine", "reference", "--seeds", "7"], "no table lines"),
])
def test_cli_bad_input(files, tmp_path, capsys, argv, message):
    assert sw.cli([str(files["sweep"]), "--out", str(tmp_path / "o")] + argv) == 2
    assert message in capsys.readouterr().err


def test_cli_unknown_sweep(tmp_path, capsys):
    assert sw.cli(["no-such-sweep", "--engine", "reference", "--out", str(tmp_path)]) == 2
    assert "unknown sweep" in capsys.readouterr().err


def test_windows_sweeps_resolve():
    """The committed windows sweeps: Γ = 1..4 at 20 and 30 Hz, sidewalls fixed (bottom) or moving (box)."""
    import math
    from reference.scenes import load_scene
    for name, moving in (("windows-vibrated-bottom", ("bottom",)), ("windows-vibrated-box", ("bottom", "left", "right"))):
        sweep = sj.build_sweep([name], "reference")
        assert len(sweep.points()) == 8 and len(sweep.jobs) == 16
        for job in sweep.jobs[::2]:
            scene, p = load_scene(job.scene, job.override_dict), sr.label_params(job.label)
            for wall in ("bottom", "left", "right"):
                w = scene["walls"][wall]
                if wall in moving:
                    gamma = w["amplitude"][1] * (2 * math.pi * w["frequency"]) ** 2 / scene["gravity"]
                    assert w["motion"] == "sine" and w["frequency"] == p["f"] and abs(gamma - p["Gamma"]) < 1e-4
                else:
                    assert w["motion"] == "fixed"


@pytest.mark.yade
@needs_yade
def test_yade_local_sweep(files, local):
    """The YADE engine through the local pool (native Hertz–Mindlin, two short points)."""
    root = fresh_root(files, "yade")
    sweep = sj.build_sweep([str(files["sweep"])], "yade", "hertz-mindlin", points=[0, 1])
    execution = ex.run_sweep(sweep, root, "local")
    assert not execution.report.failed
    results = sr.collect(sweep, root)
    assert [r.status for r in results] == ["complete"] * 2
    assert all(r.engine == "yade" and np.isfinite(r.theta.mean) for r in results)


@pytest.mark.lammps
@needs_lammps
def test_lammps_sweep_on_the_local_pool_and_on_dask(files, local):
    """LAMMPS through the local pool and a loopback LocalCluster (two short points): every point complete from
    the reference's packing file, and the two executors' tables equal (LAMMPS runs serially, bit-reproducible)."""
    sweep = sj.build_sweep([str(files["sweep"])], "lammps", points=[0, 1])
    tables = []
    for executor in ("local", "dask"):
        root = fresh_root(files, f"lammps-{executor}")
        execution = ex.run_sweep(sweep, root, executor, workers=2)
        assert execution.tasks_run == 2 and not execution.report.failed
        results = sr.collect(sweep, root)
        assert [r.status for r in results] == ["complete"] * 2
        assert all(r.engine == "lammps" and r.law == "lee1993" and np.isfinite(r.theta.mean) for r in results)
        tables.append(table_of(results))
    assert_same_table(*tables)
    for job, ref in zip(sweep.jobs, local[1].jobs):  # the reference's packing of the same point, none settled anew
        assert job.packing_file(root) == ref.packing_file(root)
    assert len(list((root / "packings").glob("*.npz"))) == 1


def test_batch_size_splits_reference_batches():
    """--batch-size K cuts the vectorised batches (a blow-up fails its whole batch) into pieces of <= K runs."""
    jobs = sj.build_sweep(["windows-vibrated-bottom"], "reference").jobs
    assert [len(b) for b in jobmod.reference_batches(jobs)] == [7, 7, 2]  # 6000 discs at most, 800 each
    assert [len(b) for b in jobmod.reference_batches(jobs, 3)] == [3, 3, 1, 3, 3, 1, 2]
    assert len(jobmod.reference_batches(jobs, 1)) == 16


def test_table_values_are_literals_never_evaluated(tmp_path):
    """The one table reader (also the yade-batch launcher's) parses literals; an expression is refused."""
    from yade_scenes.batch.launch import BatchUnavailable, table_out_dirs
    marker = tmp_path / "evaluated"
    table = tmp_path / "t.table"
    table.write_text(f"sweep point seed out\n'sweep-mu-pw' 0 1 __import__('pathlib').Path('{marker}').touch()\n")
    with pytest.raises(BatchUnavailable, match="not a literal"):
        table_out_dirs(table)
    assert not marker.exists()
    table.write_text("sweep point seed out\n'sweep-mu-pw' 0 1 'runs/a'\n")
    assert table_out_dirs(table, tmp_path) == [tmp_path / "runs" / "a"]


def test_a_job_resolves_its_scene_once(files, monkeypatch):
    """Packing file, batch signature and cost all read the one resolved scene of the Job."""
    calls = []
    real = jobmod.load_scene
    monkeypatch.setattr(jobmod, "load_scene", lambda *a: calls.append(a) or real(*a))
    job = jobmod.Job.make("reference", "lee1993", str(files["dir"] / "scene.toml"), 1, {"run.steps": 200})
    job.packing_file(files["dir"])
    jobmod.batch_signature(job)
    jobmod.task_cost([job, job])
    assert job.resolved()["run"]["steps"] == 200 and len(calls) == 1
