"""The ``script`` command: a scene as one plain YADE script that imports nothing of this project.

``python3 -m yade_scenes script SCENE [--law L] [--set K=V ...] [--packing F] [--seed S] --out scene.py`` writes
a script (from ``script_template.txt`` beside this file) with every parameter inlined: the resolved scene as a
literal, the materials, walls and discs (the packing as one literal row per disc, floats written by ``repr``,
so they round-trip exactly) and one literal ``O.engines = [...]`` list. What the script needs of the project's
code (the exact-Eq. (1) hook, the sampler's measurements, the run-directory writer, the step-0 evaluation) is
carried over as source text, taken from the modules that ``python3 -m yade_scenes run`` uses (:data:`CARRIED`),
so the two compute the same thing the same way: from the same packing they give bit-identical series, as long
as the run ends before its first checkpoint (``run.checkpoint_every``: a checkpoint of ``run`` reloads YADE's
scene, which changes the order of the force sums at round-off level; the script takes none).

The script runs under the ``yade`` launcher (``yade scene.py``: GUI; ``yade -n -x scene.py``) and with
``/usr/bin/python3 scene.py`` (YADE imported as a module, no network servers); its first argument is the run
directory it writes. Bad input: one line, exit 2, nothing written (as ``run``).

A scene is data, even one received from someone else: every value from it (and from the command line or a
packing file) enters the script as a Python literal that evaluates back to it exactly, and its free text (name,
description, file names, the command line) appears only inside string literals, the header docstring among
them; never in a comment or as code. The script is compiled before it is written; a script that does not compile
is an internal error (one line, exit 2, nothing written).
"""
from __future__ import annotations

import ast
import inspect
import os
import pprint
import shlex
import string
import sys
from pathlib import Path

from reference import outputs
from reference.commandline import EXIT_BAD_INPUT, BadInput, escape, one_line
from reference.ownership import OutputRefused, check_file_output, starts_with
from reference.engine import MAX_OVERLAP_RATIO
from reference.particles import disc_masses
from reference.scenes import CAP_VARIABLE, drive

from . import build, lee_hook, sampler, yadeimport
from .build import VERLET_FRACTION, harmonic_engines_params, materials_for, wall_start
from .layout import FIRST_PARTICLE, WALL_AXIS, WALL_KIND, WALLS
from .runner import DEFAULT_LAW, check_law, obtain_packing, resolve_scene
from .simulate import scene_meta

WRITTEN_BY = "Written by: "  # the header line that names the command: what --force recognises
TEMPLATE = Path(__file__).with_name("script_template.txt")
KINDS = ("particle", "side", "bottom")
# The project's code that the script carries: (module, the names the script calls, methods left out); with them
# comes what they use of their own module. The methods left out serve checkpoints and the CLI's registration of
# PyRunner commands, which the script does not use.
CARRIED = (
    (yadeimport, ("find_py_dir", "vector3"), ()),
    (outputs, ("Recorder",), ("state", "restore")),
    (lee_hook, ("LeeHook",), ("state", "restore")),
    (drive, ("drive_frequency",), ()),
    (sampler, ("Sampler",), ("state", "restore", "engine")),
    (build, ("initial_evaluation", "first_step"), ()),
)
PROJECT_PACKAGES = ("reference", "compare", "yade_scenes")
# what the carried code imports from elsewhere in the project, written into the script as literals
PROJECT_CONSTANTS = {"WALLS": WALLS, "WALL_AXIS": WALL_AXIS, "WALL_KIND": WALL_KIND, "FIRST_PARTICLE": FIRST_PARTICLE,
                     "MAX_OVERLAP_RATIO": MAX_OVERLAP_RATIO, "CAP_VARIABLE": CAP_VARIABLE}
TEMPLATE_IMPORTS = ("import os", "import sys", "import time", "from math import atan",
                    "from types import SimpleNamespace", "import numpy as np")


class ScriptError(RuntimeError):
    """The generator itself failed (the carried code changed, the text does not compile): not the input's fault."""


