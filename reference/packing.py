"""Initial packings: a random non-overlapping insertion, a lattice or the scene's explicit positions, then
settling under gravity with the scene's own law.

A packing file (``.npz``) holds ``radius`` (N,), ``pos`` (N, 2), ``vel`` (N, 2) and its provenance (start,
jitter, seed, scene hash, settling steps, final kinetic energy per disc, threshold) including ``made_for``: the
values of the scene keys that shape it (:data:`SHAPE_KEYS`: the box, which places the walls at x = 0, x = W and
y = 0 while settling, and the radius distribution). A run refuses a file whose ``made_for`` differs from its
scene, naming the first key that differs, and checks the arrays themselves (disc count, discs inside the box,
radii the distribution can draw), which also covers files written before ``made_for`` was recorded. Contact
parameters, options and the walls' motions may differ: the same settled pile is sheared or shaken in many
ways. Its identity is the SHA-256 of the file. Both engines start their driven phase from the same packing
file. Same seed → same packing.

Lattices (``packing.start``) are for monodisperse discs of radius a, filling the box from the bottom row up
(the row at y = a on the bottom wall). A row holds m = floor(W / 2a) sites. When W is not a whole number of
diameters the row is spread evenly so that its outermost discs touch both sidewalls: the centre spacing is
s = (W − 2a)/(m − 1) >= 2a and the slack W − 2am is shared out as equal gaps between neighbours in a row (for
W = 3.1, a = 0.1: m = 15, s = 0.2071 cm, gaps of 0.0071 cm), so that both walls hold the lattice from the
start. ``square``: columns, rows 2a apart. ``hexagonal``: every other row holds m − 1 sites offset by s/2
(a radius when W fits), rows sqrt((2a)² − (s/2)²) apart so that each disc rests on the two below it. A partly
filled top row takes the sites nearest the box centre. Without jitter a lattice does not depend on the seed.

Benchmark starts (:func:`rows_packing`): the scene's discs (any size distribution) in rows across the box
with small random gaps, settled to rest or for a fixed number of steps; quick to make at any N.

Which packing a run starts from (:func:`obtain_packing`, the one order for every command): a packing file when
one is given (never with explicit positions, whose scene gives the start), else the scene's own start — the
explicit list (as given or settled, :func:`explicit_packing`), a lattice, or a random insertion drawn from
the seed — settled by :func:`settle`.
"""
from __future__ import annotations

import hashlib
import json
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from .engine import MAX_OVERLAP_RATIO, Simulation
from .outputs import write_npz_atomic
from .particles import draw_radii
from .scenes import scene_hash


class PackingError(RuntimeError):
    """Insertion or settling failed, or a packing file does not fit the scene."""


# The scene keys that shape a settled packing and must match for a run to start from it (dotted keys).
SHAPE_KEYS = ("box.width", "box.n", "particles.radii", "particles.mean", "particles.sd", "particles.min",
              "particles.max")
# What np.load and the zip reader raise for a truncated or corrupted file (beyond OSError and ValueError).
CORRUPT_FILE_ERRORS = (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile, zlib.error)
# The arrays of a packing file and the trailing shape of each (N discs): radius (N,), pos and vel (N, 2).
PACKING_ARRAYS = {"radius": (), "pos": (2,), "vel": (2,)}
# Provenance fields that readers use, and their JSON types.
INFO_TYPES = {"seed": (int, type(None)), "made_for": (dict,), "scene_hash": (str,)}
REMAKE = "make it again with 'python3 -m reference pack'"


def shape_of(scene: dict) -> dict:
    """The values of :data:`SHAPE_KEYS` in a resolved scene, keyed by dotted key (a packing's ``made_for``)."""
    return {key: scene[key.split(".")[0]][key.split(".")[1]] for key in SHAPE_KEYS}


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


