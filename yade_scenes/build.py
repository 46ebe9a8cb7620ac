"""A resolved scene and a packing -> a YADE scene: materials, bodies and the engine pipeline.

Bodies: the three walls first, in the order of :data:`reference.scenes.WALLS` (ids 0 left at x = 0,
1 right at x = W, 2 bottom at y = 0; ``utils.wall``, non-dynamic), then the N discs (ids 3 .. N+2, in packing
order) as spheres moving in the x-y plane without rotation (``blockedDOFs='zXYZ'``) whose ``state.mass`` is set
per the scene's ``options.mass`` (:func:`reference.particles.disc_masses`).

Materials: three ``FrictMat`` (particle, side wall, bottom wall) so that the friction, β_n and β_s of
particle-particle, particle-side and particle-bottom contacts are chosen by ``MatchMaker``s keyed on material
ids. For ``hertz-mindlin`` E and ν come from :func:`reference.mapping.mindlin_materials`; for ``lee1993`` they are
placeholders, since the hook (:mod:`.lee_hook`) overrides every contact's parameters before the law runs.

Pipeline (one step)::

    ForceResetter
    [lee1993] PyRunner: LeeHook.pre()        kno, kso, betan, shearElastic of every live contact
    InsertionSortCollider(Sphere, Wall)
    InteractionLoop(Ig2 Sphere-Sphere / Wall-Sphere ScGeom, no anti-ratcheting;
                    Ip2_FrictMat_FrictMat_MindlinPhys; Law2_ScGeom_MindlinPhys_Mindlin)
    [lee1993] PyRunner: LeeHook.fix()        exact Eq. (1) for new contacts and literal attraction
    [sine wall] PyRunner: WallDriver         vel = (x(t_{n+1}) - x_n) / dt
    NewtonIntegrator(damping=0, gravity=(0, -g, 0))   leapfrog; moves the walls by pos += vel dt
    PyRunner: Sampler                        every sample_every steps, after the step (see sampler.py)

Walls with constant velocity move by ``state.vel`` alone; sinusoidal walls are prescribed exactly at every step
by the driver (placed after the law, so the law sees the wall velocity (x_n - x_{n-1})/dt that pairs with the
leapfrog particle velocities v_{n-1/2}, as in :class:`reference.integrators.Leapfrog`). O.dt is fixed.
"""
from __future__ import annotations

import __main__
import math
from dataclasses import dataclass, field

import numpy as np

from reference import walls as ref_walls
from reference.mapping import mindlin_materials
from reference.particles import disc_masses
from reference.scenes import WALLS

from .yadeimport import vector3

LAWS = ("hertz-mindlin", "lee1993")
WALL_AXIS = (0, 0, 1)                      # the coordinate that each wall's plane fixes: x, x, y
WALL_KIND = ("side", "side", "bottom")     # parameter set of each wall
FIRST_PARTICLE = 3                         # body id of the first disc
PLACEHOLDER_YOUNG = 1e8                    # dyn/cm^2; lee1993 overrides kno/kso of every contact
PLACEHOLDER_POISSON = 0.5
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
    driver: object = None
    engines: dict = field(default_factory=dict)


def register_callable(name: str, func) -> str:
    """Put ``func`` into ``__main__`` under a prefixed name and return the PyRunner command that calls it."""
    full = HOOK_PREFIX + name
    setattr(__main__, full, func)
    return f"{full}()"


