"""The vectorised reference step against a contact-by-contact evaluation, bit for bit.

The step evaluates the law once on the candidates of a flat list (pairs, then walls): on all of them, giving
those that do not touch exact zeros, or, when few touch, on the touching ones only; it scatters all forces with
one ``bincount``. Both ways are tested, the choice forced through ``forces.COMPACT_BELOW``. The oracle here takes
the touching contacts only, calls the same law on them, and sums each disc's forces one contact at a time in the
order of the contact list (its pairs as i, its pairs as j, its walls): the results must be equal to the last bit,
because each contact's arithmetic is the same and adding exact zeros leaves a sum as it is. Exact equality is the
tolerance: the series of runs must not change when the step is rewritten.
"""
import numpy as np
import pytest

from reference import forces, walls
from reference.engine import Simulation
from reference.integrators import taylor_predict
from reference.packing import rows_packing
from reference.scenes import load_scene

SMALL = {"box.n": 60, "box.width": 1.5, "walls.left.velocity": [0.0, -5.0], "walls.right.velocity": [0.0, 5.0],
         "run.sample_every": 10, "run.snapshot_every": 100}


def sheared_batch(law: str) -> Simulation:
    """Two boxes of 60 and 45 discs with different particle and wall friction, settled, then sheared 200 steps
    (contacts with shear history, some candidates apart)."""
    scenes, parts = [], []
    for n, over in ((60, {}), (45, {"contact.particle.mu": 0.3, "contact.side.mu": 2.0})):
        scene = load_scene("asym-shear", {**SMALL, "box.n": n, **over})
        scenes.append(scene)
        parts.append(rows_packing(scene, 4, 1500))
    sim = Simulation(scenes, np.concatenate([p["radius"] for p in parts]), np.concatenate([p["pos"] for p in parts]),
                     np.concatenate([p["vel"] for p in parts]), law, "leapfrog", np.repeat([0, 1], [60, 45]))
    sim.advance(200)
    return sim


def contact_by_contact(field, pos, vel, wall_pos, wall_vel, histories):
    """Force (N, 2) and wall force (B, 3, 2), each a running sum over the touching contacts in list order, and
    the new pair and wall histories."""
    nl, n_h = field.neighbours, len(field.history_shape)
    i, j = nl.i, nl.j
    r = pos[i] - pos[j]
    dist = np.sqrt(r[:, 0] * r[:, 0] + r[:, 1] * r[:, 1])
    pair = np.flatnonzero(field.radius[i] + field.radius[j] - dist > 0)
    disc, wall = field.discs_near_walls(nl.pos_at_build)
    axis, system = walls.AXIS[wall], field.system[disc]
    gap = (pos[disc, axis] - wall_pos[system, wall, axis]) * walls.NORMALS[wall, axis]
    at_wall = np.flatnonzero(field.radius[disc] - gap > 0)
    ci, cj, cd, cw = i[pair], j[pair], disc[at_wall], wall[at_wall]
    ov = np.concatenate((field.radius[ci] + field.radius[cj] - dist[pair], field.radius[cd] - gap[at_wall]))
    n = np.concatenate((r[pair] / dist[pair, None], walls.NORMALS[cw]))
    v = np.concatenate((vel[ci] - vel[cj], vel[cd] - wall_vel[field.system[cd], cw]))
    mi, mj = field.mass[ci], field.mass[cj]
    m_e = np.concatenate((mi * mj / (mi + mj), field.mass[cd]))
    pair_p = field.pair_parameters(ci, cj)
    params = {k: np.concatenate((np.broadcast_to(p, len(ci)), field.wall_params[k][cd, cw])) for k, p in pair_p.items()}
    history = np.concatenate((histories.pair[pair], histories.wall[cd, cw]))
    extra = {"n": n} if n_h else {}
    fn, fs, new = field.law(ov, v[:, 0] * n[:, 0] + v[:, 1] * n[:, 1], v[:, 0] * n[:, 1] - v[:, 1] * n[:, 0], m_e,
                            history, params, field.dt, **field.law_options, **extra)
    f = np.column_stack((fn * n[:, 0] + fs * n[:, 1], fn * n[:, 1] - fs * n[:, 0]))
    force, wall_force = np.zeros((field.n, 2)), np.zeros((field.n_systems, 3, 2))
    contacts = len(ci)
    for k, d in enumerate(ci):
        force[d] += f[k]
    for k, d in enumerate(cj):
        force[d] -= f[k]
    for k, (d, w) in enumerate(zip(cd, cw)):
        force[d] += f[contacts + k]
        wall_force[field.system[d], w] += f[contacts + k]
    pair_history, wall_history = np.zeros_like(histories.pair), np.zeros_like(histories.wall)
    pair_history[pair], wall_history[cd, cw] = new[:contacts], new[contacts:]
    return force, wall_force, np.bincount(field.system[ci], minlength=field.n_systems), pair_history, wall_history