# -- carried code ---------------------------------------------------------------------------------------------
def definition(source: str, node: ast.stmt, left_out: tuple) -> str:
    """Source text of one top-level definition, without the methods named in ``left_out`` (classes)."""
    lines = source.splitlines()[node.lineno - 1:node.end_lineno]
    if isinstance(node, ast.ClassDef):
        drop = set()
        for item in node.body:
            if isinstance(item, ast.FunctionDef) and item.name in left_out:
                first = min([item.lineno] + [d.lineno for d in item.decorator_list])
                drop.update(range(first - node.lineno, item.end_lineno - node.lineno + 1))
                # the blank line above the method goes with it
                if first - node.lineno - 1 >= 0 and not lines[first - node.lineno - 1].strip():
                    drop.add(first - node.lineno - 1)
        lines = [line for k, line in enumerate(lines) if k not in drop]
    return "\n".join(lines)


def defined_name(node: ast.stmt) -> str | None:
    """The name a top-level statement defines (a function, a class, one assigned name), else None."""
    if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
        return node.name
    if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
        return node.targets[0].id
    return None


def referenced_names(node: ast.AST, left_out: tuple = ()) -> set[str]:
    """Every plain name that ``node`` reads or binds, outside annotations (the script, like the project's
    modules, never evaluates them) and outside the methods named in ``left_out``."""
    names, stack = set(), [node]
    while stack:
        item = stack.pop()
        if isinstance(item, ast.Name):
            names.add(item.id)
        for field, value in ast.iter_fields(item):
            if field in ("annotation", "returns"):
                continue
            for child in value if isinstance(value, list) else [value]:
                if isinstance(child, ast.AST) and not (isinstance(child, ast.FunctionDef) and child.name in left_out):
                    stack.append(child)
    return names


def module_definitions(module, names: tuple, left_out: tuple) -> list[ast.stmt]:
    """The top-level definitions of ``names`` in ``module`` and of every top-level name of that module they use
    (the methods in ``left_out`` aside), transitively, in the module's order; raises RuntimeError for a name that
    the module does not define."""
    body = ast.parse(inspect.getsource(module)).body
    found = {defined_name(node): node for node in body if defined_name(node)}
    missing = [name for name in names if name not in found]
    if missing:
        raise ScriptError(f"{module.__name__} no longer defines {', '.join(missing)}")
    wanted, frontier = set(), list(names)
    while frontier:
        name = frontier.pop()
        if name not in wanted:
            wanted.add(name)
            frontier += [n for n in referenced_names(found[name], left_out) if n in found and n not in wanted]
    return [node for node in body if defined_name(node) in wanted]


def carried_code(law: str) -> str:
    """The definitions of :data:`CARRIED` that ``law`` needs (the hook only for lee1993), with what they use of
    their own module, each module's under a
    comment naming it, after the constants that those modules import from elsewhere in the project
    (:data:`PROJECT_CONSTANTS`) as literals. Raises ScriptError when the carried code uses a name that its
    module imports from the project and that neither those constants nor an earlier module give: the script
    would not run."""
    blocks = ["# layout (yade_scenes/layout.py, reference/scenes) and the blow-up bound (reference/engine.py)",
              "\n".join(f"{name} = {value!r}" for name, value in PROJECT_CONSTANTS.items())]
    provided = set(PROJECT_CONSTANTS)
    for module, names, left_out in CARRIED:
        if module is lee_hook and law != "lee1993":
            continue
        source = inspect.getsource(module)
        nodes = module_definitions(module, names, left_out)
        used = set().union(*(referenced_names(node, left_out) for node in nodes))
        from_project = {a.asname or a.name for node in ast.parse(source).body if isinstance(node, ast.ImportFrom)
                        and (node.level or node.module.split(".")[0] in PROJECT_PACKAGES) for a in node.names}
        lacking = sorted((used & from_project) - provided)
        if lacking:
            raise ScriptError(f"the script's code from {module.__name__} needs {', '.join(lacking)} of the project")
        path = Path(module.__file__).relative_to(Path(__file__).resolve().parents[1])
        blocks.append(f"# {'-' * 40} from {path.as_posix()}")
        blocks += [definition(source, node, left_out) + "\n" for node in nodes]
        provided |= {defined_name(node) for node in nodes}
    return "\n\n".join(blocks)


