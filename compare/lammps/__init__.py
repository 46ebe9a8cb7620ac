"""LAMMPS as a third engine: every scene run by Debian's ``lmp`` (GRANULAR package) into the same run directory.

``mapping`` (Eq. (1) and the scene's options as ``pair granular`` and ``fix wall/gran``: the table of what is
exact and what is not, the radius classes that keep k_n constant), ``inputs`` (the data file and the input
script; the benchmark's speed peer writes the same), ``engine`` (run ``lmp`` and convert its outputs through the
one writer, :class:`reference.outputs.Recorder`) and ``cli`` (``python3 -m compare lammps run``).
"""
