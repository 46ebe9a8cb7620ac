"""A bare YADE run: the benchmark's baseline for ``python3 -m yade_scenes run --law hertz-mindlin``.

``/usr/bin/python3 -m yade_scenes.bare SCENE PACKING STEPS`` builds the scene from the packing file with the
native Hertz-Mindlin law (the same bodies, materials and engines as ``run``: :func:`yade_scenes.build.build`)
and runs ``STEPS`` steps with ``O.run`` and nothing of the project's Python during them: no sampler, no
checkpoint, no step-0 evaluation, no run directory; walls moved by YADE's own engines; the collider's Verlet
distance left at YADE's default. It prints one JSON line on stdout, ``{"stepping_s": s, "steps": n, "N": n,
"verlet_dist_cm": cm}`` (``stepping_s``: ``O.run`` only, as ``run`` records its ``stepping_s``). One thread.
Bad input: one line, exit 2.
"""
from __future__ import annotations

import json
import sys
import time

from reference.commandline import EXIT_BAD_INPUT

USAGE = "usage: python3 -m yade_scenes.bare SCENE PACKING STEPS"


def bare_run(yade, scene: dict, packing: dict, steps: int) -> dict:
    """Build ``scene`` from ``packing`` (native law, YADE's default Verlet distance) and time ``steps`` steps."""
    from .build import build
    built = build(yade, scene, packing, "hertz-mindlin")
    collider = built.engines["collider"]
    collider.verletDist = yade.wrapper.InsertionSortCollider().verletDist     # YADE's default
    t0 = time.perf_counter()
    built.O.run(steps, True)
    stepping = time.perf_counter() - t0
    return {"stepping_s": stepping, "steps": int(built.O.iter), "N": len(built.radius),
            "verlet_dist_cm": float(collider.verletDist)}


def parse(argv: list[str]) -> tuple[dict, dict, int]:
    """(scene, packing, steps) from the command line; raises ValueError with a one-line reason."""
    from reference.packing import load_packing
    from reference.scenes import SceneError, load_scene
    if len(argv) != 3:
        raise ValueError(USAGE)
    try:
        scene = load_scene(argv[0], {})
    except (SceneError, OSError) as err:
        raise ValueError(f"scene {argv[0]!r}: {err}") from None
    try:
        steps = int(argv[2])
    except ValueError:
        raise ValueError(f"STEPS must be a positive integer, not {argv[2]!r}") from None
    if steps <= 0:
        raise ValueError(f"STEPS must be a positive integer, not {argv[2]!r}")
    try:
        packing = load_packing(argv[1], scene)
    except Exception as err:  # any unreadable or mismatched file is bad input
        raise ValueError(f"packing {argv[1]!r}: {err}") from None
    return scene, packing, steps


def main(argv: list[str]) -> int:
    try:
        scene, packing, steps = parse(argv)
    except ValueError as err:
        print(f"yade_scenes.bare: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from .yadeimport import import_yade
    yade = import_yade(1)
    print(json.dumps(bare_run(yade, scene, packing, steps)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
