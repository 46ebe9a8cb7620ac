"""Speed benchmark of the reference solver against YADE 2023.02a and LAMMPS, measured side by side in one run.

``/usr/bin/python3 -m compare.bench [--quick] --out DIR`` (or ``python3 -m compare bench`` once registered:
:func:`add_arguments`, :func:`main`) writes ``DIR/bench.json`` (one entry per case: scene, engine, law, N, B,
steps, wall_clock_s, particle_steps_per_s) and ``DIR/bench.md`` (tables, ratios, targets, scaling, profile).

Cases:

* ``ref-single``: the reference, lee1993 + gear5, one system, on asym-shear (N = 150) and vibrated-bottom (N = 800),
  through :func:`reference.engine.run` (with its sampling and run directory, as a user runs it);
* ``yade-native`` / ``yade-lee``: ``python3 -m yade_scenes run SCENE --law hertz-mindlin|lee1993`` from the same
  packing files, OMP_NUM_THREADS=1; the time is YADE's stepping time from meta.json (``stepping_s``: build,
  module import and process start excluded; sampling included, as for the reference);
* ``ref-batch``: the reference, B = 32 systems of 150 discs (the μ_pw sweep points × seeds) in one vectorised
  step (:func:`reference.engine.run_batch`), one process (one core);
* ``sweep-ref`` / ``sweep-yade-batch``: the same 32 short sweep runs, both cores: two ``python3 -m reference batch``
  processes of 16 members each, against ``python3 -m yade_scenes batch TABLE -j 2`` (yade-batch, 32 native jobs);
  wall-clock of the whole command, process start included;
* ``lammps``: ``lmp -in`` (serial) on the same scenes and packings, a speed peer (see :mod:`compare.bench_lammps`).

Every timed case runs ``repeat`` times (3, 1 with ``--quick``) and keeps the best. Particle-steps/s =
N · B · steps / wall-clock. ``scaling`` runs lee1993 + gear5 for N = 150 … 20000 in child processes (lattice
packings with jitter, settled briefly; ru_maxrss and tracemalloc peak), ``profile`` is cProfile of 1000 steps.
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import platform
import pstats
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from compare.jobs import child_env

REPO = Path(__file__).resolve().parents[1]
PY = "/usr/bin/python3" if Path("/usr/bin/python3").exists() else sys.executable
SCENES = ("asym-shear", "vibrated-bottom")
SWEEP = "sweep-mu-pw"
GROUPS = ("reference", "yade", "yade-lee", "batch", "sweep", "lammps", "scaling", "profile")
CASE_KEYS = ("case", "scene", "engine", "law", "integrator", "N", "B", "steps", "wall_clock_s",
             "particle_steps_per_s", "repeats", "all_wall_clock_s", "timing", "note")

FULL = {"repeat": 3, "packing_mode": "settled",
        "ref_steps": {"asym-shear": 4000, "vibrated-bottom": 2000},
        "yade_steps": {"asym-shear": 20000, "vibrated-bottom": 4000},
        "yade_lee_steps": {"asym-shear": 1000, "vibrated-bottom": 200},
        "lammps_steps": {"asym-shear": 20000, "vibrated-bottom": 5000},
        "batch_B": 32, "batch_steps": 5000, "sweep_jobs": 32, "sweep_steps": 5000,
        "scaling_N": [150, 1000, 5000, 20000], "scaling_particle_steps": 1_500_000, "scaling_settle": 2000,
        "profile_steps": 1000}
QUICK = {"repeat": 1, "packing_mode": "lattice",
         "ref_steps": {"asym-shear": 2000, "vibrated-bottom": 600},
         "yade_steps": {"asym-shear": 5000, "vibrated-bottom": 1000},
         "yade_lee_steps": {"asym-shear": 200, "vibrated-bottom": 40},
         "lammps_steps": {"asym-shear": 10000, "vibrated-bottom": 2000},
         "batch_B": 32, "batch_steps": 1000, "sweep_jobs": 8, "sweep_steps": 2000,
         "scaling_N": [150, 1000, 5000], "scaling_particle_steps": 500_000, "scaling_settle": 1000,
         "profile_steps": 300}

TARGETS = (
    ("ref/yade-native (vibrated-bottom)", ">=", 1.0),
    ("ref-batch per core/lammps (N=150)", ">=", 1.0),
    ("sweep wall-clock ref/yade-batch", "<=", 0.5),
    ("ref/yade-lee (asym-shear)", ">=", 30.0),
    ("ref/yade-lee (vibrated-bottom)", ">=", 30.0),
)


# -- command line ---------------------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="directory for bench.json and bench.md")
    parser.add_argument("--quick", action="store_true", help="short version (about 2-3 minutes)")
    parser.add_argument("--only", help=f"comma-separated groups to run (default all): {','.join(GROUPS)}")
    parser.add_argument("--scenes", help=f"comma-separated scenes (default {','.join(SCENES)})")
    parser.add_argument("--repeat", type=int, help="repetitions per timed case (best is kept)")
    parser.add_argument("--scale", type=float, default=1.0, help="multiply every step count by this factor")
    parser.add_argument("--packings", type=Path, help="packing cache directory (default OUT/packings)")
    parser.add_argument("--packing-mode", choices=("settled", "lattice"),
                        help="settled: reference.packing.make_packing (full default); lattice: rows with jitter, "
                             "settled briefly (quick default)")


def config_from(args) -> dict:
    cfg = json.loads(json.dumps(QUICK if args.quick else FULL))
    if args.repeat:
        cfg["repeat"] = args.repeat
    if args.packing_mode:
        cfg["packing_mode"] = args.packing_mode
    scale = float(args.scale)
    if scale != 1.0:
        for key in ("ref_steps", "yade_steps", "yade_lee_steps", "lammps_steps"):
            cfg[key] = {k: max(10, int(v * scale)) for k, v in cfg[key].items()}
        for key in ("batch_steps", "sweep_steps", "profile_steps", "scaling_settle"):
            cfg[key] = max(10, int(cfg[key] * scale))
        cfg["scaling_particle_steps"] = max(20_000, int(cfg["scaling_particle_steps"] * scale))
    cfg["groups"] = [g for g in (args.only.split(",") if args.only else GROUPS) if g]
    unknown = set(cfg["groups"]) - set(GROUPS)
    if unknown:
        raise SystemExit(f"unknown group(s) {sorted(unknown)}; choose from {','.join(GROUPS)}")
    cfg["scenes"] = args.scenes.split(",") if args.scenes else list(SCENES)
    cfg["quick"] = bool(args.quick)
    return cfg


# -- packings -------------------------------------------------------------------------------------------------
def lattice_positions(scene: dict, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Discs drawn as the scene's, placed in rows across the box with small random gaps and heights (no overlap)."""
    from reference.particles import draw_radii
    n, width = scene["box"]["n"], scene["box"]["width"]
    radius = draw_radii(scene["particles"], n, rng)
    rmax, pos = float(radius.max()), np.empty((n, 2))
    x, row = 0.0, 0
    for k, a in enumerate(radius):
        gap = rng.uniform(0.0, 0.01)
        if x + gap + 2 * a > width - 1e-3:
            x, row = 0.0, row + 1
        pos[k] = (x + gap + a, rmax + 0.005 + row * (2 * rmax + 0.01) + rng.uniform(0.0, 0.005))
        x += gap + 2 * a
    return radius, pos


