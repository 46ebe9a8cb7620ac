"""The lee1993 hook's bookkeeping in YADE: the native law adds exactly nothing, and the hook's contacts are
YADE's real contacts at every step, also after the collider has rebuilt its candidate list.

The scene is the tier-1 box (30 discs, a moving sidewall, a plate vibrating at Γ = 1.6: contacts open and close,
and the plate's motion makes the collider run every few tens of steps), stepped here one step at a time.
Each check has a companion that plants the error it is there to catch and sees it caught.
"""
import numpy as np
import pytest

from reference import packing
from reference.scenes import load_scene
from tests.support.scenes import TIER1_BOX
from yade_scenes import build

pytestmark = pytest.mark.yade
STEPS = 600     # measured: the collider runs 15 times and the contact set changes at 151 of the steps


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    path = tmp_path_factory.mktemp("hook") / "box.toml"
    path.write_text(TIER1_BOX)
    scene = load_scene(str(path))
    return scene, packing.make_packing(scene, seed=3)


def started(yade, box) -> build.BuiltScene:
    """The box built for lee1993 in this process, after its step-0 evaluation and step 0."""
    built = build.build(yade, *box, "lee1993")
    build.initial_evaluation(built)
    build.first_step(built)
    return built


def native_law(O) -> tuple[float, float, float, float]:
    """Largest kno, kso, |normalForce| and |shearForce| over YADE's real interactions."""
    rows = [(i.phys.kno, i.phys.kso, i.phys.normalForce.norm(), i.phys.shearForce.norm()) for i in O.interactions]
    assert len(rows) >= 10, "the box must hold contacts"
    return tuple(np.max(rows, axis=0))


def yade_contacts(O) -> np.ndarray:
    """(id1, id2) of YADE's real interactions whose overlap is > 0 (the hook's contacts), sorted, (K, 2)."""
    ids = [(i.id1, i.id2) for i in O.interactions if i.geom.penetrationDepth > 0.0]
    return np.array(sorted(ids), np.int64).reshape(-1, 2)


def hook_contacts(hook) -> np.ndarray:
    """The hook's contacts of the last step, sorted like :func:`yade_contacts`, (K, 2)."""
    ids = hook.contacts()
    return ids[np.lexsort((ids[:, 1], ids[:, 0]))]


def mismatches(built, steps: int) -> tuple[int, int, int]:
    """Steps whose contact sets differ between YADE and the hook, the collider's runs, and the steps at which
    the contact set changed, over ``steps`` steps."""
    O, action = built.O, built.engines["collider"].numAction
    bad = changed = 0
    previous = None
    for _ in range(steps):
        O.step()
        ours, theirs = hook_contacts(built.hook), yade_contacts(O)
        bad += not np.array_equal(ours, theirs)
        changed += previous is not None and not np.array_equal(previous, theirs)
        previous = theirs
    return bad, built.engines["collider"].numAction - action, changed


def test_native_law_adds_exactly_zero(yade, box):
    built = started(yade, box)
    built.O.run(200, True)
    assert native_law(built.O) == (0.0, 0.0, 0.0, 0.0)


def test_native_law_check_sees_a_stiffness_that_does_not_vanish(yade, box, monkeypatch):
    """E = 1e-150 instead of the smallest double: tiny but not underflowing, so the Ip2's kno and kso and the
    law's forces are ~1e-150 of the real ones and not zero; the check above sees each of them."""
    monkeypatch.setattr(build, "PLACEHOLDER_YOUNG", 1e-150)
    built = started(yade, box)
    built.O.run(200, True)
    assert all(value > 0.0 for value in native_law(built.O))


def test_hook_contacts_are_yade_contacts_at_every_step(yade, box):
    built = started(yade, box)
    bad, collider_runs, changed = mismatches(built, STEPS)
    assert bad == 0
    assert collider_runs >= 5 and changed >= 50, "the check needs collider runs and contacts that open and close"


def test_contact_check_sees_a_candidate_list_never_read_again(yade, box):
    """The same check with the candidates frozen after step 0 (the collider's later lists ignored) fails."""
    built = started(yade, box)
    built.hook.read_candidates = lambda: None
    bad, _, _ = mismatches(built, STEPS)
    assert bad > 0
