"""Tolerances of the cross-validation checks, each number with its derivation.

Two kinds of check.

**Statistical observables (tier 2 and ``compare runs``).** A difference d = A − B of two estimates with standard
errors se_A, se_B (seed spread, or block averaging for a single run) passes when

    |d| <= allowed = min(max(k · se_c, floor), cap),   se_c = sqrt(se_A² + se_B²).

* k = 3 (:data:`K_SIGMA`): two independent estimates of the same quantity differ by more than 3 se_c with
  probability 0.27 % (normal errors); with ~10 rows per table a false alarm is ~3 % per table.
* ``floor``: differences below it are accepted even when the errors are tiny (few seeds can give an
  accidentally small spread; 2 seeds give 1 degree of freedom). It is the size of the difference that is
  physically unimportant for the paper's claims.
* ``cap``: a difference beyond it fails however large the errors are: a comparison that can only "pass" by
  having huge error bars has not shown agreement. When k · se_c > cap the row is flagged ``underpowered``.

Per observable (numbers below):

* ⟨θ⟩ (:data:`HEAP_ANGLE`): floor 2°, cap 6°. The per-seed spread of ⟨θ⟩ at v_s = 0.2 is about 3°,
  so with K seeds per engine se_c ≈ 3°·sqrt(2/K): 3 se_c = 6.4° for K = 4. A 2° floor is 2/3 of one seed's
  spread and well below the paper's signal (θ ≈ 20–30° against 0 for μ_pw <= 1); the cap 6° is the 3σ band of a
  4-seed comparison at v_s = 0.2, beyond which the heap angles are no longer "the same physics".
* mean coordination Z (:data:`COORDINATION`): floor 0.1, cap 0.4 contacts per particle. Z ≈ 3.5–4 in these
  packings; the known engine differences (leapfrog vs Gear and the O(dθ²) shear rotation) change only contacts
  whose overlap is within round-off of zero (< 1e-3 of Z), whereas the law options (clamped vs literal normal
  force, truncated shear) shift Z by up to ~0.1 (attraction keeps near-zero overlaps closed longer); the cap
  0.4 is ~10 % of Z.
* mean wall forces (:data:`WALL_FORCE`), relative to the total weight W = Σ m g: floor 0.02 W, cap 0.10 W.
  The vertical wall forces sum to W on time average (momentum balance over a stationary window), so their
  split is what is compared; 2 % of W is the size of the inertial correction of a window of a few 10⁴ steps
  (d(momentum)/dt of a heap drifting by ~0.1 cm), 10 % of W a change in how the weight is shared (Janssen)
  that would change the heap's stability.
* phase profiles c(φ) per bin (:data:`COORDINATION_PROFILE`): 20 bins compared at once, so k = 3.5 (per bin
  two-sided p = 4.7e-4, family-wise 1 % for 20 bins, Bonferroni); floor 0.15, cap 0.6 (a bin holds 1/20 of a
  cycle, so its error is ~sqrt(20)× that of the mean).
* f_s(φ) per bin (:data:`SHEAR_FORCE_PROFILE`): k = 3.5, floor 0.02 W, cap 0.30 W: the right-wall force is a
  train of impacts, so one bin (1/20 cycle) of a few cycles fluctuates by ~0.2 W (measured: 240 discs, 5 cycles,
  2 seeds: per-bin se 0.16–0.24 W); 0.3 W is still well below the paper's f_s swing.
* cycle summaries c_down − c_up, f_s net and its cosine coefficient: k = 3, floors/caps as the means above.

**Trajectories (tier 1).** Same packing, same law, both engines leapfrog. Over a short horizon (H = 1000 steps
of dt = 5e-5 s, :data:`TRAJECTORY_HORIZON`) max_t,i |x_A − x_B| <= :data:`POSITION` and max_t,w |F_A − F_B| <=
:data:`TRAJECTORY_FORCE` · W. Derivation from the known differences (notes/yade-2023.02a.md §0, §1.1, §6):

* leapfrog vs leapfrog: the same scheme and step order (v += dt a(x_n, v_{n−1/2}); x += dt v; wall velocity
  (x_w(t_n) − x_w(t_{n−1}))/dt), so no truncation-error difference at all;
* float summation order of the force sums: ~1e-16 relative per step;
* YADE's first-order shear rotation: per step ~dθ²/2 with dθ = |v_t| dt / (a_i + a_j) <= (10 cm/s · 5e-5 s)/0.2
  = 2.5e-3, i.e. <= 3e-6 of the shear force (the hook resets it each step from the scalar ds; the native law
  accumulates it over the contact's life, O(Θ dθ) — also ~1e-6);
* the hook's first-step correction: new contacts recomputed exactly, so only round-off remains.
So the engines' forces differ by ε_e ≲ 3e-6 (relative) per step, while a 1 % change of k_n, k_s, γ_n, μ_pw or
the plate amplitude changes the affected forces by ε_p = 1e-2. Trajectory differences grow with time (granular
collisions are chaotic; we measured an e-folding time of ~140 steps in the tier-1 box), but in the linear
regime they scale with ε, so a 1 % change gives differences ε_p/ε_e ≈ 3e3 times larger than the engines'.
The tolerance is put at the geometric mean, sqrt(ε_e/ε_p) ≈ 1/60 of the 1 %-change signal D_1%: measured in the
tier-1 box (30 discs, W = 1.2, right wall up at 2 cm/s, plate A = 0.1 cm at 20 Hz) at H = 1000 steps, the
smallest signal over the five parameters and both laws is D_1% = 4e-3 cm in position and 0.24 W in wall force,
giving POSITION = 1e-4 cm (1e-3 of the mean radius) and TRAJECTORY_FORCE = 5e-3 W. The observed YADE–reference
differences were 2.2e-6 cm and 1.1e-4 W (45× below). Beyond ~1500 steps the chaotic growth brings even the
engines' differences to the 1 % level, hence the horizon; the full-run divergence is reported, not checked.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

K_SIGMA = 3.0
K_SIGMA_PROFILE = 3.5


@dataclass(frozen=True)
class Tolerance:
    """|d| <= min(max(k·se_c, floor), cap); floor and cap in ``unit`` (× the scale when ``scale`` is set).

    scale: None (absolute), or 'weight' (floor and cap are fractions of the total weight Σ m g of the discs).
    """

    name: str
    unit: str
    k: float
    floor: float
    cap: float
    scale: str | None = None

    def limits(self, weight: float | None = None) -> tuple[float, float]:
        """(floor, cap) in the observable's units."""
        factor = 1.0
        if self.scale == "weight":
            if weight is None or not math.isfinite(weight):
                raise ValueError(f"tolerance {self.name} needs the total weight")
            factor = weight
        return self.floor * factor, self.cap * factor

    def allowed(self, se_combined: float, weight: float | None = None) -> float:
        """The allowed |difference| for a combined standard error (NaN se: the floor alone)."""
        floor, cap = self.limits(weight)
        if se_combined is None or not math.isfinite(se_combined):
            return floor
        return min(max(self.k * se_combined, floor), cap)

    def underpowered(self, se_combined: float, weight: float | None = None) -> bool:
        """True when k·se_c exceeds the cap: the errors are too large for the check to show agreement."""
        _, cap = self.limits(weight)
        return se_combined is not None and math.isfinite(se_combined) and self.k * se_combined > cap


