"""One disc onto a wall, or two discs head-on: the scene, undamped contacts, the analytic Hertz values, and
what a run's series says (shared by the reference's and YADE's Hertz tests)."""
from __future__ import annotations

HERTZ_CONTACT_TIME = 2.9432752  # t_c = C δ_max / v0 for F = k δ^1.5 (shared/notes/verification.md)


def hertz_expectation(m_e, k, v0):
    """δ_max (cm), F_max (dyn) and contact time (s) of an undamped Hertz impact at relative speed v0."""
    d = (5 * m_e * v0 ** 2 / (4 * k)) ** 0.4
    return d, k * d ** 1.5, HERTZ_CONTACT_TIME * d / v0


def impact_dt(m_e, kn, v0, per_contact=2000):
    """A time step that resolves the Hertz contact time in ``per_contact`` steps."""
    return hertz_expectation(m_e, kn, v0)[2] / per_contact


def undamped(kind, kn=2e6):
    """Every pair kind without damping or friction (the mapping matches β for each kind), ``kind`` with k_n."""
    return {k: {"kn": kn if k == kind else 2e6, "gn": 0.0, "gs": 0.0, "mu": 0.0}
            for k in ("particle", "side", "bottom")}


def explicit_impact_scene(pos, radius, vel, width, dt, steps, contact):
    """An explicit scene given as such (no settling), without gravity, sampled every step; ``particles.mean``
    left at the schema's default, as in any scene file that lists its discs."""
    from reference.scenes import resolve
    raw = {"name": "impact", "box": {"width": width, "n": len(radius)}, "gravity": 0.0,
           "particles": {"radii": "explicit", "pos": pos, "radius": radius, "vel": vel, "min": min(radius),
                         "max": max(radius)},
           "packing": {"as_given": "an impact starts from the given velocities"},
           "run": {"dt": dt, "steps": steps, "sample_every": 1, "snapshot_every": 1}, "contact": contact}
    return resolve(raw)


def impact_observables(series, a, v0):
    """δ_max (cm), F_max (dyn), contact time (s) and rebound speed / v0 from a one-disc impact run."""
    y = series["snap_pos"][:, 0, 1]
    fy = series["wall_force"][:, 2, 1]
    overlap = a - y
    dt = series["t"][1] - series["t"][0]
    # contact forces exist during the steps whose start positions overlap: sample k holds step k's force
    touching = overlap[:-1] > 0
    t_c = touching.sum() * dt
    rebound = series["snap_vel"][-1, 0, 1] / v0
    return overlap.max(), fy.max(), t_c, rebound
