"""Command line of the reference solver: ``/usr/bin/python3 -m reference COMMAND`` (list, run, pack, batch).

Exit status: 0 on success, 1 when a run fails (e.g. blow-up), 2 on bad input (bad arguments; a missing,
corrupt or unfitting file; an unwritable output: one line on stderr, nothing written), 130 on Ctrl-C (one
line; a run stays resumable with ``--resume``); SIGTERM is a Ctrl-C. The same discipline
(:mod:`reference.commandline`) serves the comparison harness.
"""
from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from pathlib import Path

from . import batch_spec, engine, packing
from .integrators import INTEGRATORS
from .laws import LAWS
from .progress import Progress, settling_reporter
from .outputs import RunIncomplete, read_meta, removed_on_error
from .arguments import integer, output_path, seed_number
from .commandline import EXIT_FAILED, EXIT_OK, OneLineParser, guarded, hint, interrupt_on_sigterm, writable
from .ownership import OutputRefused, check_file_output, writer_lock
from .scenes import SceneError, catalogue_text, load_scene, parse_override, scene_hash
from .scenes.schema import check_time_step, resolve

DEFAULT_SEED, DEFAULT_LAW, DEFAULT_INTEGRATOR = 1, "lee1993", "gear5"


def scene_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments shared by every command that takes a scene."""
    parser.add_argument("scene", nargs="?", help="preset name (see 'list') or path to a .toml scene file")
    parser.add_argument("--steps", type=integer(1), help="driven steps (overrides run.steps)")
    parser.add_argument("--seed", type=seed_number, help=f"seed of the random packing (default {DEFAULT_SEED}; "
                        "with --packing: the file's own seed)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scene value by its dotted key, e.g. contact.side.mu=3.0 (repeatable)")
    parser.add_argument("--packing", type=Path, help="start from this packing file instead of making one")


def resolve_scene(args) -> dict:
    """The scene named on the command line with --set and --steps applied; raises SceneError."""
    return command_line_scene(args.scene, args.overrides, args.steps)


def command_line_scene(name: str, sets: list[str], steps: int | None = None, uncapped: bool = False) -> dict:
    """Scene ``name`` (preset or .toml) with the ``KEY=VALUE`` texts of ``--set`` applied in order, then
    ``--steps`` (run.steps) when given: the one order of every command line. What the run's length implied
    for its transient (:func:`reference.scenes.windows_of_run`) is said on stderr. ``uncapped``: whatever
    ``$LEE1993_MAX_STEPS`` says (``pack``: settling is no run). Raises SceneError."""
    overrides = dict(parse_override(text) for text in sets)
    if steps is not None:
        overrides["run.steps"] = steps
    notes = []
    scene = load_scene(name, overrides, notes, uncapped=uncapped)
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    return scene


def obtain_packing(scene: dict, args, quiet: bool = False) -> dict:
    """The packing of a run (:func:`reference.packing.obtain_packing`: the --packing file, else the scene's
    own start from --seed), with a line on stderr every 10 000 settling steps unless ``quiet``. Sets
    ``args.seed`` to the seed the packing was drawn from (a file's own; a --seed that contradicts it is
    refused)."""
    seed = DEFAULT_SEED if args.seed is None else args.seed
    label = f"settling {scene['name']} (seed {seed})"
    start = packing.obtain_packing(scene, args.packing, seed, None if quiet else settling_reporter(label))
    if args.packing is not None and args.seed is not None and start.get("seed") not in (None, args.seed):
        raise SceneError(f"--seed {args.seed} contradicts {args.packing}, drawn from seed {start['seed']}; "
                         "drop --seed (the file's seed is recorded)")
    args.seed = start.get("seed") if args.packing is not None else (None if start.get("seed") is None else seed)
    return start


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="python3 -m reference", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    listing = sub.add_parser("list", help="list preset scenes and sweeps, one per line: name, kind, description")
    listing.add_argument("--json", action="store_true", help="a JSON list of {name, kind, description}")
    run = sub.add_parser("run", help="run a scene and write a run directory")
    scene_arguments(run)
    run.add_argument("--law", choices=sorted(LAWS), help=f"contact law (default {DEFAULT_LAW})")
    run.add_argument("--integrator", choices=sorted(INTEGRATORS), help=f"default {DEFAULT_INTEGRATOR}")
    run.add_argument("--out", type=output_path, help="run directory to write")
    run.add_argument("--resume", type=output_path, metavar="DIR", help="continue the killed or failed run in DIR from "
                     "its last checkpoint (scene, law, integrator and packing are read from DIR/meta.json)")
    run.add_argument("--quiet", action="store_true", help="no progress output")
    run.add_argument("--ledger", action="store_true", help="also record the energy ledger (lee1993 only; steps "
                     "about a quarter slower)")
    batch = sub.add_parser("batch", help="run several systems (seeds, sweep points) together in one vectorised "
                           "step, from a JSON spec; finished members are skipped, a killed batch resumes")
    batch.add_argument("spec", type=Path, help='JSON: {"law": ..., "integrator": ..., "checkpoint": FILE, '
                       '"members": [{"scene": S, "overrides": {...}, "seed": K, "packing": FILE, "out": DIR}]}')
    batch.add_argument("--quiet", action="store_true", help="no progress output")
    pack = sub.add_parser("pack", help="make a settled packing file")
    pack.add_argument("scene", help="preset name (see 'list') or path to a .toml scene file")
    pack.add_argument("--seed", type=seed_number, default=DEFAULT_SEED,
                      help=f"seed of the random packing (default {DEFAULT_SEED})")
    pack.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                      help="scene override, e.g. box.n=300 (repeatable; default none)")
    pack.add_argument("--out", type=output_path, required=True, help="packing file to write (.npz)")
    pack.add_argument("--force", action="store_true", help="replace an existing packing file (only a packing "
                      "file: anything else is refused)")
    return parser


def command_list(args) -> int:
    print(catalogue_text(args.json))
    return EXIT_OK


def command_pack(args) -> int:
    args.steps, args.packing = None, None
    scene = command_line_scene(args.scene, args.overrides, uncapped=True)  # the same packing with or without a cap
    with writer_lock(args.out):
        check_new_file(args.out, args.force)
        with removed_on_error(args.out):  # also the directories made for it
            writable(args.out.parent, f"--out {args.out}")
            made = obtain_packing(scene, args)
            digest = packing.save_packing(args.out, made)
    print(f"{scene['name']}: {len(made['radius'])} discs settled in {made['settle_steps']} steps "
          f"(KE/disc {made['ke_per_particle']:.2e} erg) -> {args.out} sha256 {digest[:12]}")
    return EXIT_OK


def check_new_file(path: Path, force: bool) -> None:
    """Refuse, before any work, an output file that is a directory, that exists (unless ``force``, and then
    only a packing file), or whose directory exists but is no directory."""
    if path.is_dir():
        raise SceneError(f"--out {path} is a directory; give a file name such as {path / 'packing.npz'}")
    check_file_output(path, force, is_packing_file)
    parent = next((p for p in path.absolute().parents if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise SceneError(f"--out {path}: {parent} is a file, not a directory")


def is_packing_file(path: Path) -> bool:
    """Whether ``path`` reads as a packing file (what ``pack --force`` may replace)."""
    try:
        packing.load_packing(path)
    except (packing.PackingError, ValueError):
        return False
    return True


def command_run(args) -> int:
    if args.resume is not None:
        with writer_lock(args.resume, "--resume"):
            scene, start = resume_arguments(args)
            return drive_run(scene, start, args)
    if args.scene is None or args.out is None:
        raise SceneError("run needs a SCENE and --out DIR (or --resume DIR)")
    args.law, args.integrator = args.law or DEFAULT_LAW, args.integrator or DEFAULT_INTEGRATOR
    if args.ledger and args.law != "lee1993":
        raise SceneError(f"--ledger needs the lee1993 law, not {args.law}")
    scene = resolve_scene(args)
    with writer_lock(args.out):  # checked again under the lock: a second writer may have started meanwhile
        return start_run(scene, args)


def start_run(scene: dict, args) -> int:
    """A new run of ``scene`` into ``args.out`` (whose writer lock the caller holds)."""
    if (args.out / "meta.json").exists():
        raise SceneError(f"{args.out} already holds a run; choose another --out (or --resume it)")
    if args.out.exists() and not args.out.is_dir():
        raise SceneError(f"--out {args.out} is a file; give a directory for the run")
    # What this command creates goes again on bad input or a Ctrl-C before the run has started; a started
    # run (meta.json written) stays, resumable.
    with removed_on_error(args.out, keep=lambda: (args.out / "meta.json").exists()):
        writable(args.out, f"--out {args.out}")
        start = obtain_packing(scene, args, args.quiet)
        if "file" not in start and not start["as_given"]:
            start["hash"] = packing.save_packing(args.out / "packing.npz", start)
            start["file"] = str((args.out / "packing.npz").resolve())
        return drive_run(scene, start, args)


def drive_run(scene: dict, start: dict, args) -> int:
    """Run (or continue, with --resume) the driven phase from ``start`` into ``args.out``."""
    for warning in check_time_step(scene):
        print(f"warning: {warning}", file=sys.stderr)
    label = f"{scene['name']} reference/{args.law}+{args.integrator}"
    bar = Progress(scene["run"]["steps"], label, enabled=not args.quiet)
    try:
        meta = engine.run(scene, start["radius"], start["pos"], start["vel"], args.out, args.law, args.integrator,
                          args.seed, packing.packing_info(start), bar.update, resume=args.resume is not None,
                          ledger=args.ledger)
    finally:
        bar.close()
    print(summary_line(label, meta, args.out))
    return EXIT_OK


def resume_arguments(args) -> tuple[dict, dict]:
    """Scene and packing of the run to resume; sets args.out, law, integrator and seed from its meta.json.
    Refuses arguments that would change the run and a packing file that is not the one it started from."""
    given = [name for name, value in (("SCENE", args.scene), ("--steps", args.steps), ("--set", args.overrides),
                                      ("--packing", args.packing), ("--seed", args.seed), ("--law", args.law),
                                      ("--integrator", args.integrator), ("--out", args.out)) if value]
    if given:
        raise SceneError(f"--resume continues the run with its own settings; drop {', '.join(given)}")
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
    recorded = meta["packing"]
    if recorded.get("file") is None:  # an explicit start used as given: nothing was saved, the scene is the start
        start = packing.explicit_packing(scene)
        if recorded.get("scene_hash") not in (None, start["scene_hash"]):
            raise SceneError(f"{args.resume}: its explicit start no longer matches the recorded scene hash")
        return scene, start
    start = packing.load_packing(recorded["file"], scene)
    if start["hash"] != recorded.get("hash"):
        raise SceneError(f"{args.resume}: its packing file {recorded['file']} has changed since the run started "
                         f"(sha256 {start['hash'][:12]}, recorded {str(recorded.get('hash'))[:12]}); restore it "
                         "or start a new run")
    return scene, start


def summary_line(label: str, meta: dict, out: Path) -> str:
    """One line: steps, wall-clock, throughput, where the run is and how to read its observables."""
    return (f"{label}: {meta['steps_this_process']} steps in {meta['wall_clock_s']:.1f} s "
            f"({meta['particle_steps_per_s']:.0f} particle-steps/s) -> {out} "
            f"(observables: {hint('compare', 'summary', out)})")


def command_batch(args) -> int:
    spec = batch_spec.read_spec(args.spec)
    entries = batch_spec.check_members(args.spec, spec)  # every member checked before any file is written
    outputs = [entry.out for entry in entries] + ([Path(spec["checkpoint"])] if spec["checkpoint"] else [])
    with ExitStack() as held:  # one batch at a time writes a member's run (or the checkpoint)
        for path in outputs:
            held.enter_context(writer_lock(path, f"{args.spec}: output"))
        return run_members(args, spec, entries)


def run_members(args, spec: dict, entries: list) -> int:
    """Run the members of a checked batch spec that are not complete yet (their writer locks held)."""
    members = [batch_member(entry) for entry in entries if not entry.complete]
    if not members:
        print(f"{args.spec}: all {len(entries)} members already complete")
        return EXIT_OK
    law, integrator, checkpoint = spec["law"], spec["integrator"], spec["checkpoint"]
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


def batch_member(entry: batch_spec.Entry) -> engine.Member:
    """One checked member of a batch spec (:func:`reference.batch_spec.check_members`): its scene and its
    packing, made and saved when the file is missing (or read, when a member before it made it)."""
    if entry.start is not None:
        start = entry.start
    elif entry.packing.exists():
        start = packing.load_packing(entry.packing, entry.scene)
    else:
        start = packing.make_packing(entry.scene, entry.seed)
        start["hash"] = packing.save_packing(entry.packing, start)
        start["file"] = str(entry.packing.resolve())
    # the seed recorded is the one the packing was drawn from (None for an explicit start)
    return engine.Member(entry.scene, start["radius"], start["pos"], start["vel"], entry.out, start.get("seed"),
                         packing.packing_info(start))


COMMANDS = {"list": command_list, "run": command_run, "pack": command_pack, "batch": command_batch}


def main(argv=None) -> int:
    interrupt_on_sigterm()
    args = build_parser().parse_args(argv)
    try:
        return guarded(COMMANDS[args.command], args, (SceneError, packing.PackingError, FileExistsError, OutputRefused),
                       what_now=lambda: how_to_continue(args))
    except engine.BlowUp as err:
        print(f"run failed: {err}", file=sys.stderr)
        return EXIT_FAILED


def how_to_continue(args) -> str:
    """How to go on after this command stopped (Ctrl-C, a full disk): '' when it left nothing to continue."""
    out = getattr(args, "resume", None) or getattr(args, "out", None)  # pack and batch have no --resume
    if args.command == "run" and out is not None and (Path(out) / "meta.json").exists():
        return f"the run is kept; continue it with: {hint('reference', 'run', '--resume', out)}"
    if args.command == "batch":
        return "run the same command again: finished members are kept, the batch resumes from its checkpoint"
    return ""
