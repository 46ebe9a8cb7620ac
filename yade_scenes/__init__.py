"""YADE 2023.02a scene library for Lee (1993) heap formation.

Every scene is a resolved :mod:`reference.scenes` scene (one source of truth); this package turns it into a YADE
scene and writes the same run directory as the reference engine, through :class:`reference.outputs.Recorder`.

Modules, in pipeline order:

* :mod:`.yadeimport` - import YADE as a plain module from ``/usr/bin/python3`` (finds the py dir, sets threads).
* :mod:`.build` - scene + packing -> materials, walls, discs and the engine list; exact wall kinematics.
* :mod:`.lee_hook` - law ``lee1993``: exact Eq. (1) of every contact in NumPy after YADE's interaction loop.
* :mod:`.sampler` - wall forces on the particles, contacts, kinetic energy, positions -> Recorder.
* :mod:`.simulate` - one run in this process; :mod:`.worker` - the same in a child process;
  :mod:`.runner` / ``__main__`` - the CLI (``python3 -m yade_scenes run|script|list|batch-table|batch``).
* :mod:`.script` - a scene as one plain YADE script that imports nothing of this project.
* :mod:`.batch` - yade-batch tables for the sweeps, the job script ``batch/sweep_job.py`` and a launcher.

Laws: ``hertz-mindlin`` is YADE's native ``Law2_ScGeom_MindlinPhys_Mindlin`` with E, ν, β_n, β_s, μ from
:func:`reference.mapping.mindlin_materials`; ``lee1993`` is exact Eq. (1) with the scene's ``normal`` and
``shear_history`` options (several times slower than native, as measured in compare/BENCHMARKS.md: one
vectorised pass over the contacts per step).

Network: the ``yade`` launcher (and so every yade-batch job) always opens a TCP Python prompt and an
unauthenticated XMLRPC server on 0.0.0.0 (ports 9000 and 21000, or the next free ones), and yade-batch serves
an HTTP overview on 0.0.0.0:9080. Our ``run`` command never starts the launcher: it imports YADE as a module
in a child ``/usr/bin/python3`` (no sockets). ``python3 -m yade_scenes batch TABLE`` runs yade-batch inside
``unshare -rn`` (a private network namespace with only loopback). See BATCH.md.
"""