def lattice_packing(scene: dict, seed: int, settle_steps: int | None = None) -> dict:
    """:func:`lattice_positions`, then settled with the reference's settling (fixed walls, lee1993 with the
    truncated shear spring, leapfrog): to the scene's kinetic-energy threshold (``settle_steps`` None, as
    :func:`reference.packing.settle`) or for exactly ``settle_steps`` steps (not to rest; the scaling runs)."""
    from reference.engine import Simulation
    from reference.packing import SETTLE_INTEGRATOR, SETTLE_SHEAR_HISTORY, settle
    from reference.scenes import scene_hash
    radius, pos = lattice_positions(scene, np.random.default_rng(seed))
    n = len(radius)
    if settle_steps is None:
        pos, vel, steps, ke = settle(scene, radius, pos)
    else:
        fixed = {**scene, "walls": {name: {**w, "motion": "fixed"} for name, w in scene["walls"].items()},
                 "options": {**scene["options"], "shear_history": SETTLE_SHEAR_HISTORY}}
        sim = Simulation(fixed, radius, pos, np.zeros_like(pos), integrator=SETTLE_INTEGRATOR)
        sim.advance(settle_steps)
        sim.check()
        pos, vel, steps = sim.integrator.pos.copy(), sim.integrator.vel.copy(), settle_steps
        ke = float(sim.kinetic_energy()[0]) / n
    return {"radius": radius, "pos": pos, "vel": vel, "seed": seed, "scene_hash": scene_hash(scene),
            "scene_name": scene["name"], "settle_steps": steps, "ke_per_particle": ke,
            "ke_threshold": scene["packing"]["ke_per_particle"] if settle_steps is None else float("nan"),
            "initial": "lattice rows with jitter"}


