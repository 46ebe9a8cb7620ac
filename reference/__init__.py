"""Reference solver: an independent, vectorised NumPy/SciPy implementation of Lee's (1993) contact law, Eq. (1).

Pipeline (mirrors YADE's): ``contacts`` (neighbour list) → ``forces`` (contact geometry, ``laws``, summed
forces; ``walls`` for the kinematic walls) → ``integrators`` (gear5, leapfrog) → ``engine`` (run loop) →
``outputs`` (the run directory shared with the YADE engine). ``scenes`` is the one source of scene
parameters for both engines; ``packing`` makes the settled initial states.
"""