def lattice(scene: dict, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Sites of the scene's lattice start (see the module docstring), jittered by ``packing.jitter``.

    Returns radius (N,) and pos (N, 2), cm. Raises :class:`PackingError` when a row has room for fewer than
    two discs.
    """
    n, width, a = scene["box"]["n"], scene["box"]["width"], scene["particles"]["mean"]
    kind, d = scene["packing"]["start"], 2.0 * a
    m = int(np.floor(width / d * (1 + 1e-12)))  # a box of exactly m diameters holds m discs despite round-off
    if m < 2:
        raise PackingError(f"a {kind} lattice needs room for two discs per row: box.width {width} < {2 * d}")
    spacing = (width - d) / (m - 1)
    rise = d if kind == "square" else float(np.sqrt(d * d - 0.25 * spacing * spacing))
    rows = []
    while sum(len(r) for r in rows) < n:
        offset = kind == "hexagonal" and len(rows) % 2 == 1
        x = a + spacing * (np.arange(m - 1) + 0.5 if offset else np.arange(m))
        rows.append(np.column_stack((x, np.full(len(x), a + rise * len(rows)))))
    *full, top = rows
    missing = n - sum(len(r) for r in full)
    central = np.sort(np.argsort(np.abs(top[:, 0] - 0.5 * width), kind="stable")[:missing])
    pos = np.concatenate(full + [top[central]])
    jitter = scene["packing"]["jitter"]
    if jitter > 0:
        pos = pos + rng.uniform(-jitter, jitter, pos.shape)
    return np.full(n, a), pos


def initial_positions(scene: dict, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Radius (N,) and pos (N, 2) before settling: the explicit list, a lattice or a random insertion."""
    p = scene["particles"]
    if p["radii"] == "explicit":
        return np.asarray(p["radius"], float), np.asarray(p["pos"], float).reshape(-1, 2)
    if scene["packing"]["start"] == "random":
        return insert_random(scene, rng)
    return lattice(scene, rng)


# Settling is a preparation, not a result, and departs from the driven phase in two recorded ways:
# * the truncated shear spring, whatever the scene's option: with the total-ds rule the Coulomb force at the
#   cap depends on displacement only, so tangential motion is never dissipated (γ_s = 0) and the kinetic
#   energy per disc stays near 3e-4 erg for 4e5 steps (asym-shear, seed 1) instead of decaying;
# * leapfrog: Gear's corrector is unstable for the stiff sidewall springs of Fig. 2 (k_s = 1e6, see the time
#   step bound in scenes.schema), where the kinetic energy per disc stalled at 2.6e-5 erg (and reached 1 erg
#   with a tangential dashpot) while leapfrog settles below 1e-6 erg within 5e4 steps.
SETTLE_SHEAR_HISTORY = "truncated"
SETTLE_INTEGRATOR = "leapfrog"


def settling_simulation(scene: dict, radius, pos) -> Simulation:
    """The discs (radius (N,), pos (N, 2), at rest) in the scene's box with fixed walls, under ``lee1993``
    with the scene's parameters and ``normal`` option, the truncated shear spring
    (:data:`SETTLE_SHEAR_HISTORY`) and :data:`SETTLE_INTEGRATOR`."""
    fixed = {**scene, "walls": {name: {**w, "motion": "fixed"} for name, w in scene["walls"].items()},
             "options": {**scene["options"], "shear_history": SETTLE_SHEAR_HISTORY}}
    return Simulation(fixed, radius, pos, np.zeros_like(pos), integrator=SETTLE_INTEGRATOR)


def settle(scene: dict, radius, pos, progress=None) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Let the discs fall and settle (:func:`settling_simulation`) until kinetic energy per disc < threshold.

    Returns pos, vel (N, 2), steps, kinetic energy per disc (erg); ``progress(steps, ke)`` at every check.
    """
    cfg = scene["packing"]
    sim = settling_simulation(scene, radius, pos)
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


def row_positions(scene: dict, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The scene's discs (radii drawn as for a random start) in rows across the box, left to right, with
    random gaps of 0–0.01 cm and heights jittered by 0–0.005 cm; rows 2 a_max + 0.01 cm apart, so no two
    discs overlap. Returns radius (N,) and pos (N, 2), cm."""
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


def rows_packing(scene: dict, seed: int, settle_steps: int | None = None) -> dict:
    """A benchmark start: :func:`row_positions` from ``seed``, settled to the scene's kinetic-energy
    threshold (``settle_steps`` None, :func:`settle`) or for exactly ``settle_steps`` steps (not to rest).
    Returns the packing dict (as :func:`make_packing`; ``start`` = 'rows')."""
    radius, pos = row_positions(scene, np.random.default_rng(seed))
    if settle_steps is None:
        pos, vel, steps, ke = settle(scene, radius, pos)
        threshold = scene["packing"]["ke_per_particle"]
    else:
        sim = settling_simulation(scene, radius, pos)
        sim.advance(settle_steps)
        sim.check()
        pos, vel, steps = sim.integrator.pos.copy(), sim.integrator.vel.copy(), settle_steps
        ke, threshold = float(sim.kinetic_energy()[0]) / len(radius), float("nan")
    return {"radius": radius, "pos": pos, "vel": vel, "seed": seed, "scene_hash": scene_hash(scene),
            "made_for": shape_of(scene), "scene_name": scene["name"], "start": "rows", "jitter": 0.0, "as_given": "",
            "settle_steps": steps,
            "ke_per_particle": ke, "ke_threshold": threshold, "settle_shear_history": SETTLE_SHEAR_HISTORY,
            "settle_integrator": SETTLE_INTEGRATOR}


def obtain_packing(scene: dict, path=None, seed: int | None = 1, progress=None) -> dict:
    """The packing a run of ``scene`` starts from, in the one order of the module docstring: the file
    ``path`` when given (checked against the scene), else :func:`make_packing` with ``seed``. Raises
    :class:`PackingError` for a file combined with explicit positions, or a file that does not fit."""
    if path is not None:
        if start_of(scene) == "explicit":
            raise PackingError("a packing file cannot be combined with explicit positions "
                               "(particles.radii = 'explicit'): the scene gives the start")
        return load_packing(path, scene)
    return make_packing(scene, seed, progress)


def make_packing(scene: dict, seed: int | None, progress=None) -> dict:
    """The settled start of a scene (as given when an explicit scene says why in ``packing.as_given``).

    Returns the packing as a dict of arrays (radius (N,), pos and vel (N, 2)) and provenance; ``seed`` draws
    the random insertion or the lattice jitter (None for explicit scenes, which need none).
    """
    cfg = scene["packing"]
    if cfg["as_given"]:
        return explicit_packing(scene)
    seed = None if start_of(scene) == "explicit" else seed
    radius, pos = initial_positions(scene, np.random.default_rng(seed))
    pos, vel, steps, ke = settle(scene, radius, pos, progress)
    return {"radius": radius, "pos": pos, "vel": vel, "seed": seed, "scene_hash": scene_hash(scene),
            "made_for": shape_of(scene), "scene_name": scene["name"], "start": start_of(scene),
            "jitter": cfg["jitter"], "as_given": "",
            "settle_steps": steps, "ke_per_particle": ke, "ke_threshold": cfg["ke_per_particle"],
            "settle_shear_history": SETTLE_SHEAR_HISTORY, "settle_integrator": SETTLE_INTEGRATOR}


def explicit_packing(scene: dict) -> dict:
    """The start of a scene with ``particles.radii = 'explicit'``: its particle list (radius (N,), pos and
    vel (N, 2)) as given when ``packing.as_given`` says why, otherwise settled like any other start."""
    p, n, reason = scene["particles"], scene["box"]["n"], scene["packing"]["as_given"]
    if not reason:
        return make_packing(scene, None)
    vel = np.asarray(p["vel"], float).reshape(n, 2) if p["vel"] else np.zeros((n, 2))
    given = {"radius": np.asarray(p["radius"], float), "pos": np.asarray(p["pos"], float).reshape(n, 2),
             "vel": vel, "seed": None, "scene_hash": scene_hash(scene), "made_for": shape_of(scene),
             "scene_name": scene["name"],
             "start": "explicit", "jitter": 0.0, "as_given": reason, "settle_steps": 0,
             "ke_per_particle": None, "ke_threshold": None}  # not settled: no energy criterion
    where = f"scene '{scene['name']}' (particles.pos, particles.radius, particles.vel)"
    check_arrays(where, given)
    check_fits(given, scene, where)  # used as given: step 0 is this state
    return given


def start_of(scene: dict) -> str:
    """'explicit' for an explicit particle list, else packing.start (random, hexagonal, square)."""
    return "explicit" if scene["particles"]["radii"] == "explicit" else scene["packing"]["start"]


IDENTITY = ("file", "hash")  # of a loaded packing: where its file is and the file's SHA-256


def save_packing(path: str | os.PathLike, packing: dict) -> str:
    """Write a packing atomically (through a hidden temporary file, removed when the write fails); returns
    its SHA-256. The parent directory must exist or be creatable; raises OSError when it cannot be written and
    :class:`PackingError` (before writing) for arrays that :func:`check_arrays` refuses."""
    path = Path(path)
    check_arrays(path, packing)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: packing[k] for k in PACKING_ARRAYS}
    info = {k: v for k, v in packing.items() if k not in arrays and k not in IDENTITY}
    write_npz_atomic(path, {**arrays, "info": np.array(json.dumps(info))})
    return file_hash(path)