def packing_file(cache: Path, scene: dict, tag: str, seed: int, mode: str, log) -> Path:
    """A packing file for (scene, seed) in the cache, made when missing."""
    from reference.packing import make_packing, save_packing
    path = cache / f"{tag}-{mode}-s{seed}.npz"
    if not path.exists():
        t0 = time.perf_counter()
        made = make_packing(scene, seed) if mode == "settled" else lattice_packing(scene, seed)
        save_packing(path, made)
        log(f"packing {path.name}: {made['settle_steps']} settling steps in {time.perf_counter() - t0:.1f} s")
    return path


def sweep_members(count: int) -> list[dict]:
    """``count`` runs of the μ_pw sweep: (point, seed) with points cycling fastest, seeds 1, 2, ..."""
    from reference.scenes import load_sweep
    sweep = load_sweep(SWEEP)
    n_points = len(sweep["points"])
    out = []
    for k in range(count):
        point = sweep["points"][k % n_points]
        out.append({"point": k % n_points, "label": point["label"], "seed": 1 + k // n_points,
                    "overrides": {**sweep.get("set", {}), **point.get("set", {})}, "base": sweep["base"]})
    return out


# -- timing helpers -------------------------------------------------------------------------------------------
def best_of(repeat: int, fn) -> tuple[float, list[float]]:
    times = [float(fn()) for _ in range(max(1, repeat))]
    return min(times), times


def case(name, scene, engine, law, integrator, n, b, steps, times, timing, note="") -> dict:
    best = min(times)
    return {"case": name, "scene": scene, "engine": engine, "law": law, "integrator": integrator, "N": int(n),
            "B": int(b), "steps": int(steps), "wall_clock_s": best, "particle_steps_per_s": n * b * steps / best,
            "repeats": len(times), "all_wall_clock_s": times, "timing": timing, "note": note}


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


