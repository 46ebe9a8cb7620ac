"""A scene + packing as LAMMPS files: the data file (atom_style sphere) and the input script.

:func:`write_data` writes the discs (type = radius class, per-atom density that gives the scene's mass, the
packing's velocities); :func:`write_input` the script of :mod:`compare.lammps.mapping`: the granular pair model per
pair of types, one ``fix wall/gran`` per wall and radius group, gravity, ``fix nve``, ``fix enforce2d``, and — for a
run that is recorded — what the run directory needs, every ``sample_every`` steps into ``samples.txt`` (step,
kinetic energy, twice the particle–particle contacts, the force of each wall on the discs, x and y) and every
``snapshot_every`` steps into ``snapshots.dump`` (id, x, y, vx, vy), all at full precision. The wall forces of
a sample are recorded as the reference's and YADE's leapfrog record them, those computed at the positions the
step started from — in LAMMPS the forces of the step before — so ``force-pairs.txt`` holds, at each sample, the
mean of the wall forces at the step before and at the sample (``fix ave/time 1 2 N``): twice it minus the
sample's own is the step before's, to round-off (a sample every step reads the row before). The benchmark writes
the same input unrecorded (:mod:`compare.bench.cases`). Every value enters as a Python ``repr`` of a float (exact)
or an integer; names are the project's own: nothing of the scene's text reaches the script but its name, in a
comment, as letters, digits and ``_.-`` (:func:`comment_text`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from reference.scenes import WALLS

from .mapping import Mapping, density3

DATA_FILE, INPUT_FILE = "packing.data", "in.lee1993"
SAMPLES_FILE, PAIRS_FILE, SNAPSHOTS_FILE, LOG_FILE = "samples.txt", "force-pairs.txt", "snapshots.dump", "log.lammps"
SAMPLE_COLUMNS = ("step", "kinetic_energy", "contacts_twice", "F_left_x", "F_left_y", "F_right_x", "F_right_y",
                  "F_bottom_x", "F_bottom_y")
SNAPSHOT_COLUMNS = ("id", "x", "y", "vx", "vy")
PROGRESS_LINES = 50  # thermo lines (the step) on LAMMPS's screen output over a run: the progress


def box(mapping: Mapping, pos: np.ndarray) -> tuple[float, float, float, float]:
    """The simulation box (xlo, xhi, ylo, yhi), cm: half a cm beyond the walls' reach; the top of the box is
    shrink-wrapped (``boundary f fm p``), so discs may rise above it."""
    scene, motions = mapping.scene, mapping.motions
    reach = {name: 2.0 * abs(m["shift"]) for name, m in motions.items()}
    top = float((pos[:, 1] + mapping.radius).max())
    return (-0.5 - reach["left"], scene["box"]["width"] + 0.5 + reach["right"], -1.0 - reach["bottom"],
            top + 5.0 + 0.2 * scene["box"]["width"])


def write_data(path: Path, mapping: Mapping, pos: np.ndarray, vel: np.ndarray) -> None:
    """The packing as a LAMMPS data file: atom k + 1 is disc k, of its radius class's type."""
    pos, vel = np.asarray(pos, float), np.asarray(vel, float)
    radius, p = mapping.radius, mapping.scene["particles"]
    rho3 = density3(radius, p["density"], mapping.scene["options"]["mass"])
    xlo, xhi, ylo, yhi = box(mapping, pos)
    lines = ["LAMMPS data file of a packing (compare/lammps/inputs.py)", "", f"{len(radius)} atoms",
             f"{mapping.types.count} atom types", "", f"{xlo!r} {xhi!r} xlo xhi", f"{ylo!r} {yhi!r} ylo yhi",
             "-0.5 0.5 zlo zhi", "", "Atoms # sphere", ""]
    lines += [f"{k + 1} {t + 1} {2.0 * a!r} {d!r} {x!r} {y!r} 0.0"
              for k, (t, a, d, (x, y)) in enumerate(zip(mapping.types.index, radius, rho3, pos))]
    lines += ["", "Velocities", ""]
    lines += [f"{k + 1} {vx!r} {vy!r} 0.0 0.0 0.0 0.0" for k, (vx, vy) in enumerate(vel)]
    Path(path).write_text("\n".join(lines) + "\n")


def wall_fix(mapping: Mapping, name: str, group: int, record: bool) -> str:
    """The ``fix wall/gran`` of wall ``name`` for radius group ``group`` (0-based): its model, plane and motion."""
    words = [f"fix w_{name}_{group + 1} radius_{group + 1} wall/gran granular", mapping.wall_model(name, group),
             mapping.wall_plane(name), mapping.motions[name]["keyword"], "contacts" if record else ""]
    return " ".join(word for word in words if word)