def file_hash(path) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def load_packing(path: str | os.PathLike, scene: dict | None = None) -> dict:
    """Read a packing file and check its arrays and provenance (:func:`check_arrays`, :func:`check_info`);
    with ``scene``, check that it fits (:func:`check_fits`). Raises :class:`PackingError` naming the file for
    a missing, truncated, corrupted or malformed file and for one that does not fit."""
    try:
        data = np.load(path)
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise PackingError(f"{path}: not a packing file: a single array, not an .npz archive; {REMAKE}")
        with data:
            missing = [k for k in (*PACKING_ARRAYS, "info") if k not in data.files]
            if missing:
                raise PackingError(f"{path}: not a packing file: it lacks the array '{missing[0]}' (it holds "
                                   f"{', '.join(data.files) or 'none'}); {REMAKE}")
            packing = {k: data[k] for k in PACKING_ARRAYS}
            info = data["info"]
        packing.update(check_info(path, info))
        packing["hash"] = file_hash(path)
    except CORRUPT_FILE_ERRORS as err:
        raise PackingError(f"{path}: not a readable packing file ({type(err).__name__}: {err}); {REMAKE}") from None
    check_arrays(path, packing)
    packing["file"] = str(Path(path).resolve())
    if scene is not None:
        check_fits(packing, scene, path)
    return packing


