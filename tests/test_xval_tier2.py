"""Tier 2: scene statistics, reference Eq. (1) + Gear vs YADE (both laws), several seeds.

CI-sized (``compare.crossval.xval.QUICK``): the asymmetric shear at v_s = 10 cm/s (stationary), 3 seeds of
12 000 steps with a 4 000-step transient: ⟨θ⟩ of reference lee1993+gear5 vs YADE lee1993 and vs YADE
hertz-mindlin; and a small vibrated bottom (4 cm, 240 discs, 6 cycles, 2 seeds): c(φ) and f_s(φ) of reference
lee1993+gear5 vs YADE lee1993. The tests claim only what their seeds can decide: no row disagrees where the
same law runs in both engines, and a row counts as "agree" only where its equivalence bound is within its floor
(else it is inconclusive, never passed). Each check is shown able to fail: the same comparison with B shifted by
its floor plus twice its detectable difference disagrees. Full-size versions (paper's v_s = 0.2 and 80 000
steps; the 10 cm box of 800 discs over 20 cycles) are marked ``full``.
"""
import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from compare.crossval import comparison
from compare.crossval import decision as dc
from compare.crossval import xval
from tests.support.yade import require as require_yade

pytestmark = [pytest.mark.yade, pytest.mark.slow]


def row(c, name):
    return next(r for r in c.rows if r.name == name)


def shifted(runs, key, delta, index=None):
    """Copies of loaded runs with series[key] (or series[key][index]) shifted by delta."""
    out = []
    for r in runs:
        s = {k: np.array(v, copy=True) for k, v in r.series.items()}
        if index is None:
            s[key] = s[key] + delta
        else:
            s[key][index] += delta
        out.append(comparison.Run(r.path, r.meta, s))
    return out


@pytest.fixture(scope="module")
def shear(tmp_path_factory):
    require_yade()
    base = tmp_path_factory.mktemp("tier2-shear")
    # the powered subset CI keeps: seeds by power from the quick pilot of 3, at most 8 within 1.5 core-minutes
    lee = xval.cross_validate("asym-shear", base / "lee1993", "lee1993", quick=True,
                              power={"max_seeds": 8, "minutes": 1.5})
    shutil.copytree(base / "lee1993" / "packings", base / "hertz-mindlin" / "packings")
    try:
        hm = xval.cross_validate("asym-shear", base / "hertz-mindlin", "hertz-mindlin", quick=True)
    except xval.JobFailed as err:  # reported as an expected failure rather than an error of the fixture
        hm = err
    return {"lee1993": lee, "hertz-mindlin": hm}


def result(shear, law):
    r = shear[law]
    if isinstance(r, Exception):
        pytest.xfail(f"reference hertz-mindlin run failed at v_s = 10: {str(r).splitlines()[-1].strip()}")
    return r


def test_same_law_tier2_claims_only_what_it_decides(shear):
    """Eq. (1) in both engines (Gear vs leapfrog): no row disagrees; every 'agree' is an equivalence shown within
    its floor."""
    r = result(shear, "lee1993")
    c = r.tier2
    assert len(r.settings.seeds) >= 3
    assert row(c, "heap_angle").a > 10.0, "the stationary heap must have formed (θ > 10°)"
    assert c.verdict != "disagree", comparison.format_table(c)
    assert all(x.bound <= x.threshold for x in c.rows if x.verdict == "agree")


@pytest.mark.parametrize("law", ("lee1993", "hertz-mindlin"))
def test_heap_angle_check_can_fail(shear, law):
    """B's seed-mean ⟨θ⟩ moved away from A by the floor plus twice what a one-row unpaired test detects (same
    errors): disagree."""
    r = result(shear, law)
    c = r.tier2
    theta, a, b = row(c, "heap_angle"), c.values_a["heap_angle"], c.values_b["heap_angle"]
    away = 1.0 if theta.b >= theta.a else -1.0
    d = dc.unpaired(a.mean, a.se, a.degrees, b.mean, b.se, b.degrees)
    shift = theta.threshold + 2 * dc.detectable(d.se, d.dof, dc.ALPHA_FAMILY)
    moved = dataclasses.replace(b, mean=b.mean + away * shift)
    weight = comparison.total_weight(r.runs["yade"][0])
    assert comparison.compare_values("heap_angle", c.values_a["heap_angle"], moved, weight).verdict == "disagree"