def imports_text(code: str, template: str) -> str:
    """The import statements of the script: those of the carried modules whose names the script uses, and those
    the template uses itself (:data:`TEMPLATE_IMPORTS`); the standard library first, then numpy."""
    used = {node.id for node in ast.walk(ast.parse(code + "\n" + template.replace("$", "_")))
            if isinstance(node, ast.Name)}
    statements = set(TEMPLATE_IMPORTS)
    for module, _, _ in CARRIED:
        for node in ast.parse(inspect.getsource(module)).body:
            if isinstance(node, ast.Import):
                statements |= {f"import {a.name}" + (f" as {a.asname}" if a.asname else "") for a in node.names
                               if (a.asname or a.name.split(".")[0]) in used}
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module != "__future__" \
                    and node.module.split(".")[0] not in PROJECT_PACKAGES:
                statements |= {f"from {node.module} import {a.name}" for a in node.names
                               if (a.asname or a.name) in used}
    third = sorted(st for st in statements if st.split()[1].split(".")[0] == "numpy")
    stdlib = sorted((st for st in statements if st not in third), key=lambda st: (st.startswith("from"), st))
    return "\n".join(stdlib) + "\n\n" + "\n".join(third)


def project_imports(source: str) -> list[str]:
    """Every module of this project (``reference``, ``compare``, ``yade_scenes``) that ``source`` imports,
    anywhere in it; relative imports count as the project's."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = ["." * node.level + (node.module or "")]
        else:
            continue
        found += [n for n in names if n.startswith(".") or n.split(".")[0] in PROJECT_PACKAGES]
    return found


# -- the scene's literal parts --------------------------------------------------------------------------------
def literal(value) -> str:
    """``value`` as a Python literal that evaluates back to it exactly; raises BadInput for one that does not
    (a non-finite float)."""
    text = pprint.pformat(value, width=110, sort_dicts=False)
    try:
        same = ast.literal_eval(text) == value
    except (ValueError, SyntaxError):
        same = False
    if not same:
        raise BadInput(f"the scene holds a value that a Python literal cannot carry: {text[:80]}")
    return text


def docstring(text: str) -> str:
    """``text`` as a triple-quoted string literal that evaluates back to it exactly and keeps its line breaks
    readable: backslashes and double quotes escaped, every other unprintable character (carriage returns, tabs,
    NUL, U+0085, U+2028, ...) written as its escape sequence. Raises ScriptError where it would not round-trip."""
    body = "".join("\\\\" if c == "\\" else '\\"' if c == '"' else c if c == "\n" or c.isprintable()
                   else escape(c) for c in text)
    out = f'"""{body}"""'
    if ast.literal_eval(out) != text:
        raise ScriptError("the header's text does not round-trip through its literal")
    return out


def materials_text(mat: dict, density: float, law: str) -> str:
    """One ``FrictMat`` per kind (particleMat, sideMat, bottomMat), as :func:`yade_scenes.build.add_materials`."""
    why = {"lee1993": "# E is a placeholder that makes the law's force zero: the hook applies Eq. (1) itself",
           "hertz-mindlin": "# E, nu (and beta_n, beta_s in the engines) mapped from Eq. (1) (reference/mapping.py)"}
    return why[law] + "\n" + "\n".join(
        f"{kind}Mat = O.materials.append(FrictMat(young={mat['young'][kind]!r}, poisson={mat['nu']!r}, "
        f"density={density!r}, frictionAngle=atan({mat['mu'][kind]!r}), label={kind + 'Mat'!r}))"
        for kind in KINDS)


def walls_text(scene: dict) -> str:
    """The three walls at their t = 0 positions with their t = 0 velocities (:func:`yade_scenes.build.wall_start`)."""
    pos, vel = wall_start(scene)
    lines = []
    for k, name in enumerate(WALLS):
        w = scene["walls"][name]
        motion = {"velocity": f"constant velocity {w['velocity']} cm/s",
                  "sine": f"x(t) = {w['amplitude']} sin(2π {w['frequency']} t) cm; velocity A sin(2π f dt)/dt",
                  "fixed": "fixed"}[w["motion"]]
        lines += [f"# {name} wall ({WALL_KIND[k]} contacts): {motion}",
                  f"{name}Wall = O.bodies.append(utils.wall(({pos[k][0]!r}, {pos[k][1]!r}, 0.0), axis={WALL_AXIS[k]}, "
                  f"sense=0, material={WALL_KIND[k]}Mat))",
                  f"O.bodies[{name}Wall].state.vel = Vector3({vel[k][0]!r}, {vel[k][1]!r}, 0.0)"]
    lines.append(f"assert (leftWall, rightWall, bottomWall) == (0, 1, 2), 'the walls must be the first bodies'")
    return "\n".join(lines)


def discs_text(packing: dict, mass) -> str:
    """One literal row per disc: x, y, vx, vy, radius, mass."""
    rows = zip(packing["pos"].tolist(), packing["vel"].tolist(), packing["radius"].tolist(), mass.tolist())
    return "\n".join(f"    ({p[0]!r}, {p[1]!r}, {v[0]!r}, {v[1]!r}, {a!r}, {m!r})," for p, v, a, m in rows)


def matchmaker(values: dict, wrap: str = "{!r}") -> str:
    """A MatchMaker over the material ids: (particle, kind) -> values[kind]."""
    pairs = ", ".join(f"(particleMat, {kind}Mat, {wrap.format(values[kind])})" for kind in KINDS)
    return f"MatchMaker(matches=[{pairs}], algo='val', val=0.0)"


def engines_text(scene: dict, law: str, mat: dict) -> str:
    """The literal ``O.engines = [...]`` of :func:`yade_scenes.build.build` with the sampler's PyRunner at the end."""
    every = scene["run"]["sample_every"]
    lee = law == "lee1993"
    ip2 = (f"Ip2_FrictMat_FrictMat_MindlinPhys(\n"
           f"            betan={matchmaker(mat['betan'])},\n"
           f"            betas={matchmaker(mat['betas'])},\n"
           f"            frictAngle={matchmaker(mat['mu'], 'atan({!r})')})")
    motion = [f"    HarmonicMotionEngine(ids=[{k}], A={a!r}, f={f!r}, fi={fi!r}, label={name + 'Motion'!r}),"
              f"  # A sin(h/2)/(h/2), fi = h/2 - pi/2, h = 2 pi f dt: the wall at A sin(2 pi f t_n) at every step"
              for k, name, a, f, fi in harmonic_engines_params(scene)]
    g = (0.0, -scene["gravity"], 0.0)
    lines = ["O.engines = [",
             "    ForceResetter(label='forceResetter'),",
             "    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], "
             f"verletDist={-VERLET_FRACTION!r}, label='collider'),",
             "    InteractionLoop(",
             "        [Ig2_Sphere_Sphere_ScGeom(avoidGranularRatcheting=False), "
             "Ig2_Wall_Sphere_ScGeom(noRatch=False, hertzian=True)],",
             f"        [{ip2}],",
             "        [Law2_ScGeom_MindlinPhys_Mindlin()], label='interactionLoop'),",
             *(["    PyRunner(command='lee_forces()', iterPeriod=1, initRun=True, label='leeForces'),"] if lee else []),
             *motion,
             f"    NewtonIntegrator(damping=0.0, gravity={g!r}, label='newton'),",
             f"    PyRunner(command='sampler()', iterPeriod={every!r}, firstIterRun={every - 1!r}, "
             f"initRun={every == 1!r}, label='sampler'),",
             "]"]
    if not lee:
        return "\n".join(lines)
    hook = ["# exact Eq. (1): the hook (LeeHook above) applies every contact's force after the law (whose own force",
            "# is zero); its PyRunner calls this name",
            "hook = LeeHook(yade, O, SCENE, RADIUS, MASS)",
            "lee_forces = hook.forces"]
    return "\n".join(hook + lines)


