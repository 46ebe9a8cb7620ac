"""The benchmark's measurements: the timing helpers, one function per group of cases (each takes the
:class:`compare.bench.Bench` in progress and adds its cases), and the scaling worker and profile that also run
in child processes. The cases and what each times: :mod:`compare.bench.suite`.
"""
from __future__ import annotations

import cProfile
import io
import json
import os
import pstats
import resource
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from compare.bench.report import SWEEP
from compare.execution.jobs import PYTHON, ROOT, child_env, toml_value

TIMING_ONLY = {"observables.transient_steps": 0, "observables.window_steps": 0}


# -- timing helpers -------------------------------------------------------------------------------------------
def load1() -> float:
    """The 1-minute load average now."""
    return round(os.getloadavg()[0], 2)


def repeated(repeat: int, fn) -> dict:
    """``fn()`` (which returns seconds) ``repeat`` times: the times (s) and the 1-minute load average before the
    first and after the last."""
    start = load1()
    times = [float(fn()) for _ in range(max(1, repeat))]
    return {"times": times, "loadavg": [start, load1()]}


def spread(times: list[float]) -> tuple[float, float, float]:
    """(median, min, max) of repeated wall-clock times (s); the median of an even count is the mean of the two
    middle values."""
    return float(np.median(times)), float(min(times)), float(max(times))


def case(name, scene, engine, law, integrator, n, b, steps, run, timing, note="") -> dict:
    """One case entry; ``run`` is :func:`repeated`'s result. Rates come from the median wall-clock; the rates of
    the slowest and fastest repeat are kept beside it."""
    med, lo, hi = spread(run["times"])
    work = n * b * steps
    return {"case": name, "scene": scene, "engine": engine, "law": law, "integrator": integrator, "N": int(n),
            "B": int(b), "steps": int(steps), "wall_clock_s": med, "wall_clock_min_s": lo, "wall_clock_max_s": hi,
            "particle_steps_per_s": work / med, "particle_steps_per_s_range": [work / hi, work / lo],
            "repeats": len(run["times"]), "all_wall_clock_s": run["times"], "loadavg": run["loadavg"],
            "timing": timing, "note": note}


def reference_single(scene: dict, pk: dict, steps: int, work: Path) -> float:
    from reference import engine
    scene = {**scene, "run": {**scene["run"], "steps": steps}}
    out = Path(tempfile.mkdtemp(dir=work, prefix="ref-"))
    t0 = time.perf_counter()
    engine.run(scene, pk["radius"], pk["pos"], pk["vel"], out, "lee1993", "gear5")
    dt = time.perf_counter() - t0
    shutil.rmtree(out, ignore_errors=True)
    return dt


def reference_batch(members: list, work: Path) -> float:
    from reference import engine
    out = Path(tempfile.mkdtemp(dir=work, prefix="refb-"))
    ms = [engine.Member(m.scene, m.radius, m.pos, m.vel, out / f"m{k}", m.seed) for k, m in enumerate(members)]
    t0 = time.perf_counter()
    engine.run_batch(ms, "lee1993", "gear5")
    dt = time.perf_counter() - t0
    shutil.rmtree(out, ignore_errors=True)
    return dt


def timing_overrides(overrides: dict) -> dict:
    """``overrides`` for a timed run: its observables windows replaced by :data:`TIMING_ONLY` (a run of a few
    thousand steps is timed, never analysed, and fits none of the scenes' windows)."""
    return {**{k: v for k, v in overrides.items() if not k.startswith("observables.")}, **TIMING_ONLY}


