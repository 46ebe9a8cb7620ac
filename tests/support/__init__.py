"""Plain helpers shared by the test modules (fixtures stay in ``tests/conftest.py``).

Import them as ``from tests.support.<module> import <name>``; no test module imports another test module.

* :mod:`.cli` - ``run_module(module, *args)``: ``/usr/bin/python3 -m <module> ARGS``, by default from the
  repository root (``PYTHONPATH`` = the root, output captured as text, a 300 s timeout); ``python_m(module,
  *args)``: that argument list, for ``Popen``; ``environment()``, ``PYTHON``, ``ROOT``.
* :mod:`.yade` - is Debian's YADE here: ``available()``, ``py_dir()``, the ``needs_yade`` skip marker and
  ``require()`` (skip from inside a fixture), all from the project's own finder
  (:func:`yade_scenes.yadeimport.find_py_dir`).
* :mod:`.scenes` - ``explicit_scene`` (a resolved scene from a particle list, dotted overrides; the
  ``make_scene`` fixture) and ``TIER1_BOX`` (the tier-1 box scene file, tier-1 and YADE resume tests).
* :mod:`.impact` - one- and two-disc impacts: ``explicit_impact_scene``, ``undamped`` contacts,
  ``hertz_expectation`` and ``impact_dt`` (analytic Hertz), ``impact_observables`` (from a run's series).
* :mod:`.runs` - synthetic run directories for the comparison tests: ``write_run`` (sheared layer of slope θ)
  and ``write_vibrated`` (vibrated bed with c(φ), f_s(φ) profiles).
* :mod:`.sweeps` - the small sweep scene ``SWEEP_SCENE`` and its sweep file ``sweep_text``.
* :mod:`.processes` - ``default_sigint`` (a child takes Ctrl-C as in a terminal) and ``loopback_only(pids)``
  (listening sockets of those processes off the loopback).
* :mod:`.files` - ``paths_under(root)``: what is on disk below a directory (before/after a command).
* :mod:`.yade_runs` - YADE in this process: ``yade_or_none()``, ``tiny_scene`` (an explicit physics scene with
  a tiny time step, no gravity) and ``falling_disc_scene``, ``run_in_process``; and the network and process
  checks of the YADE command-line tests (``watch_for_listeners``).
"""
