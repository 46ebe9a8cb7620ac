"""Tolerances of the cross-validation checks, each number with its derivation.

How the rules and floors came to be (earlier rules and floors, the measurements that changed them):
compare/crossval/HISTORY.md.

Two kinds of check.

**Statistical observables (tier 2 and ``compare runs``).** A difference d = A − B with its standard error se_c
and ν degrees of freedom — per packing when both sides ran the same packings (paired: se_c = s_d/√n, ν = n − 1),
else from the two sides' seed means or a single run's block error (Welch–Satterthwaite ν) — is decided by the
one rule of :mod:`compare.crossval.decision`, across the rows of its table:

* **agree**: the equivalence test (TOST) shows |Δ| < floor at α = 5 %: |d| + t_{0.95,ν} se_c < floor.
  Operating characteristic: a true |Δ| of one floor is called "agree" at most 5 % of the time (measured:
  tests/test_decision.py, tests/test_xval_power.py); a table agrees when all its rows do (intersection–union:
  the same 5 % for the table, whatever its row count).
* **disagree**: the t-test of Δ = 0 rejects at the level Holm's rule gives the row within its table (1 %
  family-wise), and |d| > floor. Operating characteristic: a table of identical physics (every Δ = 0) says
  "DISAGREE" at most 1 % of the time, whatever its row count (measured in the same tests).
* **inconclusive** otherwise, with the |Δ| the row could have detected (80 % power at the strictest Holm level);
  a row whose error is unreliable (a window shorter than 50 τ_int, fewer than 8 blocks, a single seed without a
  usable own error) is never decided, because its se_c may be far too small.

``floor``: the physical threshold, the size of difference that matters for the paper's claims. Differences below
it are never "disagree" (with many samples, engine differences far below any physical relevance become
significant), and "agree" means the difference is shown to be below it. A profile (20 phase bins, 12 height
bins) is one row: it agrees when every bin does, and its "disagree" p-value is Bonferroni's over its bins.

Per observable (numbers below):

* ⟨θ⟩ (:data:`HEAP_ANGLE`): floor 2°. θ ≈ 20–30° in the sheared heaps; the paper reads θ from its Fig. 1a/1c
  configurations to about ±2° and its claims (θ rises from ~0 to 20–30° when μ_pw > 1; the native law's plateau
  is ~5° lower) are all ≥ 5°. At v_s = 0.2 the per-seed spread of ⟨θ⟩ is about 3°, so agreeing at 2° needs
  t_{0.95} se_c below 2° less |d|: se_c ≲ 0.6° at d = 0, ~50 seeds per engine unpaired (fewer when paired, as the
  per-packing difference spreads less); at v_s = 10 the spread is smaller.
* mean coordination Z (:data:`COORDINATION`): floor 0.1 contacts per particle. Z ≈ 3.5–4 in these packings; the
  known engine differences (leapfrog vs Gear and the O(dθ²) shear rotation) change only contacts whose overlap is
  within round-off of zero (< 1e-3 of Z), whereas the law options (clamped vs literal normal force, truncated
  shear) shift Z by up to ~0.1 (attraction keeps near-zero overlaps closed longer).
* mean wall forces (:data:`WALL_FORCE`), relative to the total weight W = Σ m g: floor 0.1 W. The vertical wall
  forces sum to W on time average (momentum balance over a stationary window), so what a user reads from them is
  how W is split among the walls and how hard the moving walls drag: in the sheared heaps the loads are 0.2–1.7 W
  (asym-shear at v_s = 10, reference Eq. (1): F_left_y = −0.8 W, F_bottom_y = 1.7 W, F_right_x = −0.2 W), and a
  shift of a tenth of W in that split is the smallest a user acts on (it moves a load of 0.2–1.7 W by 6–50 %).
* phase profiles c(φ) per bin (:data:`COORDINATION_PROFILE`): floor 0.15 (1.5× the mean's: a bin holds 1/20
  of a cycle).
* f_s(φ) per bin (:data:`SHEAR_FORCE_PROFILE`): floor 0.1 W. What f_s(φ) is read for (Fig. 2) is
  whether the walls' shear is net downward, the mechanism of heaping: its cycle mean (fs_net) was −0.12 W in
  vibrated-bottom (heaps) and −0.015 W in vibrated-box (no heap) (240 discs, W = 3650 dyn, reference Eq. (1),
  3 seeds, 12 cycles: −444 and −56 dyn), so heaping and no heaping differ by ~0.1 W, and a bin resolved to
  0.1 W tells them apart (the paper's swing over a cycle is ~0.5 W: 0.1 W is a fifth of it). The right-wall
  force is a train of impacts, so one bin of a few cycles fluctuates by ~0.2 W (measured: 240 discs, 5 cycles,
  2 seeds: per-bin se 0.16–0.24 W) and deciding it needs tens of cycles × seeds.
* cycle summaries: c_down − c_up (:data:`CONTRAST`, floor 0.1 as the mean coordination's); f_s net and its
  cosine coefficient (:data:`SHEAR_SUMMARY`, floor 0.05 W: half the heaping/no-heaping difference of fs_net
  above, so an "agree" excludes a difference that would turn one into the other).
* bulk observables (:mod:`compare.observables.bulk`): kinetic energy per disc (:data:`KINETIC_ENERGY`, floor
  10 % of the larger mean: the energy of a sheared or vibrated layer is set by the drive, and a 10 % change is the
  effect of a 5 % change of the drive speed), centre-of-mass height (:data:`COM_HEIGHT`, floor 0.02 cm = 0.1
  mean diameters: the dilation of a sheared layer is ~0.5 diameter), packing fraction per height bin
  (:data:`PACKING_PROFILE`, floor 0.02: the difference between random close and loose
  packing of discs is ~0.05).

**Trajectories (tier 1).** Same packing, same law, both engines leapfrog. Over a short horizon (H = 1000 steps
of dt = 5e-5 s, :data:`TRAJECTORY_HORIZON`) max_t,i |x_A − x_B| <= :data:`POSITION` and max_t,w |F_A − F_B| <=
:data:`TRAJECTORY_FORCE` · W. Derivation from the known differences (notes/yade-2023.02a.md §0, §1.1, §6):

* leapfrog vs leapfrog: the same scheme and step order (v += dt a(x_n, v_{n−1/2}); x += dt v; wall velocity
  (x_w(t_n) − x_w(t_{n−1}))/dt), so no truncation-error difference at all;
* float summation order of the force sums: ~1e-16 relative per step;
* YADE's first-order shear rotation (ScGeom::rotate): per step ~dθ²/2 with dθ = |v_t| dt / (a_i + a_j) <=
  (10 cm/s · 5e-5 s)/0.2 = 2.5e-3, i.e. <= 3e-6 of the shear force. This bound is the ε_e below; neither law
  shows it: lee1993's hook computes Eq. (1) itself, YADE's native law adding zero force (yade_scenes/lee_hook.py),
  and the reference's hertz-mindlin applies the same turn to the same 2-D shear force as the native law
  (reference/laws.py), so only round-off remains (at full size <= 3e-15 W in wall force after 10 steps,
  compare/reproduction/TIER1.md);
* the hook's first-step correction: new contacts recomputed exactly, so only round-off remains.
So the engines' forces differ by ε_e ≲ 3e-6 (relative) per step, while a 1 % change of k_n, k_s, γ_n, μ_pw or
the plate amplitude changes the affected forces by ε_p = 1e-2. Trajectory differences grow with time (granular
collisions are chaotic; we measured an e-folding time of ~140 steps in the tier-1 box), but in the linear
regime they scale with ε, so a 1 % change gives differences ε_p/ε_e ≈ 3e3 times larger than the engines'.
The tolerance is put at the geometric mean, sqrt(ε_e/ε_p) ≈ 1/60 of the 1 %-change signal D_1%: measured in the
tier-1 box (30 discs, W = 1.2, right wall up at 2 cm/s, plate A = 0.1 cm at 20 Hz) at H = 1000 steps, the
smallest signal over the five parameters and both laws is D_1% = 4e-3 cm in position and 0.24 W in wall force,
giving POSITION = 1e-4 cm (1e-3 of the mean radius) and TRAJECTORY_FORCE = 5e-3 W. The observed YADE–reference
differences are 8.3e-13 cm (hertz-mindlin) and 1.1e-13 cm (lee1993), and 6e-6 W in the step-0 sample, <= 2e-10 W
after it. Beyond ~1500 steps the chaotic growth brings even the engines' differences to the 1 % level, hence the
horizon; the full-run divergence is reported, not checked.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerance:
    """The physical threshold (``floor``) of one observable, which :mod:`compare.crossval.decision` tests against.

    floor in ``unit``; with ``scale`` = 'weight' a fraction of the total weight Σ m g of the discs, with 'mean' a
    fraction of the larger |mean| of the two sides, None absolute.
    """

    name: str
    unit: str
    floor: float
    scale: str | None = None

    def threshold(self, weight: float | None = None, magnitude: float | None = None) -> float:
        """The floor in the observable's units."""
        if self.scale == "weight":
            if weight is None or not math.isfinite(weight):
                raise ValueError(f"tolerance {self.name} needs the total weight")
            return self.floor * weight
        if self.scale == "mean":
            if magnitude is None or not math.isfinite(magnitude):
                raise ValueError(f"tolerance {self.name} needs the magnitude of the means")
            return self.floor * magnitude
        return self.floor


