"""YADE's native Hertz–Mindlin law with damping and friction off is exact Hertz at any radius (tier 0).

The mapping (reference/mapping.py) takes its reference pair from the scene's actual discs, so kno equals Lee's
k_n for a disc of any radius at the wall and for a pair of equal discs; δ_max, F_max, the contact time and the
restitution e = 1 are then the analytic Hertz values (shared/notes/verification.md). Before the mapping used the
scene's radii a 1 cm disc ran ~3x too stiff (δ_max 35 % too small): these tests fail on that mapping.
"""
import math

import numpy as np
import pytest

from reference.mapping import mindlin_contact_parameters
from tests.support.impact import explicit_impact_scene, hertz_expectation, impact_dt, impact_observables, undamped
from tests.support.yade_runs import run_in_process

pytestmark = pytest.mark.yade


@pytest.mark.parametrize("a", [0.05, 1.0])
def test_yade_native_wall_impact_is_exact_hertz(yade, tmp_path, a):
    v0, kn = 20.0, 2e6
    m = math.pi * 0.5 * a * a
    dt = impact_dt(m, kn, v0)
    d_max, f_max, t_c = hertz_expectation(m, kn, v0)
    scene = explicit_impact_scene([[1.5 * a, a + 20 * v0 * dt]], [a], [[0.0, -v0]], 3 * a, dt,
                                  int(1.6 * t_c / dt) + 40, undamped("bottom", kn))
    assert mindlin_contact_parameters(scene, "bottom", np.array([a]))["kno"][0] == pytest.approx(kn, rel=1e-9)
    _, s = run_in_process(yade, scene, "hertz-mindlin", tmp_path / "run")
    d, f, t, e = impact_observables(s, a, v0)
    assert d == pytest.approx(d_max, rel=5e-3)
    assert f == pytest.approx(f_max, rel=5e-3)
    assert t == pytest.approx(t_c, rel=5e-3)
    assert e == pytest.approx(1.0, abs=2e-3)


def test_yade_native_pair_impact_is_exact_hertz_for_1cm_discs(yade, tmp_path):
    """Two 1 cm discs head-on at 20 cm/s: the case that ran ~3x too stiff with the mapping from particles.mean."""
    a, v0, kn = 1.0, 20.0, 2e6
    m_e = 0.5 * math.pi * 0.5 * a * a
    dt = impact_dt(m_e, kn, v0)
    d_max, _, t_c = hertz_expectation(m_e, kn, v0)
    pos = [[2 * a, 3 * a], [4 * a + 20 * v0 * dt, 3 * a]]
    scene = explicit_impact_scene(pos, [a, a], [[v0 / 2, 0.0], [-v0 / 2, 0.0]], 7 * a, dt,
                                  int(1.6 * t_c / dt) + 40, undamped("particle", kn))
    _, s = run_in_process(yade, scene, "hertz-mindlin", tmp_path / "run")
    gap = np.linalg.norm(s["snap_pos"][:, 1] - s["snap_pos"][:, 0], axis=1)
    overlap = 2 * a - gap
    dts = s["t"][1] - s["t"][0]
    assert overlap.max() == pytest.approx(d_max, rel=5e-3)
    assert (overlap[:-1] > 0).sum() * dts == pytest.approx(t_c, rel=5e-3)
    rebound = s["snap_vel"][-1, 1, 0] - s["snap_vel"][-1, 0, 0]
    assert rebound / v0 == pytest.approx(1.0, abs=2e-3)