def timing_sweep(directory: Path) -> Path:
    """The benchmark's sweep as a ``.toml`` in ``directory``: :data:`SWEEP` with :func:`timing_overrides`
    (what a yade-batch table line, which carries only ``steps``, needs to resolve a short run)."""
    from reference.scenes import load_sweep
    sweep = load_sweep(SWEEP)
    lines = [f"name = {toml_value(SWEEP)}", f"base = {toml_value(sweep['base'])}",
             f"seeds = {toml_value(sweep['seeds'])}", "", "[set]"]
    lines += [f"{toml_value(k)} = {toml_value(v)}" for k, v in timing_overrides(sweep.get("set", {})).items()]
    for point in sweep["points"]:
        inner = ", ".join(f"{toml_value(k)} = {toml_value(v)}" for k, v in point.get("set", {}).items())
        lines += ["", "[[points]]", f"label = {toml_value(point['label'])}", f"set = {{ {inner} }}"]
    path = Path(directory) / f"{SWEEP}-timing.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def yade_run(scene_name: str, law: str, pk_file: Path, steps: int, work: Path) -> float:
    """One ``python3 -m yade_scenes run`` of ``steps`` steps; returns YADE's stepping time (s) from meta.json."""
    from reference.outputs import read_meta
    out = Path(tempfile.mkdtemp(dir=work, prefix=f"yade-{law}-")) / "run"
    cmd = [PYTHON, "-m", "yade_scenes", "run", scene_name, "--law", law, "--packing", str(pk_file), "--steps",
           str(steps), "--threads", "1", "--quiet", "--out", str(out)]
    for key, value in TIMING_ONLY.items():
        cmd += ["--set", f"{key}={value}"]
    proc = subprocess.run(cmd, cwd=ROOT, env=child_env(), capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"yade_scenes run failed (rc {proc.returncode}): {proc.stderr[-1500:]}")
    meta = read_meta(out)
    shutil.rmtree(out.parent, ignore_errors=True)
    return float(meta["stepping_s"])


def yade_bare_run(scene_name: str, pk_file: Path, steps: int) -> float:
    """One ``python3 -m yade_scenes.bare`` of ``steps`` steps; returns its O.run time (s)."""
    proc = subprocess.run([PYTHON, "-m", "yade_scenes.bare", scene_name, str(pk_file), str(steps)], cwd=ROOT,
                          env=child_env(), capture_output=True, text=True)
    lines = [x for x in proc.stdout.splitlines() if x.startswith("{")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"yade_scenes.bare failed (rc {proc.returncode}): {proc.stderr[-1500:]}")
    return float(json.loads(lines[-1])["stepping_s"])


# -- the groups -----------------------------------------------------------------------------------------------
def group_reference(bench) -> None:
    for name in bench.cfg["scenes"]:
        scene, _, pk = bench.scene_packing(name)
        steps = bench.cfg["ref_steps"][name]
        run = repeated(bench.cfg["repeat"], lambda: reference_single(scene, pk, steps, bench.work))
        bench.add(case("ref-single", name, "reference", "lee1993", "gear5", len(pk["radius"]), 1, steps, run,
                      "engine.run (sampling + run directory included)"))


def group_yade(bench) -> None:
    """yade-bare and yade-native (hertz-mindlin) on each scene, their repeats interleaved (bare, native, bare,
    ...) so that a change of the machine's load falls on both alike."""
    steps_of = bench.cfg["yade_steps"]
    for name in bench.cfg["scenes"]:
        _, path, pk = bench.scene_packing(name)
        steps, times = steps_of[name], {"bare": [], "native": []}
        start = load1()
        for _ in range(max(1, bench.cfg["repeat"])):
            times["bare"].append(yade_bare_run(name, path, steps))
            times["native"].append(yade_run(name, "hertz-mindlin", path, steps, bench.work))
        load = [start, load1()]
        n = len(pk["radius"])
        bench.add(case("yade-bare", name, "yade", "hertz-mindlin", "leapfrog (NewtonIntegrator)", n, 1, steps,
                       {"times": times["bare"], "loadavg": load},
                       "python3 -m yade_scenes.bare: O.run only, no per-step Python, YADE's default Verlet distance"))
        bench.add(case("yade-native", name, "yade", "hertz-mindlin", "leapfrog (NewtonIntegrator)", n, 1, steps,
                       {"times": times["native"], "loadavg": load},
                       "meta stepping_s: O.run only, OMP_NUM_THREADS=1, sampler included",
                       "repeats interleaved with yade-bare"))


