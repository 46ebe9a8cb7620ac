"""Set-up is bounded: the Hertz–Mindlin mapping (reference/mapping.py) of undamped, very stiff or overdamped
contacts ends within a fixed number of right-hand-side evaluations, with β = 0 or a one-line reason, and keeps
its values for ordinary contacts.

Work is counted in evaluations of the impact ODE's right-hand side, not in seconds (the machine is shared):
the presets' mapping takes about 9,000 per contact set (measured), so a budget of 100,000 for a whole scene is
ample for the bounded mapping and stops an unbounded one (hours) at once.
"""
import subprocess
import sys
from pathlib import Path

import pytest

import reference.impact as impact_module
from reference import mapping
from reference.impact import ImpactNotEnded, lee_force, restitution
from reference.mapping import ZETA_STICK, MappingError, damping_number, mean_pair, mindlin_materials
from reference.scenes import load_scene

REPO = Path(__file__).resolve().parents[1]
PYTHON = "/usr/bin/python3" if Path("/usr/bin/python3").exists() else sys.executable
BUDGET = 100_000
KINDS = ("particle", "side", "bottom")


class OverBudget(Exception):
    """Not a ValueError, so that no caller of the integration can take it for a refusal."""


@pytest.fixture
def evaluations(monkeypatch):
    """A one-element list counting the right-hand sides that every impact integration evaluates; past BUDGET the
    integration raises OverBudget. The mapping's cache is emptied before and after."""
    count = [0]
    real = impact_module.solve_ivp

    def counted(fun, *args, **kwargs):
        def rhs(t, y):
            count[0] += 1
            if count[0] > BUDGET:
                raise OverBudget(f"more than {BUDGET} right-hand-side evaluations")
            return fun(t, y)
        return real(rhs, *args, **kwargs)

    monkeypatch.setattr(impact_module, "solve_ivp", counted)
    mapping.matched_betan.cache_clear()
    yield count
    mapping.matched_betan.cache_clear()


def every_kind(**values) -> dict:
    """Overrides setting each contact set's parameters (``kn=1e11`` -> contact.particle.kn = 1e11, ...)."""
    return {f"contact.{kind}.{key}": value for kind in KINDS for key, value in values.items()}


@pytest.mark.parametrize("kn, dt", [(1e6, 5e-5), (1e11, 5e-7), (1e12, 1e-7)])
def test_undamped_contacts_map_to_beta_zero_without_integrating(evaluations, kn, dt):
    """γ_n = 0: both laws are conservative, e = 1, so β = 0 exactly, with no impact integrated. (A short run:
    the preset's 6 cm of travel at dt = 1e-7 would be 3e8 steps, refused by the memory check on a loaded
    machine; the mapping does not depend on the length.)"""
    scene = load_scene("asym-shear", {**every_kind(kn=kn, gn=0.0), "run.dt": dt, "run.steps": 1000})
    mat = mindlin_materials(scene)
    assert mat["betan"] == {kind: 0.0 for kind in KINDS}
    assert evaluations[0] == 0


def test_overdamped_literal_contact_is_refused_without_integrating(evaluations):
    """ζ = γ_n t_s ≥ ZETA_STICK with attraction allowed: the overlap never returns to 0, so no β exists; the
    error names the parameter and what to change."""
    scene = load_scene("asym-shear", {"contact.particle.gn": 1e4})
    with pytest.raises(MappingError) as err:
        mindlin_materials(scene)
    message = str(err.value)
    assert message.startswith("contact.particle.gn = 10000") and "lower gn below" in message
    assert "options.normal = 'clamped'" in message and "\n" not in message
    assert evaluations[0] == 0


def test_sticking_threshold_is_where_the_literal_impact_stops_separating():
    """ZETA_STICK from both sides, 1 % off: below it the impact separates (a small e > 0); above it the overlap
    still creeps after the evaluation bound."""
    scene = load_scene("asym-shear")
    m_e, kn = mean_pair(scene, "particle")
    gn_at_threshold = ZETA_STICK / damping_number(kn, 1.0, m_e)
    e = restitution(lee_force(kn, 0.99 * gn_at_threshold, m_e), m_e, mapping.V_REF, end="overlap")
    assert 0.0 < e < 0.05
    with pytest.raises(ImpactNotEnded):
        restitution(lee_force(kn, 1.01 * gn_at_threshold, m_e), m_e, mapping.V_REF, end="overlap")


def test_damping_beyond_the_beta_range_is_refused_within_the_budget(evaluations):
    """Just below the sticking threshold Lee's e (3e-4) is below Mindlin's at the largest β searched."""
    scene = load_scene("asym-shear", {"contact.particle.gn": 3580.0})
    with pytest.raises(MappingError, match=r"^contact\.particle\.gn = 3580 .* strongest Hertz-Mindlin damping"):
        mindlin_materials(scene)
    assert 0 < evaluations[0] <= BUDGET


# β of the mapping before it was bounded (the same integration and root search, so bit-identical on this
# platform); 1e-9 relative leaves room for round-off in another build of the libraries only: brentq's own
# resolution, xtol = 1e-8, is far coarser, so a changed computation would show.
BEFORE = {
    ("literal", 1e3): {"particle": 0.1999499355426316, "side": 0.08961582625632973},
    ("clamped", 1e3): {"particle": 0.16066287610217203, "side": 0.07973952443832658},
    ("literal", 3e3): {"particle": 1.5098438729577885, "side": 0.08961582625632973},
    ("clamped", 1e4): {"particle": 1.9975093445015988, "side": 0.07973952443832658},
}


@pytest.mark.parametrize("normal, gn", list(BEFORE))
def test_damped_contacts_keep_their_beta(evaluations, normal, gn):
    scene = load_scene("asym-shear", {"options.normal": normal, "contact.particle.gn": gn})
    mat = mindlin_materials(scene)
    for kind, beta in BEFORE[(normal, gn)].items():
        assert mat["betan"][kind] == pytest.approx(beta, rel=1e-9, abs=0.0), kind
    assert mat["betan"]["bottom"] == mat["betan"]["side"]     # the same parameters as the sides
    assert 0 < evaluations[0] <= BUDGET


def test_script_command_refuses_an_overdamped_contact_at_once(tmp_path):
    """End to end: one line naming the parameter, exit 2, nothing written; the timeout only catches a hang."""
    out = tmp_path / "s.py"
    r = subprocess.run([PYTHON, "-m", "yade_scenes", "script", "asym-shear", "--law", "hertz-mindlin", "--set",
                        "contact.particle.gn=1e4", "--out", str(out)], cwd=REPO, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("error: law hertz-mindlin: contact.particle.gn = 10000")
    assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()
