"""Synthetic run directories written with :class:`reference.outputs.Recorder` (no engine runs), for the
comparison tests: a sheared layer of known slope, and a vibrated bed with known phase profiles."""
from __future__ import annotations

import math

import numpy as np

from reference.outputs import Recorder
from reference.scenes import load_scene

SHEAR_N = 30
SHEAR_RADIUS = np.full(SHEAR_N, 0.05)
SHEAR_X = 0.05 + 0.1 * np.arange(SHEAR_N)  # one layer across the 3 cm box
VIBRATED_N = 40
VIBRATED_RADIUS = np.full(VIBRATED_N, 0.05)
VIBRATED_DT, VIBRATED_F = 5e-5, 20.0


def tilted_layer(theta_deg):
    """Positions (SHEAR_N, 2) of one layer of discs whose surface has slope tan θ (rising to the right)."""
    return np.column_stack((SHEAR_X, 1.0 + math.tan(math.radians(theta_deg)) * (SHEAR_X - 1.5)))


def write_run(path, theta=20.0, noise=0.5, seed=0, steps=20000, every=100, fx=300.0, contacts=50, meta=None):
    """A complete synthetic asym-shear run: θ(t) = theta + white noise; constant wall forces plus noise."""
    scene = load_scene("asym-shear", {"box.n": SHEAR_N, "run.steps": steps, "observables.transient_steps": 0})
    rng = np.random.default_rng(seed)
    rec = Recorder(path, {"engine": "synthetic", "engine_version": "0", "law": "lee1993",
                          "options": scene["options"], "integrator": {"name": "leapfrog"}, "scene": scene,
                          "seed": seed, "steps": steps, "dt": 5e-5, **(meta or {})}, SHEAR_RADIUS)
    rec.start()
    for step in range(0, steps + 1, every):
        pos = tilted_layer(theta + noise * rng.normal())
        wall_pos = np.array([[0.0, -0.2 * step * 5e-5], [3.0, 0.2 * step * 5e-5], [0.0, 0.0]])
        wall_force = np.array([[fx, -50.0], [-fx, 80.0], [0.0, 200.0]]) + rng.normal(0, 3.0, (3, 2))
        rec.sample(step, step * 5e-5, math.nan, wall_pos, wall_force, contacts + int(rng.integers(-2, 3)), 1e-3)
        rec.snapshot(step, pos, np.zeros((SHEAR_N, 2)))  # θ is read from the snapshots
    rec.finish(steps)
    return path


def write_vibrated(path, seed=0, cycles=8, contact_shift=0.0, fs_shift=0.0):
    """c(φ) = (2/N)(60 + 10 cos 2πφ + shift in the downward half), f_s(φ) = −20 − 30 cos 2πφ (+ shift), with
    noise."""
    n = VIBRATED_N
    scene = load_scene("vibrated-bottom", {"box.n": n, "box.width": 4.0, "run.steps": cycles * 1000,
                                           "observables.transient_steps": 1000})
    rng = np.random.default_rng(seed)
    rec = Recorder(path, {"engine": "synthetic", "engine_version": "0", "law": "lee1993", "options": scene["options"],
                          "integrator": {"name": "leapfrog"}, "scene": scene, "seed": seed, "steps": cycles * 1000,
                          "dt": VIBRATED_DT}, VIBRATED_RADIUS)
    rec.start()
    pos = np.column_stack((0.1 + 0.095 * np.arange(n), np.full(n, 0.5)))
    for step in range(0, cycles * 1000 + 1, 25):
        t = step * VIBRATED_DT
        phi = (VIBRATED_F * t) % 1.0
        down = 0.25 < phi < 0.75
        n_c = 60 + 10 * math.cos(2 * math.pi * phi) + (contact_shift if down else 0.0) + rng.normal(0, 1.0)
        fs = -20.0 - 30.0 * math.cos(2 * math.pi * phi) + fs_shift + rng.normal(0, 3.0)
        wall_pos = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 0.19 * math.sin(2 * math.pi * phi)]])
        wall_force = np.array([[50.0, -5.0], [-50.0, fs], [0.0, 300.0]])
        rec.sample(step, t, phi, wall_pos, wall_force, int(round(n_c)), 1e-2)
        if step % 1000 == 0:
            rec.snapshot(step, pos, np.zeros((n, 2)))
    rec.finish(cycles * 1000)
    return str(path)