def group_yade_lee(bench) -> None:
    for name in bench.cfg["scenes"]:
        _, path, pk = bench.scene_packing(name)
        steps = bench.cfg["yade_lee_steps"][name]
        run = repeated(bench.cfg["repeat"], lambda: yade_run(name, "lee1993", path, steps, bench.work))
        bench.add(case("yade-lee", name, "yade", "lee1993", "leapfrog (NewtonIntegrator)", len(pk["radius"]), 1,
                       steps, run, "meta stepping_s: O.run only, OMP_NUM_THREADS=1, sampler included"))


def group_batch(bench) -> None:
    from reference import engine
    from reference.packing import load_packing
    b, steps = bench.cfg["batch_B"], bench.cfg["batch_steps"]
    members = []
    for m, scene, path in bench.sweep_packings(b):
        scene = {**scene, "run": {**scene["run"], "steps": steps}}
        pk = load_packing(path, scene)
        members.append(engine.Member(scene, pk["radius"], pk["pos"], pk["vel"], Path("."), m["seed"]))
    n = len(members[0].radius)
    run = repeated(bench.cfg["repeat"], lambda: reference_batch(members, bench.work))
    bench.add(case("ref-batch", SWEEP, "reference", "lee1993", "gear5", n, b, steps, run,
                  "engine.run_batch, one process", f"{b} systems: sweep points x seeds"))


def group_sweep(bench) -> None:
    """The same short sweep runs on both cores: two reference batch processes, then one yade-batch -j 2."""
    jobs, steps = bench.cfg["sweep_jobs"], bench.cfg["sweep_steps"]
    runs = bench.sweep_packings(jobs)
    n = runs[0][1]["box"]["n"]
    run = repeated(bench.cfg["repeat"], lambda: reference_sweep(runs, steps, bench.work))
    bench.add(case("sweep-ref", SWEEP, "reference", "lee1993", "gear5", n, jobs, steps, run,
                  "2 x 'python3 -m reference batch' (jobs/2 members each) in parallel; process start included"))
    yade_batch_sweep(bench, runs, steps, n)