HEAP_ANGLE = Tolerance("heap angle", "deg", 2.0)
COORDINATION = Tolerance("coordination", "contacts/particle", 0.1)
WALL_FORCE = Tolerance("wall force", "dyn", 0.10, "weight")
COORDINATION_PROFILE = Tolerance("c(phi) per bin", "contacts/particle", 0.15)
SHEAR_FORCE_PROFILE = Tolerance("f_s(phi) per bin", "dyn", 0.10, "weight")
CONTRAST = Tolerance("c_down - c_up", "contacts/particle", 0.1)
SHEAR_SUMMARY = Tolerance("f_s summary", "dyn", 0.05, "weight")
KINETIC_ENERGY = Tolerance("kinetic energy per disc", "erg", 0.10, "mean")
COM_HEIGHT = Tolerance("centre-of-mass height", "cm", 0.02)
PACKING_PROFILE = Tolerance("packing fraction per height bin", "1", 0.02)


# -- tier 1 ---------------------------------------------------------------------------------------------
# At full size (compare/crossval/tier1.py, compare/reproduction/TIER1.md) the 30-disc derivation carries over: the
# engines are identical where the scheme is (both turn the shear force alike, see the module docstring), so what
# remains is round-off, amplified as each scene amplifies any difference. ε_e = 3e-6 stays the bound the
# tolerances are derived from: what the derivation allows per step, not what is observed. Each scene's horizon is
# chaotic_horizon of its measured growth of a 1e-12 cm displacement of one disc, and its tolerance
# geometric_tolerance of its own 1 % k_n signal, never looser than the box's (compare/crossval/tier1.py). The
# vibrated divergences before the engines turned alike, and the measurements of their removal: TIER1.md and
# compare/crossval/HISTORY.md.
ENGINE_FORCE_EPSILON = 3e-6     # relative per-step force difference of the engines (bound, see above)
PARAMETER_EPSILON = 1e-2        # a 1 % parameter change
TRAJECTORY_HORIZON = 1000       # steps compared (dt = 5e-5 s: 0.05 s, one plate cycle at 20 Hz)
SIGNAL_POSITION = 4e-3          # cm: smallest measured 1 %-change position signal at the horizon
SIGNAL_FORCE = 0.24             # in W: smallest measured 1 %-change wall-force signal at the horizon


