"""Command line of the reference solver: ``/usr/bin/python3 -m reference {list,run,pack}``.

Exit status: 0 on success, 1 when a run fails (e.g. blow-up), 2 on bad input (nothing is written then).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import engine, packing
from .integrators import INTEGRATORS
from .laws import LAWS
from .progress import Progress
from .outputs import RunIncomplete, read_meta
from .scenes import SceneError, list_presets, list_sweeps, load_scene, parse_override, scene_hash
from .scenes.schema import check_time_step, resolve

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def scene_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments shared by every command that takes a scene (also used by the YADE runner)."""
    parser.add_argument("scene", nargs="?", help="preset name (see 'list') or path to a .toml scene file")
    parser.add_argument("--steps", type=int, help="driven steps (overrides run.steps)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the random packing (default 1)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scene value by its dotted key, e.g. contact.side.mu=3.0 (repeatable)")
    parser.add_argument("--packing", type=Path, help="start from this packing file instead of making one")


def resolve_scene(args) -> dict:
    """The scene named on the command line with --set and --steps applied; raises SceneError."""
    return command_line_scene(args.scene, args.overrides, args.steps)


def command_line_scene(name: str, sets: list[str], steps: int | None = None) -> dict:
    """Scene ``name`` (preset or .toml) with the ``KEY=VALUE`` texts of ``--set`` applied in order, then
    ``--steps`` (run.steps) when given: the one order of every command line. Raises SceneError."""
    overrides = dict(parse_override(text) for text in sets)
    if steps is not None:
        overrides["run.steps"] = steps
    return load_scene(name, overrides)


def obtain_packing(scene: dict, args, quiet: bool = False) -> dict:
    """The packing of a run (:func:`reference.packing.obtain_packing`: the --packing file, else the scene's
    own start from --seed), with a line on stderr every 10 000 settling steps unless ``quiet``."""
    label = f"settling {scene['name']} (seed {args.seed})"
    report = None if quiet else (lambda steps, ke: print(f"{label}: {steps} steps, KE/disc {ke:.2e} erg",
                                                         file=sys.stderr, flush=True) if steps % 10000 == 0 else None)
    return packing.obtain_packing(scene, args.packing, args.seed, report)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python3 -m reference", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list preset scenes and sweeps, one per line, name first")
    run = sub.add_parser("run", help="run a scene and write a run directory")
    scene_arguments(run)
    run.add_argument("--law", choices=sorted(LAWS), default="lee1993")
    run.add_argument("--integrator", choices=sorted(INTEGRATORS), default="gear5")
    run.add_argument("--out", type=Path, help="run directory to write")
    run.add_argument("--resume", type=Path, metavar="DIR", help="continue the killed or failed run in DIR from "
                     "its last checkpoint (scene, law, integrator and packing are read from DIR/meta.json)")
    run.add_argument("--quiet", action="store_true", help="no progress output")
    batch = sub.add_parser("batch", help="run several systems (seeds, sweep points) together in one vectorised "
                           "step, from a JSON spec; finished members are skipped, a killed batch resumes")
    batch.add_argument("spec", type=Path, help='JSON: {"law": ..., "integrator": ..., "checkpoint": FILE, '
                       '"members": [{"scene": S, "overrides": {...}, "seed": K, "packing": FILE, "out": DIR}]}')
    batch.add_argument("--quiet", action="store_true", help="no progress output")
    pack = sub.add_parser("pack", help="make a settled packing file")
    pack.add_argument("scene")
    pack.add_argument("--seed", type=int, default=1)
    pack.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    pack.add_argument("--out", type=Path, required=True, help="packing file to write (.npz)")
    return parser


def command_list(_args) -> int:
    for name, text in list_presets().items():
        print(f"{name}\tscene\t{text}")
    for name, text in list_sweeps().items():
        print(f"{name}\tsweep\t{text}")
    return EXIT_OK


def command_pack(args) -> int:
    args.steps, args.packing = None, None
    scene = resolve_scene(args)
    made = obtain_packing(scene, args)
    digest = packing.save_packing(args.out, made)
    print(f"{scene['name']}: {len(made['radius'])} discs settled in {made['settle_steps']} steps "
          f"(KE/disc {made['ke_per_particle']:.2e} erg) -> {args.out} sha256 {digest[:12]}")
    return EXIT_OK