@pytest.mark.parametrize("compact_below", [0.0, 1.01], ids=["all-candidates", "touching-only"])
@pytest.mark.parametrize("law", ["lee1993", "hertz-mindlin"])
def test_the_flat_step_equals_the_contact_by_contact_sum_bit_for_bit(law, compact_below, monkeypatch):
    sim = sheared_batch(law)
    monkeypatch.setattr(forces, "COMPACT_BELOW", compact_below)
    field, t = sim.field, sim.t
    pos, vel = sim.integrator.pos, sim.integrator.vel
    ev = sim.evaluate_at(pos, vel, t)
    force, wall_force, n_contacts, pair_history, wall_history = contact_by_contact(
        field, pos, vel, field.wall_positions(t), field.wall_velocities(t), sim.histories)
    touching_pairs = int(n_contacts.sum())
    assert 0 < touching_pairs < len(field.neighbours.i)  # some candidates are apart: the zeros are exercised
    assert np.count_nonzero(wall_force) > 4 and np.count_nonzero(sim.histories.wall) > 0
    assert np.array_equal(ev.force, force)
    assert np.array_equal(ev.wall_force, wall_force)
    assert np.array_equal(ev.n_contacts, n_contacts)
    assert np.array_equal(ev.histories.pair, pair_history) and np.array_equal(ev.histories.wall, wall_history)


def test_max_overlap_ratio_is_that_of_the_touching_contacts_of_each_system():
    """System 0 as it is (its largest overlap is between discs), system 1 pushed 0.3 radii into the bottom wall
    (its largest overlap is at the wall), so that leaving out either kind of contact is seen."""
    sim = sheared_batch("lee1993")
    field, a = sim.field, sim.field.radius
    pos = sim.integrator.pos.copy()
    pos[field.system == 1, 1] -= 0.3 * a[field.system == 1]
    ev = sim.evaluate_at(pos, sim.integrator.vel, sim.t)
    i, j = field.neighbours.i, field.neighbours.j
    r = pos[i] - pos[j]
    pair_ratio = (a[i] + a[j] - np.sqrt(r[:, 0] ** 2 + r[:, 1] ** 2)) / np.minimum(a[i], a[j])
    width = np.array([s["box"]["width"] for s in field.scenes])[field.system]
    gaps = np.column_stack((pos[:, 0], width - pos[:, 0], pos[:, 1]))  # left, right, bottom (at rest at y = 0)
    wall_ratio = ((a[:, None] - gaps) / a[:, None]).max(axis=1)
    pairs = [pair_ratio[field.system[i] == b].max() for b in range(2)]
    at_walls = [wall_ratio[field.system == b].max() for b in range(2)]
    assert pairs[0] > at_walls[0] > 0 and at_walls[1] > pairs[1] > 0
    assert np.array_equal(ev.max_overlap_ratio, np.maximum(pairs, at_walls))


def test_the_wavefront_predictor_makes_the_sequential_sums():
    """taylor_predict adds whole wavefronts at once; the sums must be those of the 15 additions in order."""
    rng = np.random.default_rng(2)
    r = rng.normal(size=(6, 50, 2)) * np.logspace(0, -15, 6)[:, None, None]  # scaled derivatives shrink with k
    sequential = r.copy()
    for k in range(5):
        for j in range(4, k - 1, -1):
            sequential[j] = sequential[j] + sequential[j + 1]
    assert np.array_equal(taylor_predict(r), sequential)