def geometric_tolerance(signal: float, eps_engine: float = ENGINE_FORCE_EPSILON,
                        eps_parameter: float = PARAMETER_EPSILON) -> float:
    """signal · sqrt(ε_e/ε_p): halfway (on a log scale) between the engines' and a 1 % change's differences."""
    return signal * math.sqrt(eps_engine / eps_parameter)


POSITION = 1e-4          # cm; geometric_tolerance(SIGNAL_POSITION) = 6.9e-5, rounded to 1e-3 of the mean radius
TRAJECTORY_FORCE = 5e-3  # in W; geometric_tolerance(SIGNAL_FORCE) = 4.2e-3, rounded

CHAOS_SEED = 1e-12       # cm: initial difference (x of one disc) of the two runs that measure a scene's chaotic growth
CHAOS_GAIN = 1e3         # growth factor allowed within the horizon: the tier-1 box's at H = 1000 (e^(1000/140))
MAX_HORIZON = 2000       # steps: longest horizon of the full-size table (slowly mixing scenes stop here)


def chaotic_horizon(steps, gain, limit: float = CHAOS_GAIN, longest: int = MAX_HORIZON) -> int:
    """Horizon of one scene: the last sampled step before the chaotic gain (steps (T,), gain (T,)) first
    exceeds ``limit``, at most ``longest``; within it the tolerances above keep their derivation."""
    over = [int(s) for s, g in zip(steps, gain) if g > limit or s > longest]
    ok = [int(s) for s in steps if s < (over[0] if over else longest + 1)]
    return max(ok) if ok else 0
