"""LAMMPS in the job layer (compare/execution/jobs.py): its jobs, their command, packing file and scheduling weight,
the sweeps' law rule, and one small job run through ``execute`` beside the reference from the same packing.

The unit tests build jobs and commands only; the end-to-end test (marked ``lammps``, skipped without ``lmp``) runs
the 40-disc sheared scene of the sweep tests for 300 steps in LAMMPS and in the reference (truncated history).
"""
import json

import numpy as np
import pytest

from compare import measured
from compare.execution import jobs as jobmod
from compare.execution import sweep_jobs as sj
from reference.outputs import Recorder, read_meta
from tests.support.lammps import needs_lammps
from tests.support.sweeps import SWEEP_SCENE, sweep_text

SHEAR = {"walls.left.velocity": [0.0, -10.0], "walls.right.velocity": [0.0, 10.0]}


def lammps_job(scene="asym-shear", seed=1, over=SHEAR, **kw):
    return jobmod.Job.make("lammps", "lee1993", scene, seed, over, **kw)


def test_a_lammps_job_runs_eq1_with_the_truncated_history_in_its_own_run_directory():
    job = lammps_job(integrator="gear5")  # LAMMPS steps with velocity-Verlet whatever is asked
    assert job.integrator == "velocity-verlet" and job.override_dict["options.shear_history"] == "truncated"
    assert job.resolved()["options"]["shear_history"] == "truncated"
    assert job.run_dir("/r").parent.name == "lammps-lee1993"
    given = lammps_job(over={**SHEAR, "options.shear_history": "total"})  # kept: compare lammps run refuses it
    assert given.override_dict["options.shear_history"] == "total" and given.key() != job.key()


def test_every_engine_and_shear_history_of_a_scene_point_shares_one_packing_file():
    """Settling ignores options.shear_history (reference.packing.SETTLE_SHEAR_HISTORY): the file and the command
    that makes it are the same for LAMMPS, the reference with either history, and YADE; another seed or box is not."""
    ref = jobmod.Job.make("reference", "lee1993", "asym-shear", 1, SHEAR, "leapfrog")
    trunc = jobmod.Job.make("reference", "lee1993", "asym-shear", 1, {**SHEAR, "options.shear_history": "truncated"})
    yade = jobmod.Job.make("yade", "hertz-mindlin", "asym-shear", 1, SHEAR)
    same = {j.packing_file("/r") for j in (lammps_job(), ref, trunc, yade)}
    assert len(same) == 1
    assert {tuple(jobmod.pack_command(j, "/r")) for j in (lammps_job(), ref, trunc)} == {
        tuple(jobmod.pack_command(ref, "/r"))}
    assert "options.shear_history" not in " ".join(jobmod.pack_command(lammps_job(), "/r"))
    assert lammps_job(seed=2).packing_file("/r") not in same
    assert lammps_job(over={**SHEAR, "box.n": 120}).packing_file("/r") not in same
    # a default-history job's digest: its PACKING_KEYS parts as resolved
    scene = ref.resolved()
    old = jobmod.hashlib.sha256(json.dumps({k: scene[k] for k in jobmod.PACKING_KEYS}, sort_keys=True)
                                .encode()).hexdigest()[:10]
    assert ref.packing_file("/r").name == f"{old}-s1.npz"


def test_the_lammps_command_runs_the_job_from_its_packing_file():
    job = lammps_job(seed=3)
    command = jobmod.lammps_command(job, "/r")
    assert command[:7] == [jobmod.PYTHON, "-m", "compare", "lammps", "run", "asym-shear", "--law"]
    words = dict(zip(command[6::2], command[7::2]))
    assert words["--law"] == "lee1993" and words["--seed"] == "3"
    assert words["--packing"] == str(job.packing_file("/r")) and words["--out"] == str(job.run_dir("/r"))
    sets = [command[k + 1] for k, w in enumerate(command) if w == "--set"]
    assert sets == ['options.shear_history="truncated"', "walls.left.velocity=[0.0, -10.0]",
                    "walls.right.velocity=[0.0, 10.0]"]
    assert [cmd for _, cmd in jobmod.tasks([job], "/r")] == [command]


def test_a_stopped_lammps_run_is_cleared_before_it_runs_again_and_nothing_else_is(tmp_path):
    """LAMMPS has no --resume: a run directory it left failed (or running) is removed by tasks(); a directory no
    engine wrote is left alone, and so is a stopped reference run (the reference resumes)."""
    stopped, foreign = lammps_job(seed=1), lammps_job(seed=2)
    ref = jobmod.Job.make("reference", "lee1993", "asym-shear", 1, SHEAR)
    for job, engine in ((stopped, "lammps"), (ref, "reference")):
        scene = job.resolved()
        recorder = Recorder(job.run_dir(tmp_path), {"engine": engine, "engine_version": "0", "law": "lee1993",
                                                    "options": scene["options"], "integrator": {"name": "x"},
                                                    "scene": scene, "seed": 1, "steps": 10, "dt": 5e-5,
                                                    "packing": {}},
                            np.full(scene["box"]["n"], 0.05))
        recorder.start()
        recorder.fail("interrupted (Ctrl-C or SIGTERM)")
    foreign.run_dir(tmp_path).mkdir(parents=True)
    (foreign.run_dir(tmp_path) / "mine.txt").write_text("not a run")
    jobmod.tasks([stopped, foreign, ref], tmp_path)
    assert not stopped.run_dir(tmp_path).exists()
    assert (foreign.run_dir(tmp_path) / "mine.txt").exists() and (ref.run_dir(tmp_path) / "meta.json").exists()


