"""LAMMPS as a speed peer for the benchmark (:mod:`compare.bench.suite`): a scene + packing -> data file + input script.

This is a *speed* peer, not a physics match. The input uses what the Debian LAMMPS (20220106) offers and
departs from Lee's Eq. (1) as follows (recorded in ``BENCHMARKS.md``):

* ``pair_style granular`` with ``hertz`` (F = k a δ, a = sqrt(R* δ): k = k_n / sqrt(R*) with R* the mean
  reduced radius, so the stiffness matches Lee's k_n δ^1.5 only for the mean pair), ``damping mass_velocity``
  (η = γ_n m_e, as in Lee) and ``tangential linear_history`` (k_t = k_s, no tangential damping, Coulomb cap);
* walls: ``fix wall/gran granular`` with the same model for the side and bottom parameter sets (R* = the
  disc radius there), moving like the scene: ``shear y v`` for sidewalls driven at constant velocity,
  ``wiggle y A 1/f`` for the vibrated plate (both move the wall only tangentially/normally as LAMMPS defines);
* ``fix nve`` (translation only, no rotation, like Lee's discs), ``fix enforce2d``, ``fix gravity``;
  LAMMPS's own velocity-Verlet and its binned neighbour list with the scene's skin, rebuilt when needed;
* the disc mass ρπa² is given as a per-atom 3-D density ρ_3 = 3ρ/(4a) so that LAMMPS's sphere mass
  4/3 π a³ ρ_3 equals it.

Timing: LAMMPS's own "Loop time" (the ``run`` command only, no setup), serial, one process.
"""
from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

LMP = "lmp"
LOOP_TIME = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def lammps_available() -> bool:
    return shutil.which(LMP) is not None


def lammps_version() -> str:
    try:
        out = subprocess.run([LMP, "-h"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    m = re.search(r"Large-scale Atomic/Molecular Massively Parallel Simulator - (.+)", out)
    return f"LAMMPS {m.group(1).strip()}" if m else "LAMMPS (version unknown)"


def write_data(path: Path, scene: dict, radius: np.ndarray, pos: np.ndarray, vel: np.ndarray) -> tuple:
    """A LAMMPS data file (atom_style sphere) of the packing; returns the box (xlo, xhi, ylo, yhi)."""
    width = scene["box"]["width"]
    rho = scene["particles"]["density"]
    if scene["options"]["mass"] == "disc":
        density3 = 3.0 * rho / (4.0 * radius)       # 4/3 pi a^3 rho3 = rho pi a^2
    else:
        density3 = np.full(len(radius), rho)
    amp = max(abs(scene["walls"][w]["amplitude"][1]) for w in ("bottom",))
    top = float((pos[:, 1] + radius).max())
    box = (-0.5, width + 0.5, -1.0 - amp, top + 5.0 + 0.2 * width)
    lines = ["LAMMPS data file: benchmark packing (compare/bench/lammps.py)", "",
             f"{len(radius)} atoms", "1 atom types", "",
             f"{box[0]} {box[1]} xlo xhi", f"{box[2]} {box[3]} ylo yhi", "-0.5 0.5 zlo zhi", "",
             "Atoms # sphere", ""]
    lines += [f"{k + 1} 1 {2 * a!r} {d!r} {x!r} {y!r} 0.0"
              for k, (a, d, (x, y)) in enumerate(zip(radius, density3, pos))]
    lines += ["", "Velocities", ""]
    lines += [f"{k + 1} {vx!r} {vy!r} 0.0 0.0 0.0 0.0" for k, (vx, vy) in enumerate(vel)]
    Path(path).write_text("\n".join(lines) + "\n")
    return box


def model(c: dict, r_star: float) -> str:
    """A granular model string for one parameter set (Lee's k_n, k_s, γ_n, γ_s, μ)."""
    k = c["kn"] / math.sqrt(r_star)
    xgammat = c["gs"] / c["gn"] if c["gn"] > 0 else 0.0
    return (f"hertz {k:.8g} {c['gn']:.8g} damping mass_velocity "
            f"tangential linear_history {c['ks']:.8g} {xgammat:.8g} {c['mu']:.8g}")


def wall_fix(name: str, c: dict, r_wall: float, plane: str, motion: dict) -> str:
    move = ""
    if motion["motion"] == "velocity":
        vy = motion["velocity"][1]
        move = f" shear y {vy:.8g}"
    elif motion["motion"] == "sine":
        move = f" wiggle y {motion['amplitude'][1]:.8g} {1.0 / motion['frequency']:.8g}"
    return f"fix {name} all wall/gran granular {model(c, r_wall)} {plane}{move}"


def write_input(path: Path, data_file: Path, scene: dict, radius: np.ndarray, steps: int) -> None:
    """The input script: read the data file, set up the contact model and walls, run ``steps`` steps."""
    width, mean = scene["box"]["width"], float(np.mean(radius))
    c = scene["contact"]
    walls = scene["walls"]
    lines = [
        "# benchmark peer written by compare/bench/lammps.py (speed peer, not a physics match)",
        "units cgs", "dimension 2", "boundary f f p", "atom_style sphere", "atom_modify map array",
        "comm_modify vel yes", "newton off",
        f"read_data {data_file}",
        "pair_style granular",
        f"pair_coeff * * {model(c['particle'], mean / 2)}",
        f"neighbor {scene['run']['skin']:.8g} bin", "neigh_modify delay 0 every 1 check yes",
        f"fix grav all gravity {scene['gravity']:.8g} vector 0 -1 0",
        "fix move all nve",
        wall_fix("wl", c["side"], mean, "xplane 0.0 NULL", walls["left"]),
        wall_fix("wr", c["side"], mean, f"xplane NULL {width:.8g}", walls["right"]),
        wall_fix("wb", c["bottom"], mean, "yplane 0.0 NULL", walls["bottom"]),
        "fix 2d all enforce2d",
        f"timestep {scene['run']['dt']:.8g}",
        "thermo_style custom step atoms ke", "thermo_modify lost error", f"thermo {max(steps // 4, 1)}",
        f"run {steps}",
    ]
    Path(path).write_text("\n".join(lines) + "\n")


def run_lammps(work: Path, scene: dict, radius, pos, vel, steps: int, timeout: float = 1800) -> dict:
    """Write the files into ``work``, run ``lmp -in`` serially; returns loop time, atoms and the log tail."""
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    data, script = work / "packing.data", work / "in.bench"
    write_data(data, scene, np.asarray(radius), np.asarray(pos), np.asarray(vel))
    write_input(script, data.name, scene, np.asarray(radius), steps)
    env = {"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([LMP, "-in", script.name, "-log", "log.lammps", "-screen", "none"], cwd=work,
                          capture_output=True, text=True, timeout=timeout, env=env)
    log = (work / "log.lammps").read_text() if (work / "log.lammps").exists() else proc.stdout + proc.stderr
    m = LOOP_TIME.search(log)
    if proc.returncode != 0 or m is None:
        raise RuntimeError(f"lmp failed (rc {proc.returncode}): {log[-2000:]}")
    loop, procs, nsteps, atoms = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
    return {"loop_s": loop, "procs": procs, "steps": nsteps, "atoms": atoms, "log_tail": log[-1500:]}