def materials_for(scene: dict, law: str) -> dict:
    """Young's modulus E (dyn/cm^2), ν, β_n, β_s and μ per pair kind for the YADE materials.

    hertz-mindlin: :func:`reference.mapping.mindlin_materials`; lee1993: placeholder E, ν, zero β (the hook sets
    the real values per contact) and the scene's μ.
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


def add_walls(yade, O, scene: dict, ids: dict) -> tuple:
    """Left, right and bottom walls at their t = 0 positions, moving with the velocity that brought them there
    ((x(0) - x(-dt))/dt, as the leapfrog reference pairs it with the particles' v_{-1/2})."""
    from yade import utils
    pos = ref_walls.positions(scene, 0.0)
    vel = ref_walls.step_velocities(scene, 0.0, scene["run"]["dt"])
    wall_ids = []
    for k, name in enumerate(WALLS):
        centre = [0.0, 0.0, 0.0]
        centre[WALL_AXIS[k]] = float(pos[k][WALL_AXIS[k]])
        centre[1 - WALL_AXIS[k]] = float(pos[k][1 - WALL_AXIS[k]])
        b = utils.wall(tuple(centre), axis=WALL_AXIS[k], sense=0, material=ids[WALL_KIND[k]])
        wid = O.bodies.append(b)
        assert wid == k, "walls must be the first three bodies"
        O.bodies[wid].state.vel = vector3(yade)(float(vel[k][0]), float(vel[k][1]), 0.0)
    return tuple(range(3))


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


class WallDriver:
    """Prescribes sinusoidal walls exactly: after the law of step n, vel = (x(t_{n+1}) - x_n)/dt, so that
    Newton's pos += vel dt puts the wall at x(t_{n+1}) = rest + A sin 2πf t_{n+1} (to round-off, no drift).

    ``iter0`` is O.iter at t = 0 of the driven phase.
    """

    def __init__(self, yade, O, scene: dict, iter0: int = 0):
        self.O, self.Vector3, self.dt, self.iter0 = O, vector3(yade), scene["run"]["dt"], iter0
        rest = ref_walls.rest_positions(scene["box"]["width"])
        self.walls = []
        for k, name in enumerate(WALLS):
            w = scene["walls"][name]
            if w["motion"] == "sine":
                self.walls.append((k, float(rest[k][0]), float(rest[k][1]), float(w["amplitude"][0]),
                                   float(w["amplitude"][1]), 2.0 * math.pi * w["frequency"]))

    def __bool__(self) -> bool:
        return bool(self.walls)

    def __call__(self) -> None:
        t1 = (self.O.iter - self.iter0 + 1) * self.dt
        bodies, dt = self.O.bodies, self.dt
        for k, x0, y0, ax, ay, omega in self.walls:
            st = bodies[k].state
            sine = math.sin(omega * t1)
            p = st.pos
            st.vel = self.Vector3((x0 + ax * sine - p[0]) / dt, (y0 + ay * sine - p[1]) / dt, 0.0)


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
    engines = [w.ForceResetter(label="forceResetter")]
    if law == "lee1993":
        from .lee_hook import LeeHook
        built.hook = LeeHook(yade, O, scene, radius, mass)
        engines.append(w.PyRunner(command=register_callable("lee_pre", built.hook.pre), iterPeriod=1, initRun=True,
                                  label="leePre"))
    engines.append(w.InsertionSortCollider([w.Bo1_Sphere_Aabb(), w.Bo1_Wall_Aabb()], label="collider"))
    engines.append(interaction_loop(yade, ids, mat))
    if law == "lee1993":
        engines.append(w.PyRunner(command=register_callable("lee_fix", built.hook.fix), iterPeriod=1, initRun=True,
                                  label="leeFix"))
    driver = WallDriver(yade, O, scene)
    if driver:
        built.driver = driver
        engines.append(w.PyRunner(command=register_callable("wall_driver", driver), iterPeriod=1, initRun=True,
                                  label="wallDriver"))
    engines.append(w.NewtonIntegrator(damping=0.0, gravity=(0.0, -scene["gravity"], 0.0), label="newton"))
    O.engines = engines
    O.dt = scene["run"]["dt"]
    built.engines = {e.label: e for e in engines}
    return built


FORCE_STAGES = ("forceResetter", "leePre", "collider", "interactionLoop", "leeFix")


def initial_evaluation(built: BuiltScene) -> None:
    """Forces at the initial state x_0, v_{-1/2} without advancing: run the stages up to the law (and the hook)
    once. Afterwards ``O.forces`` holds the forces of step 0 and O.iter is still 0; finish step 0 with
    :func:`first_step`, which reuses them (the reference's first step uses the same forces).
    """
    e, hook = built.engines, built.hook
    # the hook's methods are called directly: calling its PyRunners would count as their run at iteration 0
    for stage in (e["forceResetter"], hook and hook.pre, e["collider"], e["interactionLoop"], hook and hook.fix):
        if stage:
            stage()


def first_step(built: BuiltScene) -> None:
    """Step 0 after :func:`initial_evaluation`: the force stages are switched off for this one step (their
    forces are already in O.forces, and the contact histories already hold this step's increment); the wall
    driver, NewtonIntegrator and the sampler run as in every step."""
    stages = [built.engines[label] for label in FORCE_STAGES if label in built.engines]
    for engine in stages:
        engine.dead = True
    try:
        built.O.run(1, True)
    finally:
        for engine in stages:
            engine.dead = False
