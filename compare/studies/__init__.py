"""The studies, one module per figure or claim (hoomd-validation's layout): :data:`STUDIES` reproduce the
paper (REPRODUCTION.md), :data:`BEYOND` go beyond it (BEYOND.md).

Each module defines ``TITLE``, ``plan(quick)`` (the runs it needs, declared once: a
:class:`compare.studies.shared.plan.Plan` of :class:`compare.execution.jobs.Job` under keys) and ``analyse(ctx,
runs)`` (a markdown section with its figures, from the :class:`~compare.studies.shared.plan.Runs` of that plan:
it can read no run its plan does not declare). To add a study: write the module, add it here.
"""
from . import (fig1a_asymmetric_shear, fig1b_wall_friction, fig1c_symmetric_shear, fig2_vibrated_bottom,
               mono_shear, mu_pp_particle_friction, mu_pw_transition, options_sensitivity, shear_drift,
               v_s_shear_velocity, vibrated_box, vibrated_map)

STUDIES = [fig1a_asymmetric_shear, fig1b_wall_friction, mu_pp_particle_friction, v_s_shear_velocity,
           mono_shear, fig1c_symmetric_shear, fig2_vibrated_bottom, vibrated_box, options_sensitivity]

BEYOND = [mu_pw_transition, vibrated_map, shear_drift]
