"""``python3 -m compare lammps run SCENE --out DIR [--packing F | --seed N] [--set KEY=VALUE ...] [--steps N]``.

The order of the other engines' ``run``: the scene resolved with ``--set`` then ``--steps``; LAMMPS's mapping
checked (:func:`.mapping.check_scene`); the packing read (``--packing``, checked against the scene) or made from
``--seed`` (:func:`reference.cli.obtain_packing`, the one order and the one seed rule) — all before anything is
written, so bad input is one line, exit 2, nothing on disk; then ``DIR/packing.npz`` when made here, and the run
(:func:`.engine.run`). The writer lock of ``DIR`` is held throughout. A scene that does not give
``options.shear_history`` runs with ``truncated`` (LAMMPS's ``linear_history``; one ``note:`` line says so).
Exit status: 0 complete, 1 failed (run directory marked failed), 2 bad input, 130 Ctrl-C.
"""
from __future__ import annotations

import sys
from pathlib import Path

from reference import packing
from reference.cli import command_line_scene, obtain_packing, summary_line
from reference.commandline import EXIT_FAILED, EXIT_OK, BadInput, writable
from reference.outputs import removed_on_error
from reference.ownership import writer_lock
from reference.progress import Progress
from reference.scenes import parse_override, raw_scene

from . import engine
from .mapping import Unsupported, check_scene

HISTORY_KEY = "options.shear_history"


def lammps_scene(name: str, sets: list[str], steps: int | None) -> dict:
    """The scene as LAMMPS runs it: ``options.shear_history`` is 'truncated' unless the file or ``--set`` gives
    it (a 'total' given is refused by :func:`.mapping.check_scene`). Raises SceneError, BadInput."""
    given = HISTORY_KEY in dict(parse_override(text) for text in sets)
    options = raw_scene(name).get("options")
    if not given and not (isinstance(options, dict) and "shear_history" in options):
        sets = [f"{HISTORY_KEY}=\"truncated\"", *sets]
        print(f"note: scene {name}: {HISTORY_KEY} = 'truncated': LAMMPS's linear_history spring is reset at the "
              "Coulomb cap (the default 'total' has no LAMMPS counterpart)", file=sys.stderr)
    scene = command_line_scene(name, sets, steps)
    try:
        check_scene(scene)
    except Unsupported as err:
        raise BadInput(f"scene {name}: {err}") from None
    return scene


def run_command(args) -> int:
    if args.scene is None or args.out is None:
        raise BadInput("run needs a SCENE and --out DIR")
    with writer_lock(args.out):
        return start_run(args)


def start_run(args) -> int:
    """A new LAMMPS run of ``args.scene`` into ``args.out`` (whose writer lock is held)."""
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out} is a file; give a directory for the run")
    if (out / "meta.json").exists():
        raise BadInput(f"{out} already holds a run; choose another --out")
    scene = lammps_scene(args.scene, args.overrides, args.steps)
    if engine.executable() is None:
        raise BadInput("LAMMPS is not installed (no lmp on /usr/bin or PATH): run 'make setup' as root, or "
                       "'sudo apt-get install -y lammps'")
    # What this command creates goes again on bad input or a Ctrl-C before the run starts; a started run
    # (meta.json written) stays, marked failed when it does not complete.
    with removed_on_error(out, keep=lambda: (out / "meta.json").exists()):
        writable(out, f"--out {out}")
        start = obtain_packing(scene, args, args.quiet)
        if "file" not in start and not start["as_given"]:
            start["hash"] = packing.save_packing(out / "packing.npz", start)
            start["file"] = str((out / "packing.npz").resolve())
        label = f"{scene['name']} lammps/{engine.LAW}"
        bar = Progress(scene["run"]["steps"], label, enabled=not args.quiet)
        try:
            meta = engine.run(scene, start, out, args.seed, bar.update, {"cli": " ".join(sys.argv)})
        except engine.RunFailed as err:
            print(f"run failed: {err} (run directory {out} marked failed)", file=sys.stderr)
            return EXIT_FAILED
        finally:
            bar.close()
    print(summary_line(label, meta, out))
    return EXIT_OK


def main(args) -> int:
    try:
        return {"run": run_command}[args.lammps_command](args)
    except engine.LammpsMissing as err:
        raise BadInput(str(err)) from None
