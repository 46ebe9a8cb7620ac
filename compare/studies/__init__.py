"""The studies of the paper's reproduction, one module per figure or claim (hoomd-validation's layout).

Each module defines ``TITLE``, ``jobs(quick)`` (the runs it needs, as :class:`compare.jobs.Job`) and
``analyse(ctx)`` (a markdown section with its figures). To add a study: write the module, add it here.
"""
from . import (fig1a_asymmetric_shear, fig1b_wall_friction, fig1c_symmetric_shear, fig2_vibrated_bottom,
               mono_shear, mu_pp_particle_friction, options_sensitivity, v_s_shear_velocity, vibrated_box)

STUDIES = [fig1a_asymmetric_shear, fig1b_wall_friction, mu_pp_particle_friction, v_s_shear_velocity,
           mono_shear, fig1c_symmetric_shear, fig2_vibrated_bottom, vibrated_box, options_sensitivity]