def header(scene: dict, law: str, packing: dict, seed, out_name: str, command: str, name: str) -> str:
    """The script's docstring: scene, law, packing, parameters, how to run it (``name``: the script's file name)
    and what it writes; a string literal, so that no text of the scene can end it (:func:`docstring`)."""
    c, run, w = scene["contact"], scene["run"], scene["walls"]
    script = shlex.quote(name)
    source = (f"file {packing['file']} (sha256 {packing['hash']})" if packing.get("file")
              else "as given by the scene" if scene["particles"]["radii"] == "explicit"
              else f"settled by the reference's packing for seed {seed}")
    law_text = {"lee1993": "exact Eq. (1) of Lee (1993), applied by a hook after YADE's (zeroed) Hertz-Mindlin law",
                "hertz-mindlin": "YADE's native Hertz-Mindlin law, E, nu, beta_n, beta_s mapped from Eq. (1)"}[law]
    lines = [f"{scene['name']}: {scene['description']}", "",
             f"Law:      {law} ({law_text})",
             f"Packing:  {len(packing['radius'])} discs, {source}",
             f"Box:      width {scene['box']['width']} cm; gravity {scene['gravity']} cm/s^2; "
             f"density {scene['particles']['density']} g/cm^2",
             "Contacts: kind      kn          ks          gn        gs        mu"]
    lines += [f"          {k:9s} {c[k]['kn']:<11.4g} {c[k]['ks']:<11.4g} {c[k]['gn']:<9.4g} {c[k]['gs']:<9.4g} "
              f"{c[k]['mu']:.4g}" for k in KINDS]
    lines += [f"Walls:    {name}: {w[name]['motion']}" + {
        "velocity": f", velocity {w[name]['velocity']} cm/s",
        "sine": f", amplitude {w[name]['amplitude']} cm, frequency {w[name]['frequency']} Hz", "fixed": ""}[
        w[name]["motion"]] for name in WALLS]
    lines += [f"Options:  {', '.join(f'{k} = {v}' for k, v in scene['options'].items())}",
              f"Run:      {run['steps']} steps of dt = {run['dt']} s; a sample every {run['sample_every']} steps, "
              f"a snapshot every {run['snapshot_every']}",
              "", f"{WRITTEN_BY}{command}", "",
              f"Run it (OUT, the first argument, is the run directory it writes; default {shlex.quote(out_name)}):",
              f"    unshare -rn yade {script} OUT",
              "        GUI: shows the discs, writes OUT after the last step (in a private network namespace:",
              "        see below)",
              f"    yade -n -x {script} OUT",
              "        no GUI, exits at the end (status 1 when the run fails)",
              f"    unshare -rn yade -n -x {script} OUT",
              "        no GUI, in a private network namespace: the yade launcher always opens a Python prompt",
              "        (port 9000) and an XMLRPC server (port 21000, no authentication) on 0.0.0.0",
              f"    /usr/bin/python3 {script} OUT",
              "        YADE imported as a module: no launcher, no network servers",
              "OUT holds meta.json and series.npz in the format of reference/outputs.py (written atomically; a",
              "complete OUT is never overwritten); read it with 'python3 -m compare summary OUT'.",
              "",
              "Sections: code (carried from the project), parameters, materials, bodies, engines, sampling, run "
              "and output."]
    return docstring("\n".join(lines) + "\n")


