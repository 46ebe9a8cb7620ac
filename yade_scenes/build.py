"""A resolved scene and a packing -> a YADE scene: materials, bodies and the engine pipeline.

Bodies: the three walls first, in the order of :data:`reference.scenes.WALLS` (ids 0 left at x = 0,
1 right at x = W, 2 bottom at y = 0; ``utils.wall``, non-dynamic), then the N discs (ids 3 .. N+2, in packing
order) as spheres moving in the x-y plane without rotation (``blockedDOFs='zXYZ'``) whose ``state.mass`` is set
per the scene's ``options.mass`` (:func:`reference.particles.disc_masses`).

Materials: three ``FrictMat`` (particle, side wall, bottom wall) so that the friction, β_n and β_s of
particle-particle, particle-side and particle-bottom contacts are chosen by ``MatchMaker``s keyed on material
ids. For ``hertz-mindlin`` E and ν come from :func:`reference.mapping.mindlin_materials`; for ``lee1993`` E is a
placeholder that makes the law's force exactly zero, since the hook (:mod:`.lee_hook`) applies every contact's force.

Pipeline (one step), one literal engine list per law in :func:`build`::

    ForceResetter
    InsertionSortCollider(Sphere, Wall)      Verlet distance VERLET_FRACTION of the smallest radius
    InteractionLoop(Ig2 Sphere-Sphere / Wall-Sphere ScGeom, no anti-ratcheting;
                    Ip2_FrictMat_FrictMat_MindlinPhys; Law2_ScGeom_MindlinPhys_Mindlin)
    [lee1993] PyRunner: LeeHook.forces()     exact Eq. (1) of every contact (the law's own force is zero)
    [sine walls] HarmonicMotionEngine        vel_n = (x(t_{n+1}) - x(t_n)) / dt, exactly
    NewtonIntegrator(damping=0, gravity=(0, -g, 0))   leapfrog; moves the walls by pos += vel dt
    PyRunner: Sampler                        every sample_every steps, after the step (see sampler.py)

YADE moves its walls itself: a constant-velocity wall by its ``state.vel`` alone; a sinusoidal wall
x(t) = A sin 2πft by a ``HarmonicMotionEngine`` with the exact discrete prescription (notes/yade-2023.02a.md §4):
with h = 2πf dt, amplitude A sin(h/2)/(h/2) and phase h/2 - π/2, its velocity at t_n = O.time is
(x(t_{n+1}) - x(t_n))/dt, so Newton's pos += vel dt puts the wall at x(t_{n+1}). Placed after the law, the law
of step n sees the velocity (x(t_n) - x(t_{n-1}))/dt that brought the wall to x_n, which pairs with the leapfrog
particle velocities v_{n-1/2} (as in :class:`reference.integrators.Leapfrog`). Initial wall positions and
velocities come from the scene. O.dt is fixed.
"""
from __future__ import annotations

import __main__
import math
from dataclasses import dataclass, field

import numpy as np

from reference.mapping import mindlin_materials
from reference.particles import disc_masses

from .layout import FIRST_PARTICLE, WALL_AXIS, WALL_KIND, WALLS
from .yadeimport import vector3

LAWS = ("hertz-mindlin", "lee1993")
# dyn/cm^2, lee1993: the smallest positive double, so that the Ip2's kno and kso underflow to exactly 0 (E* = E²/...
# and G = E/3 fall below half of it) and Law2_ScGeom_MindlinPhys_Mindlin adds zero forces; E = 0 would make E* 0/0
PLACEHOLDER_YOUNG = 5e-324
PLACEHOLDER_POISSON = 0.5
# InsertionSortCollider's Verlet distance as a fraction of the smallest radius (YADE's negative convention).
# Measured side by side (3 interleaved repeats, 0.02-1.0 of r_min, native law): asym-shear is flat within the
# noise (±5 %) from 0.02 to 0.5 and 6 % slower at 1.0; vibrated-bottom is fastest at 0.5 (0.2: -12 %, 0.1: -26 %,
# 1.0: -25 %), where the plate's 1e-3 cm per step rebuilds a thinner list too often and a thicker one carries
# twice the virtual interactions. 0.5 is also YADE's default, which the bare baseline of the benchmark keeps.
VERLET_FRACTION = 0.5
HOOK_PREFIX = "_yade_scenes_"              # PyRunner commands run in __main__'s namespace


