"""Packing starts: lattices of monodisperse discs, explicit positions settled or used as given."""
from functools import partial

import numpy as np
import pytest

from compare.observables.order import order_parameters
from reference import packing
from reference.scenes import SceneError, load_scene
from tests.support.cli import run_module

# A settled crystal keeps bond order ψ > 0.95 (perfect lattice: 1; gravity compression and the walls leave it
# above 0.99); the random start of the same discs is polycrystalline, ψ6 ≈ 0.8 (the check can fail, see below).
CRYSTAL = 0.95

cli = partial(run_module, "reference")


@pytest.mark.parametrize("start, order, other", [("hexagonal", "psi6", "psi4"), ("square", "psi4", "psi6")])
def test_pack_command_gives_a_settled_crystal(tmp_path, start, order, other):
    out = tmp_path / "p.npz"
    result = cli("pack", "mono-shear", "--seed", "1", "--set", f"packing.start={start}", "--out", str(out))
    assert result.returncode == 0, result.stderr
    made = packing.load_packing(out)
    psi = order_parameters(made["pos"], made["radius"])
    assert psi[order] > CRYSTAL and psi[other] < 0.5, psi
    assert made["start"] == start and made["settle_steps"] > 0
    assert made["ke_per_particle"] < load_scene("mono-shear")["packing"]["ke_per_particle"]


@pytest.mark.parametrize("start, order", [("hexagonal", "psi6"), ("square", "psi4")])
def test_lattice_in_a_box_that_is_not_a_whole_number_of_diameters(start, order):
    scene = load_scene("mono-shear", {"packing.start": start, "box.width": 3.1})
    radius, pos = packing.lattice(scene, np.random.default_rng(1))
    row = pos[np.isclose(pos[:, 1], pos[:, 1].min())]
    # the bottom row is spread so that it touches both walls: 15 discs, spacing (3.1 - 0.2) / 14
    assert len(row) == 15 and row[:, 0].min() == pytest.approx(0.1) and row[:, 0].max() == pytest.approx(3.0)
    assert np.diff(np.sort(row[:, 0])) == pytest.approx(np.full(14, 2.9 / 14))
    assert packing.contact_free(radius, pos * (1 + 1e-12))
    settled = packing.make_packing(scene, 1)
    assert order_parameters(settled["pos"], settled["radius"])[order] > CRYSTAL


def test_random_start_is_not_a_crystal_so_the_order_check_can_fail():
    made = packing.make_packing(load_scene("mono-shear"), 1)
    assert order_parameters(made["pos"], made["radius"])["psi6"] < CRYSTAL


def test_lattice_jitter_is_drawn_from_the_seed_and_bounded():
    scene = load_scene("mono-shear", {"packing.start": "square", "packing.jitter": 1e-3})
    a, b = (packing.lattice(scene, np.random.default_rng(s))[1] for s in (1, 2))
    exact = packing.lattice(load_scene("mono-shear", {"packing.start": "square"}), np.random.default_rng(1))[1]
    assert 0 < np.abs(a - exact).max() <= 1e-3 and not np.array_equal(a, b)
    with pytest.raises(SceneError, match=r"packing\.jitter"):
        load_scene("mono-shear", {"packing.start": "square", "packing.jitter": 0.01})
    with pytest.raises(SceneError, match=r"packing\.jitter"):
        load_scene("mono-shear", {"packing.jitter": 1e-4})  # random start: jitter means nothing


def test_lattice_needs_monodisperse_discs():
    with pytest.raises(SceneError, match=r"particles\.radii = 'mono'"):
        load_scene("asym-shear", {"packing.start": "hexagonal"})


def explicit_raw(**packing_keys):
    pos = [[0.5, 1.0], [1.0, 1.5], [1.5, 2.0]]
    return {"name": "drop", "box": {"width": 2.0, "n": 3},
            "particles": {"radii": "explicit", "pos": pos, "radius": [0.1, 0.1, 0.1], "mean": 0.1},
            "packing": packing_keys}


def test_explicit_positions_are_settled_unless_the_scene_says_why_not():
    from reference.scenes import resolve
    settled = packing.explicit_packing(resolve(explicit_raw()))
    assert settled["settle_steps"] > 0 and settled["start"] == "explicit"
    assert settled["pos"][:, 1] == pytest.approx([0.1, 0.1, 0.1], abs=1e-3)  # fallen onto the bottom
    given = packing.explicit_packing(resolve(explicit_raw(as_given="the drop is the test")))
    assert np.array_equal(given["pos"], [[0.5, 1.0], [1.0, 1.5], [1.5, 2.0]]) and given["settle_steps"] == 0
    assert given["as_given"] == "the drop is the test"
    with_vel = explicit_raw()
    with_vel["particles"]["vel"] = [[0.0, 0.0]] * 3
    with pytest.raises(SceneError, match=r"packing\.as_given"):
        resolve(with_vel)
    with pytest.raises(SceneError, match=r"packing\.as_given"):
        load_scene("asym-shear", {"packing.as_given": "no reason"})


def test_explicit_positions_with_a_packing_file_are_an_error(tmp_path):
    scene = tmp_path / "drop.toml"
    scene.write_text('name = "drop"\n[box]\nwidth = 2.0\nn = 3\n[particles]\nradii = "explicit"\nmean = 0.1\n'
                     'pos = [[0.5, 1.0], [1.0, 1.5], [1.5, 2.0]]\nradius = [0.1, 0.1, 0.1]\n')
    pk = tmp_path / "p.npz"
    assert cli("pack", str(scene), "--out", str(pk)).returncode == 0
    result = cli("run", str(scene), "--packing", str(pk), "--steps", "100", "--out", str(tmp_path / "r"))
    assert result.returncode == 2 and "cannot be combined with explicit positions" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and not (tmp_path / "r").exists()