def generate(scene: dict, law: str, packing: dict, seed, command: str, name: str = "scene.py") -> str:
    """The text of the script for ``scene`` with ``law`` from ``packing`` (arrays radius (N,), pos and vel
    (N, 2) and provenance), to be saved as ``name``; raises BadInput when a value cannot be written as a
    literal, ScriptError when the text does not compile or imports the project."""
    mat = materials_for(scene, law)
    mass = disc_masses(packing["radius"], scene["particles"]["density"], scene["options"]["mass"])
    meta = scene_meta(scene, law, seed, packing, mat if law == "hertz-mindlin" else None)
    del meta["scene"]                                   # the script adds SCENE itself
    meta["cli"] = command
    out_name = f"{scene['name']}-{law}-run"
    template, code = TEMPLATE.read_text(), carried_code(law)
    text = string.Template(template).substitute(
        header=header(scene, law, packing, seed, out_name, command, name), code=code, imports=imports_text(code, template),
        law=literal(law), seed=literal(seed), steps=literal(scene["run"]["steps"]), scene=literal(scene),
        materials=materials_text(mat, scene["particles"]["density"], law), walls=walls_text(scene),
        discs=discs_text(packing, mass), engines=engines_text(scene, law, mat), dt=literal(scene["run"]["dt"]),
        default_out=literal(out_name), meta=literal(meta), hook="hook" if law == "lee1993" else "None")
    try:
        compile(text, name, "exec")
    except (SyntaxError, ValueError) as err:          # ValueError: a NUL byte in the source
        raise ScriptError(f"the generated script does not compile: {err}") from None
    if project_imports(text):
        raise ScriptError("the generated script imports the project")
    return text