@dataclass
class BuiltScene:
    """Handles on a built YADE scene.

    radius, mass: (N,) cm, g of the discs (body ids FIRST_PARTICLE + k); materials: kind -> material id;
    mapped: the Hertz-Mindlin material mapping (hertz-mindlin only); engines: label -> engine object.
    """

    O: object
    scene: dict
    law: str
    radius: np.ndarray
    mass: np.ndarray
    particle_ids: list
    wall_ids: tuple = (0, 1, 2)
    materials: dict = field(default_factory=dict)
    mapped: dict | None = None
    hook: object = None
    engines: dict = field(default_factory=dict)


def register_callable(name: str, func) -> str:
    """Put ``func`` into ``__main__`` under a prefixed name and return the PyRunner command that calls it."""
    full = HOOK_PREFIX + name
    setattr(__main__, full, func)
    return f"{full}()"


def materials_for(scene: dict, law: str) -> dict:
    """Young's modulus E (dyn/cm^2), ν, β_n, β_s and μ per pair kind for the YADE materials.

    hertz-mindlin: :func:`reference.mapping.mindlin_materials`; lee1993: placeholder E, ν, zero β (the law's force
    is zero; the hook applies Eq. (1)) and the scene's μ.
    """
    if law == "hertz-mindlin":
        return mindlin_materials(scene)
    kinds = ("particle", "side", "bottom")
    return {"nu": PLACEHOLDER_POISSON, "young": {k: PLACEHOLDER_YOUNG for k in kinds},
            "betan": {k: 0.0 for k in kinds}, "betas": {k: 0.0 for k in kinds},
            "mu": {k: scene["contact"][k]["mu"] for k in kinds}}


def add_materials(yade, O, scene: dict, mat: dict) -> dict:
    """Append the particle, side-wall and bottom-wall FrictMat; returns kind -> material id."""
    ids = {}
    for kind in ("particle", "side", "bottom"):
        ids[kind] = O.materials.append(yade.wrapper.FrictMat(
            young=mat["young"][kind], poisson=mat["nu"], density=scene["particles"]["density"],
            frictionAngle=math.atan(mat["mu"][kind]), label=f"{kind}Mat"))
    return ids


def pair_matchmaker(yade, ids: dict, values: dict):
    """MatchMaker over material ids: (particle, kind) -> values[kind] for the three pair kinds."""
    p = ids["particle"]
    matches = [(p, p, values["particle"]), (p, ids["side"], values["side"]), (p, ids["bottom"], values["bottom"])]
    return yade.wrapper.MatchMaker(matches=matches, algo="val", val=0.0)


def wall_start(scene: dict) -> tuple[list, list]:
    """Reference point (cm) and velocity (cm/s) of each wall at t = 0, each a list of three (x, y).

    The velocity is the one that brought the wall there, (x(0) - x(-dt))/dt, as leapfrog pairs it with the
    discs' v_{-1/2}: v for a constant-velocity wall, A sin(2πf dt)/dt for a sinusoidal one, 0 for a fixed one.
    """
    dt = scene["run"]["dt"]
    rest = [(0.0, 0.0), (float(scene["box"]["width"]), 0.0), (0.0, 0.0)]
    vel = []
    for name in WALLS:
        w = scene["walls"][name]
        if w["motion"] == "velocity":
            vel.append(tuple(float(v) for v in w["velocity"]))
        elif w["motion"] == "sine":
            rate = math.sin(2.0 * math.pi * w["frequency"] * dt) / dt
            vel.append(tuple(float(a) * rate for a in w["amplitude"]))
        else:
            vel.append((0.0, 0.0))
    return rest, vel