def test_the_scheduler_weighs_a_lammps_run_by_its_measured_job_speed():
    """Against YADE's native law (weight 1): the native speed over LAMMPS's measured job speed; a scene not
    measured takes the slowest measured LAMMPS speed."""
    native = jobmod.Job.make("yade", "hertz-mindlin", "asym-shear", 1, SHEAR)
    ratio = jobmod.task_cost([lammps_job()]) / jobmod.task_cost([native])
    assert ratio == pytest.approx(measured.hook_cost("asym-shear").native / measured.lammps_cost("asym-shear").rate)
    assert 1 < ratio < 10  # 1.73e6 / 4.3e5: LAMMPS's job a few times YADE's native step
    entries = measured.read()["lammps_jobs"]
    slowest = min(entries, key=lambda s: entries[s]["particle_steps_per_s"])
    assert measured.lammps_cost("mono-shear") == measured.lammps_cost(slowest) == measured.lammps_cost(None)


def test_the_benchmark_keeps_the_lammps_job_speeds_when_it_rewrites_the_file(tmp_path):
    path = tmp_path / "measured.json"
    path.write_text(json.dumps({"scenes": {}, "lammps_jobs": measured.read()["lammps_jobs"]}))
    case = {"scene": "asym-shear", "N": 150, "steps": 100, "repeats": 3, "loadavg": [1.0, 1.1]}
    measured.record([{**case, "case": "yade-native", "particle_steps_per_s": 2e6},
                     {**case, "case": "yade-lee", "particle_steps_per_s": 2e5}], {"cpu": "c", "cores": 2}, path)
    assert measured.lammps_cost("asym-shear", path) == measured.lammps_cost("asym-shear")
    measured.read.cache_clear()


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("lammps-sweep")
    (d / "scene.toml").write_text(SWEEP_SCENE)
    path = d / "sweep-test.toml"
    path.write_text(sweep_text(d / "scene.toml", [(0.5, 300)]))
    return path


def test_a_lammps_sweep_runs_lee1993_and_refuses_another_law(sweep_file):
    job = sj.build_sweep([str(sweep_file)], "lammps").jobs[0]
    assert (job.engine, job.law, job.integrator) == ("lammps", "lee1993", "velocity-verlet")
    with pytest.raises(sj.SweepError, match="runs lee1993 only: give --law lee1993"):
        sj.build_sweep([str(sweep_file)], "lammps", "hertz-mindlin")


@pytest.mark.lammps
@needs_lammps
def test_execute_runs_a_lammps_job_beside_the_reference_from_one_packing(sweep_file, tmp_path):
    """One packing settled for both; both complete; a second execute runs nothing; a LAMMPS run left failed is run
    again from its start in one try; a job LAMMPS refuses fails (two tries) without sinking the others."""
    base = sj.build_sweep([str(sweep_file)], "lammps").jobs[0]
    ref = jobmod.Job.make("reference", "lee1993", base.scene, 1, {**base.override_dict}, "leapfrog")
    report = jobmod.execute([base, ref], tmp_path)
    assert not report.failed and base.done(tmp_path) and ref.done(tmp_path)
    assert len(list((tmp_path / "packings").glob("*.npz"))) == 1
    metas = [read_meta(j.run_dir(tmp_path)) for j in (base, ref)]
    assert metas[0]["engine"] == "lammps" and metas[0]["packing"]["hash"] == metas[1]["packing"]["hash"]
    assert metas[0]["options"]["shear_history"] == metas[1]["options"]["shear_history"] == "truncated"
    assert jobmod.execute([base, ref], tmp_path).tasks_run == 0

    meta_file = base.run_dir(tmp_path) / "meta.json"
    meta_file.write_text(json.dumps({**metas[0], "status": "failed", "error": "interrupted (Ctrl-C or SIGTERM)"}))
    bad = jobmod.Job.make("lammps", "lee1993", base.scene, 1, {**base.override_dict, "options.shear_history": "total"})
    report = jobmod.execute([base, bad], tmp_path)
    outcome = {o.job: o for o in report.outcomes}
    assert outcome[base].ok and outcome[base].attempts == 1 and read_meta(base.run_dir(tmp_path))["status"] == "complete"
    assert not outcome[bad].ok and outcome[bad].attempts == 2 and "no LAMMPS counterpart" in outcome[bad].message


def test_the_tier2_sets_of_the_lammps_questions_run_the_truncated_history_from_the_shared_packings():
    """ref-lf-trunc and lammps (compare/crossval/questions.py): the truncated history in both, each seed from the
    packing file of ref-lf and yade-hm, and the lammps-engine question compares exactly these two."""
    from compare.crossval.questions import PRESET_SETS, QUESTIONS, set_jobs
    over = {**SHEAR, "run.steps": 12000}
    jobs = {k: set_jobs(PRESET_SETS[k], "asym-shear", 2, over) for k in ("ref-lf", "yade-hm", "ref-lf-trunc", "lammps")}
    for k in ("ref-lf-trunc", "lammps"):
        assert [j.resolved()["options"]["shear_history"] for j in jobs[k]] == ["truncated"] * 2
    assert jobs["ref-lf"][0].resolved()["options"]["shear_history"] == "total"
    for seed in range(2):
        assert len({js[seed].packing_file("/r") for js in jobs.values()}) == 1
    assert len({js[0].run_dir("/r") for js in jobs.values()}) == 4
    q = QUESTIONS["lammps-engine"]
    assert (q.a, q.b) == ("ref-lf-trunc", "lammps") and QUESTIONS["lammps-vs-yade-native"].b == "yade-hm"
