"""Initial packings: random non-overlapping insertion, then settling under gravity with the scene's own law.

A packing file (``.npz``) holds ``radius`` (N,), ``pos`` (N, 2), ``vel`` (N, 2) and its provenance (seed,
scene hash, settling steps, final kinetic energy per disc, threshold). Its identity is the SHA-256 of the
file. Both engines start their driven phase from the same packing file. Same seed → same packing.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from .engine import Simulation
from .particles import draw_radii
from .scenes import scene_hash


class PackingError(RuntimeError):
    """Insertion or settling failed, or a packing file does not fit the scene."""


def fill_height(scene: dict, radius: np.ndarray) -> float:
    """Height of the insertion region: the scene's, or room for the discs at area fraction 0.3."""
    if scene["box"]["fill_height"] > 0:
        return scene["box"]["fill_height"]
    return float(np.pi * np.sum(radius ** 2) / (0.3 * scene["box"]["width"]) + 2 * radius.max())


def insert_random(scene: dict, rng: np.random.Generator, max_tries: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """Random sequential insertion of non-overlapping discs inside the box, largest first.

    Returns radius (N,) and pos (N, 2). Raises :class:`PackingError` when a disc finds no room.
    """
    n, width = scene["box"]["n"], scene["box"]["width"]
    radius = np.sort(draw_radii(scene["particles"], n, rng))[::-1]
    height = fill_height(scene, radius)
    pos = np.zeros((n, 2))
    cell = 2 * radius.max()
    grid: dict[tuple[int, int], list[int]] = {}
    for k, a in enumerate(radius):
        for _ in range(max_tries):
            p = np.array([rng.uniform(a, width - a), rng.uniform(a, height - a)])
            cx, cy = int(p[0] // cell), int(p[1] // cell)
            near = [m for dx in (-1, 0, 1) for dy in (-1, 0, 1) for m in grid.get((cx + dx, cy + dy), ())]
            if not near or np.all(np.hypot(*(pos[near] - p).T) > radius[near] + a):
                pos[k] = p
                grid.setdefault((cx, cy), []).append(k)
                break
        else:
            raise PackingError(f"no room for disc {k} of {n} in a {width} x {height:.3g} cm region; "
                               "increase box.fill_height")
    order = rng.permutation(n)  # do not leave the discs sorted by size
    return radius[order], pos[order]


# Settling is a preparation, not a result, and departs from the driven phase in two recorded ways:
# * the truncated shear spring, whatever the scene's option: with the total-ds rule the Coulomb force at the
#   cap depends on displacement only, so tangential motion is never dissipated (γ_s = 0) and the kinetic
#   energy per disc stays near 3e-4 erg for 4e5 steps (asym-shear, seed 1) instead of decaying;
# * leapfrog: Gear's corrector is unstable for the stiff sidewall springs of Fig. 2 (k_s = 1e6, see the time
#   step bound in scenes.schema), where the kinetic energy per disc stalled at 2.6e-5 erg (and reached 1 erg
#   with a tangential dashpot) while leapfrog settles below 1e-6 erg within 5e4 steps.
SETTLE_SHEAR_HISTORY = "truncated"
SETTLE_INTEGRATOR = "leapfrog"


def settle(scene: dict, radius, pos, progress=None) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Let the discs fall and settle with fixed walls until kinetic energy per disc < threshold.

    Uses the scene's parameters and ``normal`` option with ``lee1993``, the truncated shear spring
    (:data:`SETTLE_SHEAR_HISTORY`) and :data:`SETTLE_INTEGRATOR`. Returns pos, vel, steps, ke.
    """
    fixed = {**scene, "walls": {name: {**w, "motion": "fixed"} for name, w in scene["walls"].items()},
             "options": {**scene["options"], "shear_history": SETTLE_SHEAR_HISTORY}}
    cfg = scene["packing"]
    sim = Simulation(fixed, radius, pos, np.zeros_like(pos), integrator=SETTLE_INTEGRATOR)
    ke = np.inf
    while sim.step_count < cfg["max_steps"]:
        sim.advance(cfg["check_every"])
        sim.check()
        ke = float(sim.kinetic_energy()[0]) / len(radius)
        if progress:
            progress(sim.step_count, ke)
        if ke < cfg["ke_per_particle"]:
            return sim.integrator.pos.copy(), sim.integrator.vel.copy(), sim.step_count, ke
    raise PackingError(f"packing did not settle in {cfg['max_steps']} steps (kinetic energy per disc {ke:.3g} erg "
                       f"> packing.ke_per_particle = {cfg['ke_per_particle']:.3g})")


def make_packing(scene: dict, seed: int, progress=None) -> dict:
    """Insert and settle; returns the packing as a dict of arrays and provenance."""
    rng = np.random.default_rng(seed)
    radius, pos = insert_random(scene, rng)
    pos, vel, steps, ke = settle(scene, radius, pos, progress)
    return {"radius": radius, "pos": pos, "vel": vel, "seed": seed, "scene_hash": scene_hash(scene),
            "scene_name": scene["name"], "settle_steps": steps, "ke_per_particle": ke,
            "ke_threshold": scene["packing"]["ke_per_particle"], "settle_shear_history": SETTLE_SHEAR_HISTORY,
            "settle_integrator": SETTLE_INTEGRATOR}


def explicit_packing(scene: dict) -> dict:
    """The particle list of a scene with ``particles.radii = 'explicit'`` (no insertion, no settling)."""
    p, n = scene["particles"], scene["box"]["n"]
    vel = np.asarray(p["vel"], float).reshape(n, 2) if p["vel"] else np.zeros((n, 2))
    return {"radius": np.asarray(p["radius"], float), "pos": np.asarray(p["pos"], float).reshape(n, 2),
            "vel": vel, "seed": None, "scene_hash": scene_hash(scene), "scene_name": scene["name"],
            "settle_steps": 0, "ke_per_particle": float("nan"), "ke_threshold": float("nan")}


def save_packing(path: str | os.PathLike, packing: dict) -> str:
    """Write a packing atomically; returns its SHA-256."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.npz")
    arrays = {k: packing[k] for k in ("radius", "pos", "vel")}
    info = {k: v for k, v in packing.items() if k not in arrays}
    np.savez(tmp, **arrays, info=np.array(json.dumps(info)))
    os.replace(tmp, path)
    return file_hash(path)


def file_hash(path) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def load_packing(path: str | os.PathLike, scene: dict | None = None) -> dict:
    """Read a packing file; with ``scene``, check it holds box.n discs inside the box."""
    try:
        with np.load(path) as data:
            packing = {k: data[k] for k in ("radius", "pos", "vel")}
            packing.update(json.loads(str(data["info"])))
    except (OSError, KeyError, ValueError) as err:
        raise PackingError(f"{path}: not a packing file ({err})") from None
    packing["hash"] = file_hash(path)
    packing["file"] = str(Path(path).resolve())
    if scene is not None:
        n, width = scene["box"]["n"], scene["box"]["width"]
        if len(packing["radius"]) != n:
            raise PackingError(f"{path} holds {len(packing['radius'])} discs but the scene has box.n = {n}")
        x, a = packing["pos"][:, 0], packing["radius"]
        if np.any(x - a < -0.5 * a) or np.any(x + a > width + 0.5 * a):
            raise PackingError(f"{path} has discs outside the box of width {width}")
    return packing


def packing_info(packing: dict) -> dict:
    """Provenance of a packing for a run's meta.json."""
    keys = ("file", "hash", "seed", "scene_hash", "scene_name", "settle_steps", "ke_per_particle", "ke_threshold")
    return {k: packing.get(k) for k in keys}


def contact_free(radius: np.ndarray, pos: np.ndarray) -> bool:
    """True when no two discs overlap (used to check insertion)."""
    pairs = cKDTree(pos).query_pairs(2 * radius.max(), output_type="ndarray")
    d = np.hypot(*(pos[pairs[:, 0]] - pos[pairs[:, 1]]).T)
    return bool(np.all(d >= radius[pairs[:, 0]] + radius[pairs[:, 1]]))