def add_walls(yade, O, scene: dict, ids: dict) -> tuple:
    """Left, right and bottom walls at their t = 0 positions with their t = 0 velocities (:func:`wall_start`)."""
    from yade import utils
    pos, vel = wall_start(scene)
    Vector3 = vector3(yade)
    for k in range(len(WALLS)):
        b = utils.wall((pos[k][0], pos[k][1], 0.0), axis=WALL_AXIS[k], sense=0, material=ids[WALL_KIND[k]])
        wid = O.bodies.append(b)
        assert wid == k, "walls must be the first three bodies"
        O.bodies[wid].state.vel = Vector3(vel[k][0], vel[k][1], 0.0)
    return tuple(range(len(WALLS)))


def add_discs(yade, O, scene: dict, packing: dict, material: int) -> tuple[list, np.ndarray, np.ndarray]:
    """One sphere per disc of the packing; returns (body ids, radius (N,), mass (N,))."""
    from yade import utils
    radius = np.asarray(packing["radius"], float)
    pos, vel = np.asarray(packing["pos"], float), np.asarray(packing["vel"], float)
    mass = disc_masses(radius, scene["particles"]["density"], scene["options"]["mass"])
    Vector3 = vector3(yade)
    ids = []
    for k in range(len(radius)):
        b = utils.sphere((float(pos[k, 0]), float(pos[k, 1]), 0.0), float(radius[k]), material=material)
        b.state.blockedDOFs = "zXYZ"
        b.state.mass = float(mass[k])
        b.state.vel = Vector3(float(vel[k, 0]), float(vel[k, 1]), 0.0)
        ids.append(O.bodies.append(b))
    assert ids[0] == FIRST_PARTICLE
    return ids, radius, mass


def harmonic_engines(yade, scene: dict) -> list:
    """One HarmonicMotionEngine per sinusoidal wall, prescribing x(t) = A sin 2πft exactly at every step.

    YADE sets vel = -A' ω sin(ω t + φ) component-wise at t = O.time (the start of the step); with h = ω dt,
    A' = A sin(h/2)/(h/2) and φ = h/2 - π/2 this is A (sin ω(t + dt) - sin ωt)/dt.
    """
    return [yade.wrapper.HarmonicMotionEngine(ids=[k], A=a, f=f, fi=fi, label=f"{name}Motion")
            for k, name, a, f, fi in harmonic_engines_params(scene)]


def harmonic_engines_params(scene: dict) -> list[tuple]:
    """(wall id, wall name, A, f, fi) of each sinusoidal wall's HarmonicMotionEngine, the last three as
    (x, y, z) tuples in cm, Hz and rad (see :func:`harmonic_engines`)."""
    dt, out = scene["run"]["dt"], []
    for k, name in enumerate(WALLS):
        w = scene["walls"][name]
        if w["motion"] != "sine":
            continue
        f = float(w["frequency"])
        h = 2.0 * math.pi * f * dt
        gain = math.sin(h / 2.0) / (h / 2.0)
        a = tuple([float(c) * gain for c in w["amplitude"]] + [0.0])
        out.append((k, name, a, (f, f, f), (h / 2.0 - math.pi / 2.0,) * 3))
    return out


def interaction_loop(yade, ids: dict, mat: dict):
    """InteractionLoop with anti-ratcheting off, Hertzian wall radii, and per-pair-kind μ, β_n, β_s."""
    w = yade.wrapper
    friction = pair_matchmaker(yade, ids, {k: math.atan(v) for k, v in mat["mu"].items()})
    ip2 = w.Ip2_FrictMat_FrictMat_MindlinPhys(betan=pair_matchmaker(yade, ids, mat["betan"]),
                                              betas=pair_matchmaker(yade, ids, mat["betas"]),
                                              frictAngle=friction)
    return w.InteractionLoop([w.Ig2_Sphere_Sphere_ScGeom(avoidGranularRatcheting=False),
                              w.Ig2_Wall_Sphere_ScGeom(noRatch=False, hertzian=True)],
                             [ip2], [w.Law2_ScGeom_MindlinPhys_Mindlin()], label="interactionLoop")