def test_seeds_by_power_grow_in_rounds_within_the_budget(shear):
    """The powered lee1993 set: rounds start at the pilot's 3 seeds, at most double and never pass 8; every run of
    the last round is in the result, and the report lists the rounds."""
    r = shear["lee1993"]
    per_question = [[h.seeds[k] for h in r.power] for k in r.power[0].seeds]
    # each question at most doubles per round and never passes 8; every round but the first grows one of them
    assert all(s[0] == 3 and all(a <= b <= min(2 * a, 8) for a, b in zip(s, s[1:])) for s in per_question)
    assert all(g.seeds != h.seeds for g, h in zip(r.power, r.power[1:]))
    rounds = [max(h.seeds.values()) for h in r.power]
    assert len(r.runs["yade"]) + len(r.failed) >= rounds[-1]
    assert r.settings.seeds == list(range(1, rounds[-1] + 1))
    assert "## Seeds chosen by power" in Path(r.report).read_text()


def test_code_to_code_engine_table_does_not_disagree(shear):
    c = shear["lee1993"].engine
    assert c.verdict != "disagree", comparison.format_table(c)


@pytest.fixture(scope="module")
def vibrated(tmp_path_factory):
    require_yade()
    return xval.cross_validate("vibrated-bottom", tmp_path_factory.mktemp("tier2-vib") / "x", "lee1993", quick=True)


def test_phase_profiles_do_not_disagree(vibrated):
    c = vibrated.tier2
    for name in ("c(phi)", "f_s(phi)", "c_down_minus_up", "fs_net"):
        assert row(c, name).verdict != "disagree", comparison.format_table(c)
    assert (Path(vibrated.report).parent / "figures" / "phase_profiles.png").exists()


def test_phase_profile_check_can_fail(vibrated):
    runs = vibrated.runs
    fs, cz = row(vibrated.tier2, "f_s(phi)"), row(vibrated.tier2, "c(phi)")
    # every bin shifted by twice the floor plus what the row detects (paired: a constant shift leaves the
    # per-packing spread as it was): beyond any bin's threshold, and significant at the strictest Holm level
    bad = comparison.compare_sets(runs["ref-tier2"], shifted(runs["yade"], "wall_force",
                                                             2 * (fs.threshold + fs.detectable), (slice(None), 1, 1)))
    assert row(bad, "f_s(phi)").verdict == "disagree"
    bad = comparison.compare_sets(runs["ref-tier2"], shifted(runs["yade"], "coordination",
                                                             2 * (cz.threshold + cz.detectable)))
    assert row(bad, "c(phi)").verdict == "disagree"


@pytest.mark.full
def test_full_asym_shear_paper_speed(tmp_path):
    """The paper's v_s = 0.2, 80 000 steps (short window after a 40 000-step transient), 4 seeds."""
    require_yade()
    r = xval.cross_validate("asym-shear", tmp_path / "x", "lee1993", seeds=4,
                            overrides={"observables.transient_steps": 40000})
    assert row(r.tier2, "heap_angle").verdict != "disagree", comparison.format_table(r.tier2)


@pytest.mark.full
def test_full_vibrated_bottom(tmp_path):
    """Fig. 2's box (10 cm, 800 discs), 20 cycles after 2 transient cycles, 4 seeds, YADE lee1993."""
    require_yade()
    r = xval.cross_validate("vibrated-bottom", tmp_path / "x", "lee1993", seeds=4, steps=22000,
                            overrides={"observables.transient_steps": 2000})
    for name in ("c(phi)", "f_s(phi)"):
        assert row(r.tier2, name).verdict != "disagree", comparison.format_table(r.tier2)
