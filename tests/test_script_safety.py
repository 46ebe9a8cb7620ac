"""``python3 -m yade_scenes script``: a scene is data. Whatever text a scene, an override, a packing file or the
command line holds, the generated script has the statements of a benign scene's script, the same comments,
and literals that evaluate back to the text exactly.

Checked on the script's AST with every string constant replaced (so only the structure is compared), on its
comment tokens, and by evaluating its literals. Generating a script needs no YADE.
"""
import ast
import io
import subprocess
import tokenize
from functools import partial

import pytest
from hypothesis import given, settings, strategies as st

from reference.packing import make_packing, save_packing
from reference.scenes import load_scene
from tests.support.cli import ROOT, python_m, run_module
from yade_scenes.script import generate

SMALL = {"box.n": 5, "box.width": 1.0}            # a packing of 5 discs settles in seconds
LAWS = ("lee1993", "hertz-mindlin")
HOSTILE = [
    "two\nlines", "carriage\rreturn", "crlf\r\n", "nul\x00byte", '"""', "'''", 'x"""\nimport os\n"""',
    "x'''\nimport os\n'''", "# not a comment", "\\", "ends in a backslash\\", "\\n stays two characters",
    "line\u2028separator", "paragraph\u2029separator", "next\x85line", "\x0b\x0c\x1c\x1d\x1e\t",
    "__import__('os').system('echo owned')", "x\n__import__('os').system('echo owned')\n#",
    "{} {0} {scene} {{", "$header ${code} $$ $", "\\N{BULLET} \\x41 \\u0041", 'a "quote', "é π γ 中文 \U0001f600",
    "\ud7ff\ue000\ufffe", "",
]


@pytest.fixture(scope="module")
def packing():
    return make_packing(load_scene("asym-shear", SMALL), 1)


def script_of(packing, law="lee1993", command="python3 -m yade_scenes script asym-shear", seed=1, **texts) -> str:
    """The script of the small asym-shear scene with ``texts`` (name, description) set."""
    scene = load_scene("asym-shear", {**SMALL, **texts})
    return generate(scene, law, packing, seed, command)


def shape(text: str) -> str:
    """The script's AST dump with every string constant replaced: its statements, names and numbers."""
    class Blank(ast.NodeTransformer):
        def visit_Constant(self, node):
            return ast.Constant("S") if isinstance(node.value, str) else node
    return ast.dump(Blank().visit(ast.parse(text)))


def comments(text: str) -> list[str]:
    return [t.string for t in tokenize.generate_tokens(io.StringIO(text).readline) if t.type == tokenize.COMMENT]


def assigned(text: str, name: str):
    """The literal value assigned to ``name`` at the top level of the script."""
    for node in ast.parse(text).body:
        if isinstance(node, ast.Assign) and [getattr(t, "id", None) for t in node.targets] == [name]:
            return ast.literal_eval(node.value)
    raise AssertionError(f"the script assigns no {name}")


@pytest.fixture(scope="module")
def benign(packing):
    """law -> (AST shape, comments) of the script of a benign scene."""
    out = {}
    for law in LAWS:
        text = script_of(packing, law, name="plain", description="plain text")
        out[law] = (shape(text), comments(text))
    return out