HEAP_ANGLE = Tolerance("heap angle", "deg", K_SIGMA, 2.0, 6.0)
COORDINATION = Tolerance("coordination", "contacts/particle", K_SIGMA, 0.1, 0.4)
WALL_FORCE = Tolerance("wall force", "dyn", K_SIGMA, 0.02, 0.10, "weight")
COORDINATION_PROFILE = Tolerance("c(phi) per bin", "contacts/particle", K_SIGMA_PROFILE, 0.15, 0.6)
SHEAR_FORCE_PROFILE = Tolerance("f_s(phi) per bin", "dyn", K_SIGMA_PROFILE, 0.02, 0.30, "weight")
CONTRAST = Tolerance("c_down - c_up", "contacts/particle", K_SIGMA, 0.1, 0.4)
SHEAR_SUMMARY = Tolerance("f_s summary", "dyn", K_SIGMA, 0.02, 0.10, "weight")

TOLERANCES = {t.name: t for t in (HEAP_ANGLE, COORDINATION, WALL_FORCE, COORDINATION_PROFILE,
                                  SHEAR_FORCE_PROFILE, CONTRAST, SHEAR_SUMMARY)}

# -- tier 1 ---------------------------------------------------------------------------------------------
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


def statistical_verdict(difference: float, se_a: float, se_b: float, tol: Tolerance,
                        weight: float | None = None) -> tuple[float, float, bool]:
    """(combined se, allowed |difference|, passes) for one statistical row."""
    se_c = math.hypot(se_a, se_b) if math.isfinite(se_a) and math.isfinite(se_b) else math.nan
    allowed = tol.allowed(se_c, weight)
    return se_c, allowed, bool(math.isfinite(difference) and abs(difference) <= allowed)
