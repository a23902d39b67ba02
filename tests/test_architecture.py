"""The package's shape: one-way layers (import-linter), no hidden imports, small modules and functions.

Each rule is checked on the package and, so that the check can be seen to fail for the right
reason, on a deliberately broken example.
"""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "hand_ocp"
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80  # body, docstring excluded
#: The command line imports its subcommands lazily so that ``hand-ocp --help`` stays fast.
LAZY_IMPORTS_ALLOWED = {"cli.py"}


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _lint(cwd):
    return subprocess.run([str(LINT_IMPORTS), "--no-cache"], cwd=cwd, capture_output=True, text=True, env={"PYTHONPATH": str(cwd), "PATH": ""})


def test_layers_contract_is_kept():
    result = _lint(ROOT)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "1 kept, 0 broken" in result.stdout


def test_layers_contract_catches_an_upward_import(tmp_path):
    """A copy of the package whose musculotendon_paths imports the reports layer breaks the contract."""
    shutil.copytree(PACKAGE, tmp_path / "hand_ocp", ignore=shutil.ignore_patterns("__pycache__", "*.toml", "*.cpp"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    module = tmp_path / "hand_ocp" / "musculotendon_paths.py"
    module.write_text(module.read_text().replace("import casadi as ca\n", "import casadi as ca\n\nfrom hand_ocp.reports import markdown  # noqa: F401\n", 1))
    result = _lint(tmp_path)
    assert result.returncode != 0 and "BROKEN" in result.stdout, result.stdout[-2000:]
    assert "hand_ocp.musculotendon_paths -> hand_ocp.reports.markdown" in result.stdout


def test_no_unused_or_undefined_names():
    """pyflakes (through ruff) over the package, tests, benchmarks and notebooks."""
    ruff = Path(sys.executable).with_name("ruff")
    result = subprocess.run([str(ruff), "check", "--no-cache", "hand_ocp", "tests", "benchmarks", "notebooks"], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-3000:]


def function_imports(source):
    """``(line, module)`` of every ``hand_ocp`` import inside a function body."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for inner in ast.walk(node):
                if isinstance(inner, ast.ImportFrom) and (inner.module or "").split(".")[0] == "hand_ocp":
                    found.append((inner.lineno, inner.module))
                elif isinstance(inner, ast.Import) and any(a.name.split(".")[0] == "hand_ocp" for a in inner.names):
                    found.append((inner.lineno, inner.names[0].name))
    return found


def long_functions(source, limit=MAX_FUNCTION_LINES):
    """``(name, body lines)`` of functions whose body (docstring excluded) exceeds ``limit`` lines."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant) and isinstance(body[0].value.value, str):
                body = body[1:]
            if body:
                lines = body[-1].end_lineno - body[0].lineno + 1
                if lines > limit:
                    out.append((node.name, lines))
    return out


def test_no_hand_ocp_import_inside_a_function():
    offenders = {str(p.relative_to(ROOT)): function_imports(p.read_text()) for p in _modules() if p.name not in LAZY_IMPORTS_ALLOWED}
    assert not {k: v for k, v in offenders.items() if v}


def test_the_import_check_sees_a_lazy_import():
    assert function_imports("def f():\n    from hand_ocp import io\n    import numpy\n") == [(2, "hand_ocp")]


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_module_and_function_sizes(path):
    text = path.read_text()
    assert len(text.splitlines()) <= MAX_MODULE_LINES, f"{path.name} has {len(text.splitlines())} lines (limit {MAX_MODULE_LINES})"
    assert not long_functions(text), f"functions longer than {MAX_FUNCTION_LINES} lines: {long_functions(text)}"


def test_the_size_check_sees_a_long_function():
    body = "\n".join(f"    x{k} = {k}" for k in range(MAX_FUNCTION_LINES + 1))
    assert long_functions(f'def f():\n    """Doc\n    string."""\n{body}\n') == [("f", MAX_FUNCTION_LINES + 1)]
    short = "\n".join(f"    x{k} = {k}" for k in range(MAX_FUNCTION_LINES))
    assert long_functions(f'def f():\n    """Doc."""\n{short}\n') == []