def build(yade, scene: dict, packing: dict, law: str) -> BuiltScene:
    """Reset YADE's current scene and build ``scene`` from ``packing`` for ``law`` (hertz-mindlin | lee1993).

    The sampler is not attached here (see :func:`attach_sampler`). Returns the handles.
    """
    if law not in LAWS:
        raise ValueError(f"unknown law '{law}' (choose from {', '.join(LAWS)})")
    w = yade.wrapper
    O = yade.Omega()
    O.reset()
    mat = materials_for(scene, law)
    ids = add_materials(yade, O, scene, mat)
    wall_ids = add_walls(yade, O, scene, ids)
    pids, radius, mass = add_discs(yade, O, scene, packing, ids["particle"])
    built = BuiltScene(O=O, scene=scene, law=law, radius=radius, mass=mass, particle_ids=pids, wall_ids=wall_ids,
                       materials=ids, mapped=mat if law == "hertz-mindlin" else None)
    gravity = (0.0, -scene["gravity"], 0.0)
    if law == "hertz-mindlin":
        O.engines = [
            w.ForceResetter(label="forceResetter"),
            w.InsertionSortCollider([w.Bo1_Sphere_Aabb(), w.Bo1_Wall_Aabb()], verletDist=-VERLET_FRACTION,
                                    label="collider"),
            interaction_loop(yade, ids, mat),
            *harmonic_engines(yade, scene),
            w.NewtonIntegrator(damping=0.0, gravity=gravity, label="newton"),
        ]
    else:
        from .lee_hook import LeeHook
        built.hook = LeeHook(yade, O, scene, radius, mass)
        O.engines = [
            w.ForceResetter(label="forceResetter"),
            w.InsertionSortCollider([w.Bo1_Sphere_Aabb(), w.Bo1_Wall_Aabb()], verletDist=-VERLET_FRACTION,
                                    label="collider"),
            interaction_loop(yade, ids, mat),
            w.PyRunner(command=register_callable("lee_forces", built.hook.forces), iterPeriod=1, initRun=True,
                       label="leeForces"),
            *harmonic_engines(yade, scene),
            w.NewtonIntegrator(damping=0.0, gravity=gravity, label="newton"),
        ]
    O.dt = scene["run"]["dt"]
    built.engines = {e.label: e for e in O.engines}
    return built


FORCE_STAGES = ("forceResetter", "collider", "interactionLoop", "leeForces")


def initial_evaluation(built: BuiltScene) -> None:
    """Forces at the initial state x_0, v_{-1/2} without advancing: run the stages up to the law (and the hook)
    once. Afterwards ``O.forces`` holds the forces of step 0 and O.iter is still 0; finish step 0 with
    :func:`first_step`, which reuses them (the reference's first step uses the same forces).
    """
    e, hook = built.engines, built.hook
    # the hook's methods are called directly: calling its PyRunners would count as their run at iteration 0
    for stage in (e["forceResetter"], e["collider"], e["interactionLoop"], hook and hook.forces):
        if stage:
            stage()


def first_step(built: BuiltScene) -> None:
    """Step 0 after :func:`initial_evaluation`: the force stages are switched off for this one step (their
    forces are already in O.forces, and the contact histories already hold this step's increment); the wall
    engines, NewtonIntegrator and the sampler run as in every step."""
    stages = [built.engines[label] for label in FORCE_STAGES if label in built.engines]
    for engine in stages:
        engine.dead = True
    try:
        built.O.run(1, True)
    finally:
        for engine in stages:
            engine.dead = False