def yade_run(scene_name: str, sets: list[str], law: str, pk_file: Path, steps: int, work: Path) -> float:
    """One ``python3 -m yade_scenes run``; returns YADE's stepping time (s) from meta.json."""
    from reference.outputs import read_meta
    out = Path(tempfile.mkdtemp(dir=work, prefix=f"yade-{law}-")) / "run"
    cmd = [PY, "-m", "yade_scenes", "run", scene_name, "--law", law, "--packing", str(pk_file), "--steps",
           str(steps), "--threads", "1", "--quiet", "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    proc = subprocess.run(cmd, cwd=REPO, env=child_env(), capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"yade_scenes run failed (rc {proc.returncode}): {proc.stderr[-1500:]}")
    meta = read_meta(out)
    shutil.rmtree(out.parent, ignore_errors=True)
    return float(meta["stepping_s"])


# -- the groups -----------------------------------------------------------------------------------------------
class Bench:
    def __init__(self, cfg: dict, out: Path, cache: Path):
        self.cfg, self.out, self.cache = cfg, out, cache
        self.work = out / "work"
        self.work.mkdir(parents=True, exist_ok=True)
        cache.mkdir(parents=True, exist_ok=True)
        self.cases: list[dict] = []
        self.errors: list[str] = []
        self.extra: dict = {}
        self.t0 = time.perf_counter()

    def log(self, text: str) -> None:
        print(f"[bench {time.perf_counter() - self.t0:6.1f} s] {text}", file=sys.stderr, flush=True)

    def add(self, entry: dict) -> None:
        self.cases.append(entry)
        self.log(f"{entry['case']:18s} {entry['scene']:16s} N={entry['N']:<5d} B={entry['B']:<3d} "
                 f"steps={entry['steps']:<6d} {entry['wall_clock_s']:8.3f} s  "
                 f"{entry['particle_steps_per_s'] / 1e6:7.3f} M particle-steps/s")

    def scene(self, name: str, overrides: dict | None = None) -> dict:
        from reference.scenes import load_scene
        return load_scene(name, overrides or {})

    def scene_packing(self, name: str) -> tuple[dict, Path, dict]:
        from reference.packing import load_packing
        scene = self.scene(name)
        path = packing_file(self.cache, scene, name, 1, self.cfg["packing_mode"], self.log)
        return scene, path, load_packing(path, scene)

    def sweep_packings(self, count: int) -> list[tuple[dict, dict, Path]]:
        """(member spec, scene, packing file) of ``count`` sweep runs; one packing per seed (made with point 0)."""
        members = sweep_members(count)
        files = {}
        out = []
        for m in members:
            scene = self.scene(m["base"], {**m["overrides"]})
            if m["seed"] not in files:
                first = self.scene(m["base"], sweep_members(1)[0]["overrides"])
                files[m["seed"]] = packing_file(self.cache, first, SWEEP, m["seed"], self.cfg["packing_mode"],
                                                self.log)
            out.append((m, scene, files[m["seed"]]))
        return out

    def guarded(self, group: str, fn) -> None:
        if group not in self.cfg["groups"]:
            return
        try:
            fn()
        except Exception as err:  # a missing peer must not lose the other results
            self.errors.append(f"{group}: {type(err).__name__}: {err}")
            self.log(f"group {group} failed: {err}")

    def run_reference(self) -> None:
        for name in self.cfg["scenes"]:
            scene, _, pk = self.scene_packing(name)
            steps = self.cfg["ref_steps"][name]
            _, times = best_of(self.cfg["repeat"], lambda: reference_single(scene, pk, steps, self.work))
            self.add(case("ref-single", name, "reference", "lee1993", "gear5", len(pk["radius"]), 1, steps, times,
                          "engine.run (sampling + run directory included)"))

    def run_yade(self, law: str) -> None:
        key = "yade_steps" if law == "hertz-mindlin" else "yade_lee_steps"
        tag = "yade-native" if law == "hertz-mindlin" else "yade-lee"
        for name in self.cfg["scenes"]:
            _, path, pk = self.scene_packing(name)
            steps = self.cfg[key][name]
            _, times = best_of(self.cfg["repeat"], lambda: yade_run(name, [], law, path, steps, self.work))
            self.add(case(tag, name, "yade", law, "leapfrog (NewtonIntegrator)", len(pk["radius"]), 1, steps, times,
                          "meta stepping_s: O.run only, OMP_NUM_THREADS=1, sampler included"))

    def run_batch(self) -> None:
        from reference import engine
        from reference.packing import load_packing
        b, steps = self.cfg["batch_B"], self.cfg["batch_steps"]
        members = []
        for m, scene, path in self.sweep_packings(b):
            scene = {**scene, "run": {**scene["run"], "steps": steps}}
            pk = load_packing(path, scene)
            members.append(engine.Member(scene, pk["radius"], pk["pos"], pk["vel"], Path("."), m["seed"]))
        n = len(members[0].radius)
        _, times = best_of(self.cfg["repeat"], lambda: reference_batch(members, self.work))
        self.add(case("ref-batch", SWEEP, "reference", "lee1993", "gear5", n, b, steps, times,
                      "engine.run_batch, one process", f"{b} systems: sweep points x seeds"))

    def run_sweep(self) -> None:
        from yade_scenes.batch.tables import format_table
        jobs, steps = self.cfg["sweep_jobs"], self.cfg["sweep_steps"]
        runs = self.sweep_packings(jobs)
        n = runs[0][1]["box"]["n"]
        # reference: two processes of jobs/2 members each, both cores
        def reference_sweep() -> float:
            root = Path(tempfile.mkdtemp(dir=self.work, prefix="sweep-ref-"))
            specs = []
            for half in range(2):
                part = runs[half::2]
                spec = {"law": "lee1993", "integrator": "gear5",
                        "members": [{"scene": m["base"], "overrides": {**m["overrides"], "run.steps": steps},
                                     "seed": m["seed"], "packing": str(path),
                                     "out": str(root / f"p{m['point']}-s{m['seed']}")} for m, _, path in part]}
                specs.append(root / f"spec{half}.json")
                specs[-1].write_text(json.dumps(spec))
            t0 = time.perf_counter()
            procs = [subprocess.Popen([PY, "-m", "reference", "batch", str(s), "--quiet"], cwd=REPO, env=child_env(),
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for s in specs]
            results = [p.communicate() for p in procs]
            dt = time.perf_counter() - t0
            for p, (o, e) in zip(procs, results):
                if p.returncode != 0:
                    raise RuntimeError(f"reference batch failed (rc {p.returncode}): {e[-1500:]}")
            shutil.rmtree(root, ignore_errors=True)
            return dt
        _, times = best_of(self.cfg["repeat"], reference_sweep)
        self.add(case("sweep-ref", SWEEP, "reference", "lee1993", "gear5", n, jobs, steps, times,
                      "2 x 'python3 -m reference batch' (jobs/2 members each) in parallel; process start included"))
        # YADE: one yade-batch -j 2 of the same runs (native law); packings pre-placed in each job's out
        if shutil.which("yade-batch") is None and shutil.which("yade-double-batch") is None:
            raise RuntimeError("yade-batch not installed")
        root = Path(tempfile.mkdtemp(dir=self.work, prefix="sweep-yade-"))
        rows = []
        for m, _, path in runs:
            out = root / f"p{m['point']}-s{m['seed']}"
            out.mkdir(parents=True)
            shutil.copy(path, out / "packing.npz")
            rows.append({"description": f"bench-p{m['point']}-s{m['seed']}", "sweep": SWEEP, "point": m["point"],
                         "label": m["label"], "seed": m["seed"], "law": "hertz-mindlin", "steps": steps,
                         "out": str(out)})
        table = root / "bench.table"
        table.write_text(format_table(rows, SWEEP, "compare/bench.py"))
        t0 = time.perf_counter()
        proc = subprocess.run([PY, "-m", "yade_scenes", "batch", str(table), "-j", "2", "--log-dir",
                               str(root / "logs")], cwd=REPO, env=child_env(), capture_output=True, text=True)
        dt = time.perf_counter() - t0
        if proc.returncode != 0:
            raise RuntimeError(f"yade_scenes batch failed (rc {proc.returncode}): {proc.stderr[-1500:]}")
        from reference.outputs import read_meta
        stepping = sum(float(read_meta(r["out"])["stepping_s"]) for r in rows)
        self.extra["yade_batch_stepping_s_sum"] = stepping
        self.add(case("sweep-yade-batch", SWEEP, "yade", "hertz-mindlin", "leapfrog (NewtonIntegrator)", n, jobs,
                      steps, [dt], "'python3 -m yade_scenes batch TABLE -j 2' (yade-batch), whole command",
                      f"sum of the jobs' O.run stepping: {stepping:.1f} s"))
        shutil.rmtree(root, ignore_errors=True)

    def run_lammps(self) -> None:
        from compare import bench_lammps
        if not bench_lammps.lammps_available():
            raise RuntimeError("lmp not installed")
        self.extra["lammps_version"] = bench_lammps.lammps_version()
        for name in self.cfg["scenes"]:
            scene, _, pk = self.scene_packing(name)
            steps = self.cfg["lammps_steps"][name]
            def once() -> float:
                work = Path(tempfile.mkdtemp(dir=self.work, prefix="lmp-"))
                r = bench_lammps.run_lammps(work, scene, pk["radius"], pk["pos"], pk["vel"], steps)
                if r["atoms"] != len(pk["radius"]):
                    raise RuntimeError(f"LAMMPS lost atoms: {r['atoms']} of {len(pk['radius'])}")
                shutil.rmtree(work, ignore_errors=True)
                return r["loop_s"]
            _, times = best_of(self.cfg["repeat"], once)
            self.add(case("lammps", name, "lammps", "granular hertz+linear_history", "velocity-Verlet (fix nve)",
                          len(pk["radius"]), 1, steps, times, "LAMMPS 'Loop time' (run only), serial",
                          "speed peer, not a physics match"))

    def run_scaling(self) -> None:
        rows = []
        for n in self.cfg["scaling_N"]:
            width = 3.0 if n <= 150 else n / 80.0
            steps = max(300, int(self.cfg["scaling_particle_steps"] / n))
            spec = {"n": n, "width": width, "steps": steps, "settle": self.cfg["scaling_settle"], "seed": 1}
            code = ("import json, sys; from compare.bench import scaling_worker; "
                    "print('@@' + json.dumps(scaling_worker(json.loads(sys.argv[1]))))")
            proc = subprocess.run([PY, "-c", code, json.dumps(spec)], cwd=REPO, env=child_env(), capture_output=True,
                                  text=True)
            line = [x for x in proc.stdout.splitlines() if x.startswith("@@")]
            if proc.returncode != 0 or not line:
                raise RuntimeError(f"scaling worker N={n} failed: {proc.stderr[-1500:]}")
            row = json.loads(line[0][2:])
            rows.append(row)
            self.log(f"scaling N={n:<6d} W={width:<6g} {row['us_per_particle_step']:.3f} us/particle-step, "
                     f"{row['contacts_per_disc']:.2f} contacts/disc, maxrss {row['maxrss_mb']:.0f} MB")
            self.add(case("scaling", f"asym-shear W={width:g}", "reference", "lee1993", "gear5", n, 1, row["steps"],
                          row["times"], "Simulation.advance in a child process (best chunk)", "lattice packing"))
        base = rows[0]["us_per_particle_step"]
        for r in rows:
            r["relative_cost"] = r["us_per_particle_step"] / base
        self.extra["scaling"] = rows

    def run_profile(self) -> None:
        prof = {}
        for name in self.cfg["scenes"]:
            scene, _, pk = self.scene_packing(name)
            prof[name] = profile_reference(scene, pk, self.cfg["profile_steps"])
        self.extra["profile"] = prof

    def run_all(self) -> None:
        self.guarded("reference", self.run_reference)
        self.guarded("yade", lambda: self.run_yade("hertz-mindlin"))
        self.guarded("yade-lee", lambda: self.run_yade("lee1993"))
        self.guarded("batch", self.run_batch)
        self.guarded("lammps", self.run_lammps)
        self.guarded("sweep", self.run_sweep)
        self.guarded("scaling", self.run_scaling)
        self.guarded("profile", self.run_profile)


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
    from reference.scenes import load_scene
    n, width, steps = int(spec["n"]), float(spec["width"]), int(spec["steps"])
    scene = load_scene("asym-shear", {"box.n": n, "box.width": width})
    rss_import = rss_mb()
    t0 = time.perf_counter()
    pk = lattice_packing(scene, int(spec["seed"]), int(spec["settle"]))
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
    best = min(times)
    return {"N": n, "width": width, "steps": chunk, "times": times, "settle_steps": int(spec["settle"]),
            "settle_s": settle_s, "us_per_particle_step": best / (n * chunk) * 1e6,
            "particle_steps_per_s": n * chunk / best,
            "contacts_per_disc": float(sim.field.latest.n_contacts.sum()) / n,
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


# -- ratios and report ----------------------------------------------------------------------------------------
def find(cases, name, scene=None):
    for c in cases:
        if c["case"] == name and (scene is None or c["scene"] == scene):
            return c
    return None


def ratios(cases: list[dict]) -> list[dict]:
    out = []

    def rate(name, scene):
        c = find(cases, name, scene)
        return None if c is None else c["particle_steps_per_s"]

    def add(label, num, den, what):
        if num is not None and den is not None and den > 0:
            out.append({"ratio": label, "value": num / den, "what": what})

    for scene in SCENES:
        add(f"ref/yade-native ({scene})", rate("ref-single", scene), rate("yade-native", scene),
            "particle-steps/s, one core each")
        add(f"ref/yade-lee ({scene})", rate("ref-single", scene), rate("yade-lee", scene),
            "particle-steps/s, same law")
        add(f"ref/lammps ({scene})", rate("ref-single", scene), rate("lammps", scene), "particle-steps/s")
    batch = rate("ref-batch", SWEEP)
    add("ref-batch per core/lammps (N=150)", batch, rate("lammps", "asym-shear"), "particle-steps/s per core")
    add("ref-batch per core/lammps (N=800)", batch, rate("lammps", "vibrated-bottom"), "particle-steps/s per core")
    add("ref-batch per core/yade-native (N=150)", batch, rate("yade-native", "asym-shear"), "particle-steps/s")
    sr, sy = find(cases, "sweep-ref", SWEEP), find(cases, "sweep-yade-batch", SWEEP)
    if sr and sy:
        out.append({"ratio": "sweep wall-clock ref/yade-batch", "value": sr["wall_clock_s"] / sy["wall_clock_s"],
                    "what": f"{sr['B']} runs x {sr['steps']} steps, both cores, wall-clock"})
    return out


def targets(rat: list[dict]) -> list[dict]:
    by = {r["ratio"]: r["value"] for r in rat}
    out = []
    for label, op, goal in TARGETS:
        if label not in by:
            out.append({"target": f"{label} {op} {goal}", "value": None, "met": None, "margin": None})
            continue
        v = by[label]
        met = v >= goal if op == ">=" else v <= goal
        margin = v / goal if op == ">=" else goal / v
        out.append({"target": f"{label} {op} {goal}", "value": v, "met": met, "margin": margin})
    return out


def fmt_rate(x: float) -> str:
    return f"{x / 1e6:.3f} M" if x >= 1e5 else f"{x / 1e3:.1f} k"


def markdown(result: dict) -> str:
    lines = ["# Benchmark results", "",
             f"Machine: {result['machine']['cpu']}, {result['machine']['cores']} cores, load average "
             f"{result['machine']['loadavg_start']} at start, {result['machine']['loadavg_end']} at end; "
             f"{result['machine']['numpy']}; {result['machine'].get('lammps', '')}. "
             f"Mode: {'quick' if result['config']['quick'] else 'full'}, best of {result['config']['repeat']}; "
             f"packings: {result['config']['packing_mode']}. Total {result['elapsed_s']:.0f} s.", "",
             "## Cases", "",
             "| case | scene | engine | law | N | B | steps | wall-clock s (best) | particle-steps/s | timing |",
             "|---|---|---|---|---:|---:|---:|---:|---:|---|"]
    for c in result["cases"]:
        if c["case"] == "scaling":
            continue
        lines.append(f"| {c['case']} | {c['scene']} | {c['engine']} | {c['law']} | {c['N']} | {c['B']} | "
                     f"{c['steps']} | {c['wall_clock_s']:.3f} | {fmt_rate(c['particle_steps_per_s'])} | "
                     f"{c['timing']}{'; ' + c['note'] if c['note'] else ''} |")
    lines += ["", "## Ratios", "", "| ratio | value | measure |", "|---|---:|---|"]
    lines += [f"| {r['ratio']} | {r['value']:.3g} | {r['what']} |" for r in result["ratios"]]
    lines += ["", "## Targets", "", "| target | measured | met | margin |", "|---|---:|---|---:|"]
    for t in result["targets"]:
        if t["value"] is None:
            lines.append(f"| {t['target']} | not measured | – | – |")
        else:
            lines.append(f"| {t['target']} | {t['value']:.3g} | {'yes' if t['met'] else 'NO'} | "
                         f"{t['margin']:.2f}x |")
    scaling = result["extra"].get("scaling")
    if scaling:
        lines += ["", "## Scaling (reference lee1993 + gear5, asym-shear walls, lattice packing settled briefly)", "",
                  "| N | W cm | steps timed | µs / particle-step | relative | particle-steps/s | contacts/disc | "
                  "candidates/disc | ru_maxrss MB | RSS after import MB | tracemalloc peak per step MB |",
                  "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in scaling:
            lines.append(f"| {r['N']} | {r['width']:g} | {r['steps']} | {r['us_per_particle_step']:.3f} | "
                         f"{r['relative_cost']:.2f} | {fmt_rate(r['particle_steps_per_s'])} | "
                         f"{r['contacts_per_disc']:.2f} | {r['candidates_per_disc']:.2f} | {r['maxrss_mb']:.0f} | "
                         f"{r['rss_after_import_mb']:.0f} | {r['tracemalloc_step_peak_mb']:.2f} |")
    prof = result["extra"].get("profile")
    if prof:
        for name, p in prof.items():
            lines += ["", f"## Profile: {name}, N = {p['N']}, {p['steps']} steps "
                          f"({p['us_per_step']:.0f} µs/step under cProfile)", "",
                      "| function | calls | own s | cumulative s | own share |", "|---|---:|---:|---:|---:|"]
            lines += [f"| `{r['function']}` | {r['calls']} | {r['tottime_s']:.3f} | {r['cumtime_s']:.3f} | "
                      f"{100 * r['share']:.1f} % |" for r in p["top"]]
    if result["errors"]:
        lines += ["", "## Errors", ""] + [f"* {e}" for e in result["errors"]]
    return "\n".join(lines) + "\n"


def machine_info() -> dict:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": f"numpy {np.__version__}", "loadavg_start": [round(x, 2) for x in os.getloadavg()]}


def main(args) -> int:
    cfg = config_from(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bench = Bench(cfg, out, Path(args.packings) if args.packings else out / "packings")
    info = machine_info()
    bench.run_all()
    info["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    if "lammps_version" in bench.extra:
        info["lammps"] = bench.extra.pop("lammps_version")
    rat = ratios(bench.cases)
    result = {"machine": info, "config": cfg, "cases": bench.cases, "ratios": rat, "targets": targets(rat),
              "extra": bench.extra, "errors": bench.errors, "elapsed_s": time.perf_counter() - bench.t0}
    (out / "bench.json").write_text(json.dumps(result, indent=1))
    (out / "bench.md").write_text(markdown(result))
    shutil.rmtree(bench.work, ignore_errors=True)
    print(markdown(result))
    return 1 if bench.errors else 0


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python3 -m compare.bench", description=__doc__.splitlines()[0])
    add_arguments(parser)
    sys.exit(main(parser.parse_args()))