def check(text: str, benign_law: tuple, name: str, description: str, command: str | None = None) -> None:
    """The script has the benign structure and comments, and its literals give the texts back."""
    compile(text, "scene.py", "exec")
    assert shape(text) == benign_law[0]
    assert comments(text) == benign_law[1]
    scene = assigned(text, "SCENE")
    assert (scene["name"], scene["description"]) == (name, description)
    assert ast.get_docstring(ast.parse(text), clean=False).startswith(f"{name}: {description}\n")
    if command is not None:
        assert assigned(text, "META")["cli"] == command


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("hostile", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_text_stays_data(packing, benign, law, hostile):
    text = script_of(packing, law, command=f"python3 -m yade_scenes script {hostile}", name=f"n{hostile}",
                     description=hostile)
    check(text, benign[law], f"n{hostile}", hostile, f"python3 -m yade_scenes script {hostile}")


@settings(max_examples=60, deadline=None, derandomize=True)
@given(name=st.text(max_size=20), description=st.lists(st.sampled_from(HOSTILE) | st.text(max_size=8),
                                                       max_size=5).map("".join))
def test_generated_text_stays_data(packing, benign, name, description):
    check(script_of(packing, name=name, description=description), benign["lee1993"], name, description)


def test_hostile_packing_information_stays_data(packing):
    """A packing file's information (its seed, its provenance strings) comes from someone else too; compared
    with a benign string seed, since an integer seed is another constant."""
    texts = [script_of({**packing, "seed": seed, "made_by": seed}, seed=seed, name="plain", description="plain")
             for seed in ("1\nimport os'''\n", "plain")]
    assert shape(texts[0]) == shape(texts[1]) and comments(texts[0]) == comments(texts[1])
    assert assigned(texts[0], "SEED") == "1\nimport os'''\n"


@pytest.fixture(scope="module")
def packing_file(packing, tmp_path_factory):
    path = tmp_path_factory.mktemp("packing") / "p.npz"
    save_packing(path, packing)
    return path


cli = partial(run_module, "yade_scenes", "script", timeout=120)


def test_scene_file_with_hostile_text_gives_a_safe_script(tmp_path, packing_file):
    """End to end: a TOML scene file (escaped newline, triple quotes, code) and a --set override, against the
    same file with plain text."""
    texts = []
    for name, description in [("n\\n__import__('os').system('echo owned')", 'd\\"\\"\\"\\nimport os\\r\\u2028#'),
                              ("plain", "plain")]:
        scene_file = tmp_path / f"{len(texts)}.toml"
        scene_file.write_text(f'name = "{name}"\ndescription = "{description}"\n[box]\nwidth = 1.0\nn = 5\n')
        out = tmp_path / f"{len(texts)}.py"
        override = 'description="x\\n$code {}"' if not texts else 'description="plain"'
        r = cli(scene_file, "--law", "lee1993", "--packing", packing_file, "--set", override, "--out", out)
        assert r.returncode == 0, r.stderr
        texts.append(out.read_text(encoding="utf-8"))
    assert shape(texts[0]) == shape(texts[1]) and comments(texts[0]) == comments(texts[1])
    assert assigned(texts[0], "SCENE")["description"] == "x\n$code {}"
    assert assigned(texts[0], "SCENE")["name"] == "n\n__import__('os').system('echo owned')"


@pytest.mark.parametrize("override", ["a\nimport os=1", "contact.si\rde.mu=1", 'options.normal="literal\\nimport os"',
                                      'box.n="5\\nimport os"'])
def test_hostile_keys_and_values_are_refused_in_one_line(tmp_path, packing_file, override):
    out = tmp_path / "s.py"
    r = cli("asym-shear", "--packing", packing_file, *[w for k, v in SMALL.items() for w in ("--set", f"{k}={v}")], "--set",
            override, "--out", out)
    assert r.returncode == 2 and r.stderr.startswith("error: "), r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not out.exists()


def test_an_explicit_start_gives_a_script(tmp_path):
    """A scene that gives its discs (particles.radii = 'explicit', used as given) is scripted too: its
    packing record has no settling energy (None, a literal; it was NaN, which no literal carries)."""
    scene = tmp_path / "two.toml"
    scene.write_text('name = "two"\ndescription = "two discs"\n[box]\nwidth = 3.0\nn = 2\n[particles]\n'
                     'radii = "explicit"\npos = [[1.0, 0.1], [2.0, 0.1]]\nradius = [0.1, 0.1]\nmin = 0.1\n'
                     'max = 0.1\nmean = 0.1\n[packing]\nas_given = "two discs at rest"\n[run]\nsteps = 100\n')
    out = tmp_path / "two.py"
    done = subprocess.run(python_m("yade_scenes", "script", scene, "--out", out), cwd=tmp_path,
                          capture_output=True, text=True, env={"PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    packing_record = assigned(out.read_text(), "META")["packing"]
    assert packing_record["as_given"] == "two discs at rest" and packing_record["ke_per_particle"] is None
