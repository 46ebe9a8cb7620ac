"""The toolkit as an installed package (``pyproject.toml``): built offline, without build isolation, into a fresh
venv that sees Debian's packages (numpy, scipy, YADE), both editable and as a regular wheel; its console scripts
(lee-reference, lee-yade, lee-compare) run from a directory outside the repository and find their data files
(scene presets and sweeps, yade-batch tables, the YADE script template, the measured hook cost) where the
package is installed. The build runs in a copy of the repository's files in a temporary directory, so nothing
(``*.egg-info``, ``build/``) is left in the checkout. About 15 s."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYTHON = "/usr/bin/python3" if Path("/usr/bin/python3").exists() else sys.executable  # Debian's, with YADE
SCRIPTS = ("lee-reference", "lee-yade", "lee-compare")
PACKAGES = ("reference", "yade_scenes", "compare")


def quiet_env() -> dict:
    """No index, no cache, no user pip configuration, no PYTHONPATH pointing back into the checkout."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PIP_", "PYTHON"))}
    env.update(PIP_NO_INDEX="1", PIP_NO_CACHE_DIR="1", PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_CONFIG_FILE=os.devnull,
               PYTHONDONTWRITEBYTECODE="1")
    return env


def missing_tools() -> str:
    """Why a venv with pip and setuptools cannot be made here ('' when it can)."""
    for module, package in (("venv", "python3-venv"), ("ensurepip", "python3-venv"), ("pip", "python3-pip"),
                            ("setuptools", "python3-setuptools")):
        if subprocess.run([PYTHON, "-c", f"import {module}"], capture_output=True).returncode:
            return f"{PYTHON} lacks the module {module} (Debian package {package}; make setup installs it)"
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        return "git or the repository's .git is missing (the build copies the files git knows)"
    return ""


def project_files() -> list[str]:
    """The files git knows (tracked, and new ones not ignored) that exist in the working tree."""
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                         capture_output=True, check=True).stdout.decode()
    return sorted({f for f in out.split("\0") if f and (ROOT / f).is_file()})


BEFORE: list[str] = []  # build outputs already in the checkout (e.g. of the README's editable install there)


def build_outputs() -> list[str]:
    return sorted(p.name for p in ROOT.iterdir() if p.name.endswith(".egg-info") or p.name == "build")


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Path:
    """A copy of the project's files (no build outputs, no caches) to build from."""
    why = missing_tools()
    if why:
        pytest.skip(why)
    BEFORE.extend(build_outputs())
    src = tmp_path_factory.mktemp("install") / "src"
    for name in project_files():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, src / name)
    assert (src / "pyproject.toml").is_file()
    return src


def install(source: Path, venv: Path, editable: bool) -> Path:
    subprocess.run([PYTHON, "-m", "venv", "--system-site-packages", str(venv)], check=True, env=quiet_env(),
                   capture_output=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--no-index"]
    done = subprocess.run(pip + (["-e", str(source)] if editable else [str(source)]), env=quiet_env(),
                          cwd=venv, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return venv


@pytest.fixture(scope="module", params=["wheel", "editable"])
def venv(request, source, tmp_path_factory) -> tuple[Path, str]:
    return install(source, tmp_path_factory.mktemp(f"venv-{request.param}"), request.param == "editable"), request.param


@pytest.fixture
def outside(tmp_path) -> Path:
    """A working directory away from the checkout and the copy."""
    work = tmp_path / "work"
    work.mkdir()
    return work


def call(venv: Path, cwd: Path, *argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(venv / "bin" / argv[0]), *argv[1:]], cwd=cwd, env=quiet_env(), capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("script", SCRIPTS)
def test_each_console_script_prints_its_usage(venv, outside, script):
    done = call(venv[0], outside, script, "--help")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage:"), done.stdout[:200]


def test_the_packages_come_from_the_install_with_their_data_files(venv, source, outside):
    where, mode = venv
    probe = ("import json, compare.measured as m, reference.scenes as s, yade_scenes.script as y, "
             "yade_scenes.batch.tables as t, importlib.util as u\n"
             "print(json.dumps({'files': [str(m.MEASURED), str(y.TEMPLATE)] + [str(p) for p in t.committed_tables().values()]"
             " + [str(p) for p in sorted(s.PRESETS.glob('*.toml')) + sorted(s.SWEEPS.glob('*.toml'))],"
             " 'modules': [u.find_spec(n).origin for n in ('reference', 'yade_scenes', 'compare')],"
             " 'tests': u.find_spec('tests') is not None}))")
    done = subprocess.run([str(where / "bin" / "python"), "-c", probe], cwd=outside, env=quiet_env(),
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    found = json.loads(done.stdout)
    home = source if mode == "editable" else where  # editable: the copy it was installed from; else the venv
    for path in found["modules"] + found["files"]:
        assert Path(path).is_file(), path
        assert Path(path).resolve().is_relative_to(home.resolve()), path
    in_checkout = [p for d in ("presets", "sweeps") for p in (ROOT / "reference" / "scenes" / d).glob("*.toml")]
    assert len(found["files"]) == 2 + 3 + len(in_checkout), found["files"]  # + tables, presets and sweeps
    assert not found["tests"], "the tests/ package must not be installed"


def test_real_commands_run_outside_the_repository(venv, outside):
    where = venv[0]
    listing = call(where, outside, "lee-reference", "list")
    assert listing.returncode == 0, listing.stderr
    names = {line.split("\t")[0]: line.split("\t")[1] for line in listing.stdout.splitlines() if "\t" in line}
    assert names.get("asym-shear") == "scene" and names.get("sweep-v-s") == "sweep", listing.stdout
    assert call(where, outside, "lee-yade", "list").stdout == listing.stdout
    table = call(where, outside, "lee-yade", "batch-table", "sweep-v-s", "--out", "t.table")
    assert table.returncode == 0 and (outside / "t.table").is_file(), table.stderr
    script = call(where, outside, "lee-yade", "script", "asym-shear", "--out", "scene.py")  # the installed template
    assert script.returncode == 0 and (outside / "scene.py").is_file(), script.stderr
    bad = call(where, outside, "lee-reference", "run", "no-such-scene", "--out", "r")  # the function's status is the exit code
    assert bad.returncode == 2 and "unknown scene" in bad.stderr, (bad.returncode, bad.stderr)
    compare = call(where, outside, "lee-compare", "--help")
    assert compare.returncode == 0 and "reproduce" in compare.stdout
    assert sorted(p.name for p in outside.iterdir()) == ["scene.py", "t.table"]


def test_building_leaves_nothing_in_the_checkout(venv):
    assert build_outputs() == BEFORE