def command_run(args) -> int:
    if args.resume is not None:
        scene, start = resume_arguments(args)
    else:
        if args.scene is None or args.out is None:
            raise SceneError("run needs a SCENE and --out DIR (or --resume DIR)")
        scene = resolve_scene(args)
        if (args.out / "meta.json").exists():
            raise SceneError(f"{args.out} already holds a run; choose another --out (or --resume it)")
        start = obtain_packing(scene, args, args.quiet)
        args.out.mkdir(parents=True, exist_ok=True)
        if "file" not in start and not start["as_given"]:
            start["hash"] = packing.save_packing(args.out / "packing.npz", start)
            start["file"] = str((args.out / "packing.npz").resolve())
    for warning in check_time_step(scene):
        print(f"warning: {warning}", file=sys.stderr)
    label = f"{scene['name']} reference/{args.law}+{args.integrator}"
    bar = Progress(scene["run"]["steps"], label, enabled=not args.quiet)
    try:
        meta = engine.run(scene, start["radius"], start["pos"], start["vel"], args.out, args.law, args.integrator,
                          args.seed, packing.packing_info(start), bar.update, resume=args.resume is not None)
    finally:
        bar.close()
    print(summary_line(label, meta, args.out))
    return EXIT_OK


def resume_arguments(args) -> tuple[dict, dict]:
    """Scene and packing of the run to resume; sets args.out, law, integrator and seed from its meta.json."""
    try:
        meta = read_meta(args.resume)
    except RunIncomplete as err:
        raise SceneError(str(err)) from None
    if meta.get("status") == "complete":
        raise SceneError(f"{args.resume} is already complete; nothing to resume")
    if meta.get("engine") != engine.ENGINE:
        raise SceneError(f"{args.resume} is a run of engine '{meta.get('engine')}', not of the reference")
    args.out, args.law, args.integrator = args.resume, meta["law"], meta["integrator"]["name"]
    args.seed = meta["seed"]
    scene = resolve(meta["scene"])
    if meta["packing"].get("file") is None:  # an explicit start used as given: nothing was saved
        return scene, packing.explicit_packing(scene)
    return scene, packing.load_packing(meta["packing"]["file"], scene)


def summary_line(label: str, meta: dict, out: Path) -> str:
    """One line: steps, wall-clock, throughput, where the run is and how to read its observables."""
    return (f"{label}: {meta['steps_done']} steps in {meta['wall_clock_s']:.1f} s "
            f"({meta['particle_steps_per_s']:.0f} particle-steps/s) -> {out} "
            f"(observables: python3 -m compare summary {out})")


def command_batch(args) -> int:
    try:
        spec = json.loads(args.spec.read_text())
        law, integrator = spec.get("law", "lee1993"), spec.get("integrator", "gear5")
        entries = spec["members"]
    except (OSError, json.JSONDecodeError, KeyError, AttributeError) as err:
        raise SceneError(f"{args.spec}: not a batch spec ({err})") from None
    members = [batch_member(entry, k) for k, entry in enumerate(entries) if not is_complete(Path(entry["out"]))]
    if not members:
        print(f"{args.spec}: all {len(entries)} members already complete")
        return EXIT_OK
    checkpoint = spec.get("checkpoint")
    label = f"batch of {len(members)} reference/{law}+{integrator}"
    bar = Progress(members[0].scene["run"]["steps"], label, enabled=not args.quiet)
    try:
        metas = engine.run_batch(members, law, integrator, bar.update, checkpoint and Path(checkpoint),
                                 resume=True)
    except engine.BatchMismatch as err:
        raise SceneError(str(err)) from None
    finally:
        bar.close()
    rate = sum(m["particle_steps_per_s"] for m in metas[:1]) * len(metas)
    print(f"{label}: {metas[0]['steps_done']} steps in {metas[0]['wall_clock_s']:.1f} s "
          f"({rate:.0f} particle-steps/s in all)")
    return EXIT_OK


def is_complete(run_dir: Path) -> bool:
    try:
        return read_meta(run_dir).get("status") == "complete"
    except RunIncomplete:
        return False


def batch_member(entry: dict, index: int) -> engine.Member:
    """One member of a batch spec: its scene, its packing (made and saved when the file is missing)."""
    for key in ("scene", "seed", "packing", "out"):
        if key not in entry:
            raise SceneError(f"batch member {index} lacks '{key}'")
    scene = load_scene(entry["scene"], entry.get("overrides", {}))
    path = Path(entry["packing"])
    if path.exists():
        start = packing.load_packing(path, scene)
        if scene["particles"]["radii"] == "explicit" and start["scene_hash"] != scene_hash(scene):
            raise SceneError(f"batch member {index}: explicit positions, but {path} was made from another scene")
    else:
        start = packing.make_packing(scene, int(entry["seed"]))
        start["hash"] = packing.save_packing(path, start)
        start["file"] = str(path.resolve())
    return engine.Member(scene, start["radius"], start["pos"], start["vel"], Path(entry["out"]), int(entry["seed"]),
                         packing.packing_info(start))


COMMANDS = {"list": command_list, "run": command_run, "pack": command_pack, "batch": command_batch}


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except (SceneError, packing.PackingError, FileExistsError) as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except engine.BlowUp as err:
        print(f"run failed: {err}", file=sys.stderr)
        return EXIT_FAILED