def check_arrays(path, packing: dict) -> None:
    """Raise :class:`PackingError` naming ``path`` and the array unless ``radius`` is (N,) and ``pos`` and
    ``vel`` are (N, 2) (N >= 1), all of real floating dtype, finite, with every radius > 0 (cm, cm/s)."""
    n = np.shape(packing["radius"])[0] if np.ndim(packing["radius"]) == 1 else None
    for key, shape in PACKING_ARRAYS.items():
        a = np.asarray(packing[key])
        want = "(N,)" if shape == () else f"(N, {shape[0]})"
        if a.ndim != 1 + len(shape) or a.shape[1:] != shape or (n is not None and len(a) != n) or len(a) == 0:
            raise PackingError(f"{path}: array '{key}' has shape {a.shape}, not {want} with N = "
                               f"{n or 'len(radius) >= 1'}; {REMAKE}")
        if a.dtype.kind != "f":
            raise PackingError(f"{path}: array '{key}' has dtype {a.dtype}, not a real float; {REMAKE}")
        bad = np.flatnonzero(~np.isfinite(a).reshape(len(a), -1).all(axis=1))
        if len(bad):
            raise PackingError(f"{path}: array '{key}' is not finite at disc {bad[0]} ({len(bad)} discs); {REMAKE}")
    small = np.flatnonzero(packing["radius"] <= 0)
    if len(small):
        raise PackingError(f"{path}: array 'radius' is {packing['radius'][small[0]]:g} <= 0 at disc {small[0]}; "
                           f"{REMAKE}")


def check_info(path, info: np.ndarray) -> dict:
    """The provenance of a packing file: the JSON object in its 0-d string array ``info``, whose keys must not
    shadow the arrays and whose ``seed``, ``made_for`` and ``scene_hash`` have their types. Raises
    :class:`PackingError` naming ``path`` and the field."""
    try:
        value = json.loads(str(info)) if info.ndim == 0 and info.dtype.kind == "U" else None
    except ValueError:
        value = None
    if not isinstance(value, dict):
        raise PackingError(f"{path}: array 'info' is not a JSON object in a string; {REMAKE}")
    for key, types in INFO_TYPES.items():
        if key in value and not (isinstance(value[key], types) and not isinstance(value[key], bool)):
            raise PackingError(f"{path}: info field '{key}' is {value[key]!r}, not of type "
                               f"{' or '.join(t.__name__ for t in types)}; {REMAKE}")
    shadowing = sorted(set(value) & set(PACKING_ARRAYS))
    if shadowing:
        raise PackingError(f"{path}: info field '{shadowing[0]}' would replace an array; {REMAKE}")
    # where the file is and its hash are the file's own, never a record inside it (one re-saved from a loaded
    # packing may carry the old ones)
    return {k: v for k, v in value.items() if k not in IDENTITY}


