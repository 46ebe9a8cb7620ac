"""Speed benchmark of the reference solver against YADE 2023.02a and LAMMPS, measured side by side in one run.

``/usr/bin/python3 -m compare.bench.suite [--quick] --out DIR`` (or ``python3 -m compare bench`` once registered:
:func:`add_arguments`, :func:`main`) writes ``DIR/bench.json`` (one entry per case: scene, engine, law, N, B,
steps, wall_clock_s, particle_steps_per_s) and ``DIR/bench.md`` (tables, ratios, targets, scaling, profile).
When it measures both ``yade-native`` and ``yade-lee`` on a scene it also writes their speeds and ratio, the hook's
cost that the rest of compare/ reads (:mod:`compare.measured`): into the committed ``compare/bench/measured.json``
from a run of the full size (no ``--quick``, ``--scale`` 1, 3 repeats or more, settled packings), else into
``DIR/measured.json``.

Cases:

* ``ref-single``: the reference, lee1993 + gear5, one system, on asym-shear (N = 150) and vibrated-bottom (N = 800),
  through :func:`reference.engine.run` (with its sampling and run directory, as a user runs it);
* ``yade-bare``: ``python3 -m yade_scenes.bare`` (:mod:`yade_scenes.bare`): the same scene, packing and native law
  with no per-step Python and YADE's default collider settings, O.run timed; the baseline of ``yade-native``;
* ``yade-native`` / ``yade-lee``: ``python3 -m yade_scenes run SCENE --law hertz-mindlin|lee1993`` from the same
  packing files, OMP_NUM_THREADS=1; the time is YADE's stepping time from meta.json (``stepping_s``: build,
  module import and process start excluded; sampling included, as for the reference); yade-bare and
  yade-native repeats alternate, so that both see the same load;
* ``ref-batch``: the reference, B = 32 systems of 150 discs (the μ_pw sweep points × seeds) in one vectorised
  step (:func:`reference.engine.run_batch`), one process (one core);
* ``sweep-ref`` / ``sweep-yade-batch``: the same 32 short sweep runs, both cores: two ``python3 -m reference batch``
  processes of 16 members each, against ``python3 -m yade_scenes batch TABLE -j 2`` (yade-batch, 32 native jobs);
  wall-clock of the whole command, process start included;
* ``lammps``: ``lmp -in`` (serial) on the same scenes and packings, a speed peer: the input of :mod:`compare.lammps`
  with one radius class and nothing recorded (:func:`compare.lammps.engine.speed_peer`).

Every timed case runs ``repeat`` times (3, also with ``--quick``) and reports the median wall-clock with the
minimum and maximum, and the 1-minute load average before and after; rates and ratios come from the medians.
Particle-steps/s = N · B · steps / wall-clock. ``scaling`` runs lee1993 + gear5 for N = 150 … 100000 in child
processes (discs in rows, :func:`reference.packing.rows_packing`, settled briefly: a short run of a big box;
ru_maxrss and tracemalloc peak), ``profile`` is cProfile of 1000 steps. Packings:
:func:`reference.packing.make_packing` (``settled``) or :func:`reference.packing.rows_packing` (``lattice``, the
quick default), cached in ``--packings``.

This module is the command line, the configuration and the :class:`Bench` in progress; the measurements are
:mod:`compare.bench.cases`, the ratios, targets and ``bench.md`` :mod:`compare.bench.report`.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from compare.commands import bench as add_arguments
from compare.bench.cases import (group_batch, group_lammps, group_profile, group_reference, group_scaling,
                                 group_sweep, group_yade, group_yade_lee)
from compare.bench.report import SCENES, SWEEP, machine_info, markdown, ratios, targets
from compare import measured
from reference.ownership import writer_lock

# Each group: a function of the Bench that adds its cases; run in this order by run_all.
GROUP_RUNNERS = (
    ("reference", group_reference),
    ("yade", group_yade),
    ("yade-lee", group_yade_lee),
    ("batch", group_batch),
    ("lammps", group_lammps),
    ("sweep", group_sweep),
    ("scaling", group_scaling),
    ("profile", group_profile),
)
GROUPS = tuple(name for name, _ in GROUP_RUNNERS)

FULL = {"repeat": 3, "packing_mode": "settled",
        "ref_steps": {"asym-shear": 4000, "vibrated-bottom": 2000},
        "yade_steps": {"asym-shear": 20000, "vibrated-bottom": 4000},
        "yade_lee_steps": {"asym-shear": 1000, "vibrated-bottom": 200},
        "lammps_steps": {"asym-shear": 20000, "vibrated-bottom": 5000},
        "batch_B": 32, "batch_steps": 5000, "sweep_jobs": 32, "sweep_steps": 5000,
        "scaling_N": [150, 1000, 5000, 20000, 100000], "scaling_particle_steps": 1_500_000, "scaling_settle": 2000,
        "profile_steps": 1000}
QUICK = {"repeat": 3, "packing_mode": "lattice",
         "ref_steps": {"asym-shear": 2000, "vibrated-bottom": 600},
         "yade_steps": {"asym-shear": 5000, "vibrated-bottom": 1000},
         "yade_lee_steps": {"asym-shear": 200, "vibrated-bottom": 40},
         "lammps_steps": {"asym-shear": 10000, "vibrated-bottom": 2000},
         "batch_B": 32, "batch_steps": 1000, "sweep_jobs": 8, "sweep_steps": 2000,
         "scaling_N": [150, 1000, 5000], "scaling_particle_steps": 500_000, "scaling_settle": 1000,
         "profile_steps": 300}


# -- command line ---------------------------------------------------------------------------------------------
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
    # the committed hook cost (compare.measured) only from a run of the full size, else a copy beside bench.json
    full_size = (not args.quick and scale == 1.0 and cfg["repeat"] >= FULL["repeat"]
                 and cfg["packing_mode"] == "settled")
    cfg["measured_file"] = str(measured.MEASURED if full_size else Path(args.out) / "measured.json")
    return cfg


# -- packings -------------------------------------------------------------------------------------------------
def packing_file(cache: Path, scene: dict, tag: str, seed: int, mode: str, log) -> Path:
    """A packing file for (scene, seed) in the cache, made when missing."""
    from reference.packing import make_packing, rows_packing, save_packing
    path = cache / f"{tag}-{mode}-s{seed}.npz"
    if not path.exists():
        t0 = time.perf_counter()
        made = make_packing(scene, seed) if mode == "settled" else rows_packing(scene, seed)
        save_packing(path, made)
        log(f"packing {path.name}: {made['settle_steps']} settling steps in {time.perf_counter() - t0:.1f} s")
    return path


def sweep_members(count: int) -> list[dict]:
    """``count`` runs of the μ_pw sweep: (point, seed) with points cycling fastest, seeds 1, 2, ..."""
    from reference.scenes import load_sweep, point_overrides
    sweep = load_sweep(SWEEP)
    n_points = len(sweep["points"])
    return [{"point": k % n_points, "label": sweep["points"][k % n_points]["label"], "seed": 1 + k // n_points,
             "overrides": point_overrides(sweep, k % n_points), "base": sweep["base"]} for k in range(count)]


# -- the benchmark in progress ------------------------------------------------------------------------------
class Bench:
    """One benchmark in progress: its configuration, packing cache and work directory, the cases measured so
    far, the errors of groups that failed, and extra results (scaling rows, profiles, versions)."""

    def __init__(self, cfg: dict, out: Path, cache: Path):
        self.cfg, self.out, self.cache = cfg, out, cache
        out.mkdir(parents=True, exist_ok=True)
        # a fresh directory of its own, so that removing it at the end removes nothing the bench did not make
        self.work = Path(tempfile.mkdtemp(dir=out, prefix=".bench-work-"))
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


def run_all(bench: Bench) -> None:
    """Run every group the configuration asks for; a group that fails is recorded and the others go on."""
    for group, runner in GROUP_RUNNERS:
        bench.guarded(group, lambda: runner(bench))


def main(args) -> int:
    cfg = config_from(args)
    out = Path(args.out)
    with writer_lock(out):
        return bench_into(cfg, out, Path(args.packings) if args.packings else out / "packings")


def bench_into(cfg: dict, out: Path, packings: Path) -> int:
    """Run every case into ``out`` (whose writer lock the caller holds) and write bench.json and bench.md."""
    bench = Bench(cfg, out, packings)
    info = machine_info()
    run_all(bench)
    info["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    if "lammps_version" in bench.extra:
        info["lammps"] = bench.extra.pop("lammps_version")
    rat = ratios(bench.cases)
    result = {"machine": info, "config": cfg, "cases": bench.cases, "ratios": rat, "targets": targets(rat),
              "extra": bench.extra, "errors": bench.errors, "elapsed_s": time.perf_counter() - bench.t0}
    (out / "bench.json").write_text(json.dumps(result, indent=1))
    (out / "bench.md").write_text(markdown(result))
    scenes = measured.record(bench.cases, info, Path(cfg.get("measured_file") or out / "measured.json"))
    if scenes:
        bench.log(f"hook cost of {', '.join(scenes)} written to {cfg['measured_file']}")
    shutil.rmtree(bench.work, ignore_errors=True)
    print(markdown(result))
    return 1 if bench.errors else 0


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python3 -m compare.bench.suite", description=__doc__.splitlines()[0])
    add_arguments(parser)
    sys.exit(main(parser.parse_args()))
