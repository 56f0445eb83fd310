"""The package's layout is its architecture: data flows one way (paper Fig. 3), so a module
imports only from its own stage or earlier ones, and the command line only from the library."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "hhm_cli"
STAGE = {
    "errors": 0,
    "atomic": 0,
    "native": 0,
    "__init__": 0,
    "model": 1,
    "build": 2,
    "fitting": 2,
    "mapping": 3,
    "io": 4,
    "evaluation": 4,
    "view": 4,
    "cli": 5,
    "__main__": 6,
}
"""Foundation, hand descriptions and kinematics, the offline build, the online mapping, the
edges (files, service, evaluation, pictures), the command line."""

WITHIN_MODEL = {
    "weights": 0,
    "threads": 0,
    "fk_small": 0,
    "hand_file": 0,
    "coupling": 1,
    "kinematics": 1,
    "ik": 2,
    "pair_file": 2,
    "hand_init": 2,
    "pair_init": 2,
    "jointmap": 3,
}
"""Inside model/: hand files below the kinematics, pair files above it (they check joint
names that model files only give through the kinematics). This is the order that broke the
old hands <-> kinematics import circle."""


def _imports(path: Path) -> list[str]:
    """Every hhm_cli module a file imports, at the top or inside a function."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("hhm_cli"):
            out.append(node.module)
        elif isinstance(node, ast.Import):
            out += [a.name for a in node.names if a.name.startswith("hhm_cli")]
    return out


def test_no_module_imports_a_later_stage():
    files = list(PACKAGE.rglob("*.py"))
    assert len(files) > 30
    wrong = []
    for path in files:
        mine = path.relative_to(PACKAGE).parts[0].removesuffix(".py")
        for module in _imports(path):
            parts = module.split(".")
            theirs = parts[1] if len(parts) > 1 else "__init__"
            if STAGE[theirs] > STAGE[mine]:
                wrong.append(f"{path.relative_to(PACKAGE)} imports {module}")
    assert wrong == []


def test_hand_files_sit_below_the_kinematics():
    wrong = []
    for path in (PACKAGE / "model").glob("*.py"):
        mine = WITHIN_MODEL.get(path.stem)
        if mine is None:
            continue
        for module in _imports(path):
            parts = module.split(".")
            if parts[1:2] == ["model"] and WITHIN_MODEL.get(parts[2], -1) > mine:
                wrong.append(f"model/{path.name} imports {module}")
    assert wrong == []


def test_the_command_line_imports_only_errors_at_the_top():
    """Heavy modules (numpy, pinocchio, numba, zenoh) load inside the commands that need them,
    so `hhm --help` starts fast: the command modules' top-level imports are the standard
    library, typer, the error root and one another."""
    files = sorted((PACKAGE / "cli").glob("*.py"))
    assert len(files) >= 5
    for path in files:
        tree = ast.parse(path.read_text())
        top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
        modules = [n.module if isinstance(n, ast.ImportFrom) else n.names[0].name for n in top]
        project = {m for m in modules if m and m.startswith("hhm_cli")}
        assert project <= {"hhm_cli", "hhm_cli.errors", "hhm_cli.cli", "hhm_cli.cli.common"}, path
        assert not {"numpy", "pinocchio", "numba", "zenoh", "scipy"} & set(modules), path


def test_listing_the_shipped_files_loads_no_kinematics():
    """`hhm hands` lists files: it must not import Pinocchio or numba (seconds of start-up)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from hhm_cli.cli import app\n"
        "result = CliRunner().invoke(app, ['hands'])\n"
        "assert result.exit_code == 0 and 'paradigmatic_ubhand.yaml' in result.stdout\n"
        "print(sorted(m for m in ('pinocchio', 'numba', 'scipy') if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


@pytest.mark.parametrize(
    "args",
    [
        ["hand", "show", "hands/ubhand.yaml"],
        ["hand", "show", "hands/allegro_right.yaml"],
        ["pair", "show", "hands/paradigmatic_ubhand.yaml"],
    ],
)
def test_showing_a_hand_or_pair_compiles_nothing(args):
    """`hand show` and `pair show` map nothing: they must not load numba (which compiles, or
    loads compiled code, for over half a second) or SciPy; Pinocchio gives them the FK."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from hhm_cli.cli import app\n"
        f"result = CliRunner().invoke(app, {args!r})\n"
        "assert result.exit_code == 0, result.output\n"
        "print(sorted(m for m in ('numba', 'scipy') if m in sys.modules))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