def wall_lines(mapping: Mapping, record: bool) -> list[str]:
    """The wall fixes, each defined at its step (a wiggle a quarter period before the run), then the run's step."""
    lines, at, current = [], mapping.creation_steps(), 0  # read_data leaves LAMMPS at step 0
    for step in sorted(set(at.values())):
        if step != current:
            lines.append(f"reset_timestep {step}")
            current = step
        lines += [wall_fix(mapping, name, g, record) for name in WALLS if at[name] == step
                  for g in range(mapping.groups.count)]
    if current != mapping.start_step:
        lines.append(f"reset_timestep {mapping.start_step}")
    return lines


def record_lines(mapping: Mapping) -> list[str]:
    """The computes, variables, the samples file and the snapshots dump of a recorded run."""
    run = mapping.scene["run"]
    lines = ["compute ke all ke", "compute contacts_atom all contact/atom",
             "compute contacts all reduce sum c_contacts_atom"]
    names = []
    for name in WALLS:
        columns = " ".join(f"f_w_{name}_{g + 1}[{c}]" for g in range(mapping.groups.count) for c in (2, 3))
        lines.append(f"compute force_{name} all reduce sum {columns}")
        for axis, first in (("x", 1), ("y", 2)):
            terms = "+".join(f"c_force_{name}[{first + 2 * g}]" for g in range(mapping.groups.count))
            lines.append(f"variable F_{name}_{axis} equal {terms}")
            names.append(f"v_F_{name}_{axis}")
    every = run["sample_every"]
    lines.append(f"fix samples all ave/time {every} 1 {every} c_ke c_contacts {' '.join(names)} file {SAMPLES_FILE} "
                 'format " %.17g"')
    if every > 1:  # the mean of the wall forces at the step before a sample and at the sample (see the docstring)
        lines.append(f"fix force_pairs all ave/time 1 2 {every} {' '.join(names)} file {PAIRS_FILE} "
                     'format " %.17g"')
    lines.append(f"dump snapshots all custom {run['snapshot_every']} {SNAPSHOTS_FILE} {' '.join(SNAPSHOT_COLUMNS)}")
    lines.append("dump_modify snapshots sort id format float %.17g")
    return lines


def comment_text(text: str) -> str:
    """``text`` for a comment of the input: letters, digits and ``_.-`` kept, anything else (a ``$`` or ``&`` that
    LAMMPS would read, a line break) as ``?``."""
    return "".join(c if c.isascii() and (c.isalnum() or c in "_.-") else "?" for c in text)


def progress_every(scene: dict, steps: int) -> int:
    """Steps between the thermo lines that report progress: a multiple of sample_every, about PROGRESS_LINES in all."""
    every = scene["run"]["sample_every"]
    return every * max(1, round(steps / PROGRESS_LINES / every))


def write_input(path: Path, mapping: Mapping, steps: int, record: bool = True) -> None:
    """The input script of ``steps`` driven steps from :data:`DATA_FILE` beside it; ``record``: the outputs of
    :func:`record_lines` (the benchmark times the model without them)."""
    scene = mapping.scene
    lines = [f"# Lee (1993) scene {comment_text(scene['name'])} for LAMMPS's GRANULAR package, written by "
             "compare/lammps (the mapping: compare/lammps/mapping.py)",
             "units cgs", "dimension 2", "boundary f fm p", "atom_style sphere", "atom_modify map array",
             "comm_modify vel yes", "newton off", f"read_data {DATA_FILE}", "pair_style granular"]
    lines += [f"pair_coeff {i} {j} {words}" for i, j, words in mapping.pair_models]
    lines += [f"neighbor {scene['run']['skin']!r} bin", "neigh_modify delay 0 every 1 check yes"]
    lines += [f"group radius_{g + 1} type {t + 1}:{u + 1}" for g, (t, u) in enumerate(mapping.group_types)]
    lines += wall_lines(mapping, record)
    if scene["gravity"] > 0:
        lines.append(f"fix gravity all gravity {scene['gravity']!r} vector 0 -1 0")
    lines += ["fix integrate all nve", "fix two_d all enforce2d", f"timestep {scene['run']['dt']!r}"]
    if record:
        lines += record_lines(mapping)
    lines += ["thermo_style custom step", "thermo_modify flush yes", f"thermo {progress_every(scene, steps)}",
              f"run {steps}"]
    Path(path).write_text("\n".join(lines) + "\n")