def check_fits(packing: dict, scene: dict, path) -> None:
    """Raise :class:`PackingError` naming the first way the packing does not fit ``scene``: a key of its
    ``made_for`` that differs, then its arrays (box.n discs, every disc inside the box at rest, radii the
    scene's distribution can draw, no overlap at step 0 beyond the blow-up bound)."""
    want = shape_of(scene)
    for key, value in packing.get("made_for", {}).items():
        if key in want and value != want[key]:
            raise PackingError(f"{path} was made for {key} = {value!r} but the scene has {key} = {want[key]!r}; "
                               "make a packing for this scene with 'python3 -m reference pack'")
    n, p = scene["box"]["n"], scene["particles"]
    a = np.asarray(packing["radius"], float)
    if len(a) != n:
        raise PackingError(f"{path} holds {len(a)} discs but the scene has box.n = {n}")
    check_inside(packing, scene, path)
    # Radii are stored as drawn (float64, no arithmetic), so the bounds hold exactly; 1e-12 relative allows
    # for a distribution written in other decimal digits.
    if p["radii"] == "mono" and not np.allclose(a, p["mean"], rtol=1e-12, atol=0.0):
        raise PackingError(f"{path} holds radii {a.min():.4g}..{a.max():.4g} cm but the scene has mono discs "
                           f"of particles.mean = {p['mean']}")
    if p["radii"] == "gaussian" and (a.min() < p["min"] * (1 - 1e-12) or a.max() > p["max"] * (1 + 1e-12)):
        raise PackingError(f"{path} holds radii {a.min():.4g}..{a.max():.4g} cm outside the scene's "
                           f"particles.min..max = {p['min']}..{p['max']}")
    check_overlaps(packing, path)


# How far a disc may reach beyond a wall's rest plane (x = 0, x = W, y = 0, where every wall is at t = 0), as
# a fraction of its radius: far deeper than any settled contact, and within the blow-up bound of the engines.
WALL_REACH = 0.5


def check_inside(packing: dict, scene: dict, path) -> None:
    """Raise :class:`PackingError` for a disc that reaches more than :data:`WALL_REACH` radii beyond the
    left wall (x = 0), the right wall (x = box.width) or the floor (y = 0)."""
    width, a = scene["box"]["width"], np.asarray(packing["radius"], float)
    x, y = np.asarray(packing["pos"], float).T
    beyond = {"left wall x = 0": a - x, f"right wall x = box.width = {width}": x + a - width, "floor y = 0": a - y}
    for wall, depth in beyond.items():
        out = np.flatnonzero(depth > WALL_REACH * a)
        if len(out):
            raise PackingError(f"{path} has {len(out)} discs outside the box of width {width} (disc {out[0]} at "
                               f"({x[out[0]]:.4g}, {y[out[0]]:.4g}) cm reaches {depth[out[0]]:.3g} cm beyond the "
                               f"{wall}); make a packing for this scene with 'python3 -m reference pack'")


def check_overlaps(packing: dict, path) -> None:
    """Raise :class:`PackingError` when two discs overlap at step 0 by more than the blow-up bound
    (:data:`reference.engine.MAX_OVERLAP_RATIO` of the smaller radius): such a run would fail at once."""
    a, pos = np.asarray(packing["radius"], float), np.asarray(packing["pos"], float)
    pairs = cKDTree(pos).query_pairs(2 * a.max(), output_type="ndarray")
    if not len(pairs):
        return
    i, j = pairs.T
    ratio = (a[i] + a[j] - np.hypot(*(pos[i] - pos[j]).T)) / np.minimum(a[i], a[j])
    worst = int(np.argmax(ratio))
    if ratio[worst] > MAX_OVERLAP_RATIO:
        raise PackingError(f"{path}: discs {i[worst]} and {j[worst]} overlap by {ratio[worst]:.2f} of the smaller "
                           f"radius at step 0 (blow-up bound {MAX_OVERLAP_RATIO}); make the packing again with "
                           "'python3 -m reference pack'")


def packing_info(packing: dict) -> dict:
    """Provenance of a packing for a run's meta.json."""
    keys = ("file", "hash", "seed", "scene_hash", "made_for", "scene_name", "start", "jitter", "as_given",
            "settle_steps", "ke_per_particle", "ke_threshold")
    return {k: packing.get(k) for k in keys}


def contact_free(radius: np.ndarray, pos: np.ndarray) -> bool:
    """True when no two discs overlap (used to check insertion)."""
    pairs = cKDTree(pos).query_pairs(2 * radius.max(), output_type="ndarray")
    d = np.hypot(*(pos[pairs[:, 0]] - pos[pairs[:, 1]]).T)
    return bool(np.all(d >= radius[pairs[:, 0]] + radius[pairs[:, 1]]))