# -- the command ------------------------------------------------------------------------------------------------
def check_script_path(out: Path) -> None:
    """A ``.py`` file (the yade launcher runs only those) in a writable directory; raises BadInput."""
    if out.suffix != ".py":
        raise BadInput(f"--out {out}: a script's name must end in .py (the yade launcher runs only those)")
    if out.is_dir():
        raise BadInput(f"--out {out} is a directory")
    parent = out.absolute().parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise BadInput(f"--out {out}: cannot write in {parent}")


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` through a hidden temporary file beside ``path`` and a rename."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")         # what Python reads a source file as
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def head(path: Path, size: int = 65536) -> str:
    """The first ``size`` bytes of a file as text (undecodable bytes replaced)."""
    with open(path, "rb") as fh:
        return fh.read(size).decode("utf-8", "replace")


def script_command(args) -> int:
    """``script``: returns the exit status."""
    try:
        if args.out is None:
            raise BadInput("script needs --out FILE.py")
        out = Path(args.out)
        check_script_path(out)
        check_file_output(out, args.force, lambda path: starts_with(path, b'"""') and WRITTEN_BY in head(path))
        law, seed = args.law or DEFAULT_LAW, 1 if args.seed is None else args.seed
        scene = resolve_scene(args.scene, args.set or [], None)
        check_law(scene, law)
        packing, made = obtain_packing(scene, args.packing, seed)
        if not made or scene["particles"]["radii"] == "explicit":
            seed = packing.get("seed")
        text = generate(scene, law, packing, seed, shlex.join(["python3", "-m", "yade_scenes", *sys.argv[1:]]),
                        out.name)
    except (BadInput, OutputRefused) as err:
        sys.stderr.write(f"error: {one_line(str(err))}\n")      # the input's text may hold line breaks
        return EXIT_BAD_INPUT
    except ScriptError as err:
        sys.stderr.write(f"internal error: {one_line(str(err))}\n")
        return EXIT_BAD_INPUT
    try:
        write_atomic(out, text)
    except OSError as err:
        sys.stderr.write(f"error: --out {out}: {err.strerror}\n")
        return EXIT_BAD_INPUT
    print(f"{out}: {scene['name']} yade/{law}, {len(packing['radius'])} discs, {scene['run']['steps']} steps "
          f"(run it: unshare -rn yade -n -x {out} OUT, or /usr/bin/python3 {out} OUT)")
    return 0