def reference_sweep(runs: list, steps: int, work: Path) -> float:
    """Wall-clock s of two ``python3 -m reference batch`` processes in parallel, half of ``runs`` each."""
    root = Path(tempfile.mkdtemp(dir=work, prefix="sweep-ref-"))
    specs = []
    for half in range(2):
        spec = {"law": "lee1993", "integrator": "gear5",
                "members": [{"scene": m["base"], "overrides": timing_overrides({**m["overrides"], "run.steps": steps}),
                             "seed": m["seed"], "packing": str(path), "out": str(root / f"p{m['point']}-s{m['seed']}")}
                            for m, _, path in runs[half::2]]}
        specs.append(root / f"spec{half}.json")
        specs[-1].write_text(json.dumps(spec))
    t0 = time.perf_counter()
    procs = [subprocess.Popen([PYTHON, "-m", "reference", "batch", str(s), "--quiet"], cwd=ROOT, env=child_env(),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for s in specs]
    results = [p.communicate() for p in procs]
    dt = time.perf_counter() - t0
    for p, (_, err) in zip(procs, results):
        if p.returncode != 0:
            raise RuntimeError(f"reference batch failed (rc {p.returncode}): {err[-1500:]}")
    shutil.rmtree(root, ignore_errors=True)
    return dt


def yade_batch_sweep(bench, runs: list, steps: int, n: int) -> None:
    """One yade-batch -j 2 of the same runs (native law), packings pre-placed in each job's out."""
    from yade_scenes.batch.tables import format_table
    if shutil.which("yade-batch") is None and shutil.which("yade-double-batch") is None:
        raise RuntimeError("yade-batch not installed")
    root = Path(tempfile.mkdtemp(dir=bench.work, prefix="sweep-yade-"))
    sweep = str(timing_sweep(root))
    rows = []
    for m, _, path in runs:
        out = root / f"p{m['point']}-s{m['seed']}"
        out.mkdir(parents=True)
        shutil.copy(path, out / "packing.npz")
        rows.append({"description": f"bench-p{m['point']}-s{m['seed']}", "sweep": sweep, "point": m["point"],
                     "label": m["label"], "seed": m["seed"], "law": "hertz-mindlin", "steps": steps,
                     "out": str(out)})
    table = root / "bench.table"
    table.write_text(format_table(rows, SWEEP, "compare/bench/suite.py"))
    start = load1()
    t0 = time.perf_counter()
    proc = subprocess.run([PYTHON, "-m", "yade_scenes", "batch", str(table), "-j", "2", "--log-dir",
                           str(root / "logs")], cwd=ROOT, env=child_env(), capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"yade_scenes batch failed (rc {proc.returncode}): {proc.stderr[-1500:]}")
    from reference.outputs import read_meta
    stepping = sum(float(read_meta(r["out"])["stepping_s"]) for r in rows)
    bench.extra["yade_batch_stepping_s_sum"] = stepping
    bench.add(case("sweep-yade-batch", SWEEP, "yade", "hertz-mindlin", "leapfrog (NewtonIntegrator)", n, len(runs),
                  steps, {"times": [dt], "loadavg": [start, load1()]},
                  "'python3 -m yade_scenes batch TABLE -j 2' (yade-batch), whole command (once: its jobs are its repeats)",
                  f"sum of the jobs' O.run stepping: {stepping:.1f} s"))
    shutil.rmtree(root, ignore_errors=True)


def group_lammps(bench) -> None:
    from compare.lammps import engine as lammps
    if lammps.executable() is None:
        raise RuntimeError("lmp not installed")
    bench.extra["lammps_version"] = lammps.version()
    for name in bench.cfg["scenes"]:
        scene, _, pk = bench.scene_packing(name)
        steps = bench.cfg["lammps_steps"][name]
        def once() -> float:
            work = Path(tempfile.mkdtemp(dir=bench.work, prefix="lmp-"))
            r = lammps.speed_peer(work, scene, pk["radius"], pk["pos"], pk["vel"], steps)
            if r["atoms"] != len(pk["radius"]):
                raise RuntimeError(f"LAMMPS lost atoms: {r['atoms']} of {len(pk['radius'])}")
            shutil.rmtree(work, ignore_errors=True)
            return r["loop_s"]
        run = repeated(bench.cfg["repeat"], once)
        bench.add(case("lammps", name, "lammps", "granular hertz+linear_history", "velocity-Verlet (fix nve)",
                      len(pk["radius"]), 1, steps, run, "LAMMPS 'Loop time' (run only), serial",
                      "speed peer, not a physics match"))


def scaling_spec(n: int, cfg: dict) -> dict:
    """What the scaling worker runs at N = n: a box of width 3 cm at N <= 150, else n/80 cm (16 rows of discs, so
    that the walls' share stays small), timed over scaling_particle_steps / n steps (at least 300) and settled
    for at most scaling_settle steps and at most 2e7 particle-steps (a short settling of the big boxes)."""
    return {"n": n, "width": 3.0 if n <= 150 else n / 80.0,
            "steps": max(300, int(cfg["scaling_particle_steps"] / n)),
            "settle": max(100, min(cfg["scaling_settle"], int(2e7 / n))), "seed": 1}


def group_scaling(bench) -> None:
    rows = []
    for n in bench.cfg["scaling_N"]:
        spec = scaling_spec(n, bench.cfg)
        code = ("import json, sys; from compare.bench.cases import scaling_worker; "
                "print('@@' + json.dumps(scaling_worker(json.loads(sys.argv[1]))))")
        start = load1()
        proc = subprocess.run([PYTHON, "-c", code, json.dumps(spec)], cwd=ROOT, env=child_env(), capture_output=True,
                              text=True)
        line = [x for x in proc.stdout.splitlines() if x.startswith("@@")]
        if proc.returncode != 0 or not line:
            raise RuntimeError(f"scaling worker N={n} failed: {proc.stderr[-1500:]}")
        row = json.loads(line[0][2:])
        rows.append(row)
        bench.log(f"scaling N={n:<6d} W={spec['width']:<6g} {row['us_per_particle_step']:.3f} us/particle-step, "
                  f"{row['contacts_per_disc']:.2f} contacts/disc, maxrss {row['maxrss_mb']:.0f} MB")
        bench.add(case("scaling", f"asym-shear W={spec['width']:g}", "reference", "lee1993", "gear5", n, 1,
                       row["steps"], {"times": row["times"], "loadavg": [start, load1()]},
                       "Simulation.advance in a child process (3 chunks)",
                       f"lattice packing settled {row['settle_steps']} steps"))
    bench.extra["scaling"] = relative_costs(rows)


def relative_costs(rows: list[dict], base_n: int = 1000) -> list[dict]:
    """``rows`` with ``relative_cost``: µs per particle-step over that of the row N = base_n (the first row
    when there is none), and ``flat``: within ±30 % of it (None for rows below base_n)."""
    base = next((r for r in rows if r["N"] == base_n), rows[0])
    for r in rows:
        r["relative_cost"] = r["us_per_particle_step"] / base["us_per_particle_step"]
        r["flat"] = None if r["N"] < base["N"] else bool(abs(r["relative_cost"] - 1.0) <= 0.3)
    return rows


def group_profile(bench) -> None:
    prof = {}
    for name in bench.cfg["scenes"]:
        scene, _, pk = bench.scene_packing(name)
        prof[name] = profile_reference(scene, pk, bench.cfg["profile_steps"])
    bench.extra["profile"] = prof


# -- scaling worker and profile (also used in child processes) -------------------------------------------------
def rss_mb() -> float:
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2 ** 20
    except OSError:
        return float("nan")


def scaling_worker(spec: dict) -> dict:
    """Lattice packing of N discs in asym-shear with width W, settle briefly, then time lee1993 + gear5."""
    import tracemalloc
    from reference.engine import Simulation
    from reference.packing import rows_packing
    from reference.scenes import load_scene
    n, width, steps = int(spec["n"]), float(spec["width"]), int(spec["steps"])
    scene = load_scene("asym-shear", {"box.n": n, "box.width": width})
    rss_import = rss_mb()
    t0 = time.perf_counter()
    pk = rows_packing(scene, int(spec["seed"]), int(spec["settle"]))
    settle_s = time.perf_counter() - t0
    sim = Simulation(scene, pk["radius"], pk["pos"], pk["vel"], "lee1993", "gear5")
    sim.advance(10)
    chunk = steps
    times = []
    for _ in range(3):
        t1 = time.perf_counter()
        sim.advance(chunk)
        times.append(time.perf_counter() - t1)
    sim.check()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    sim.advance(5)
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    med = float(np.median(times))
    return {"N": n, "width": width, "steps": chunk, "times": times, "settle_steps": int(spec["settle"]),
            "settle_s": settle_s, "us_per_particle_step": med / (n * chunk) * 1e6,
            "particle_steps_per_s": n * chunk / med,
            "contacts_per_disc": float(sim.evaluation.n_contacts.sum()) / n,
            "candidates_per_disc": len(sim.field.neighbours.i) / n,
            "neighbour_builds": sim.field.neighbours.builds,
            "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "rss_after_import_mb": rss_import, "tracemalloc_step_peak_mb": peak / 2 ** 20}


def profile_reference(scene: dict, pk: dict, steps: int, top: int = 14) -> dict:
    """cProfile of ``steps`` lee1993 + gear5 steps (Simulation.advance); the top functions by own time."""
    from reference.engine import Simulation
    sim = Simulation(scene, pk["radius"], pk["pos"], pk["vel"], "lee1993", "gear5")
    sim.advance(20)
    prof = cProfile.Profile()
    prof.enable()
    sim.advance(steps)
    prof.disable()
    stats = pstats.Stats(prof, stream=io.StringIO())
    total = stats.total_tt
    rows = []
    for (file, line, func), (cc, nc, tt, ct, _) in stats.stats.items():
        where = f"{Path(file).parent.name}/{Path(file).name}:{line}({func})" if file != "~" else func
        rows.append({"function": where, "calls": nc, "tottime_s": tt, "cumtime_s": ct,
                     "share": tt / total if total else 0.0})
    rows.sort(key=lambda r: -r["tottime_s"])
    return {"N": len(pk["radius"]), "steps": steps, "total_s": total, "us_per_step": total / steps * 1e6,
            "top": rows[:top]}
