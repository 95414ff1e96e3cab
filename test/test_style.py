"""Linters the ROS way (ros2/demos test_flake8): the code passes flake8 at 99 columns, and the
science core imports no rclpy; modules and functions stay short."""
import subprocess
import sys

from grf_modal.ros.procs import ROOT


def test_flake8():
    out = subprocess.run([sys.executable, '-m', 'flake8', 'grf_modal', 'test', 'bench',
                          'examples'], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout


def test_core_modules_import_no_rclpy():
    """The rule is per folder: everything under grf_modal/ but nodes/ and ros/ is science."""
    core = [p for p in (ROOT / 'grf_modal').rglob('*.py')
            if not {'nodes', 'ros'} & set(p.relative_to(ROOT / 'grf_modal').parts[:-1])]
    assert len(core) > 20
    offenders = [str(p.relative_to(ROOT)) for p in core
                 if 'import rclpy' in p.read_text() or 'from rclpy' in p.read_text()]
    assert offenders == []


# Each folder (or top-level module) of grf_modal and its layer: a module imports only from
# lower layers (or its own folder), so the arrows of the import graph all point down.
LAYERS = {
    0: ('errors', 'median', 'stamps', 'ledger', 'pacing', 'heap'),
    1: ('params', 'model'),
    2: ('fit', 'segment', 'reference'),
    3: ('io', 'lpm'),
    4: ('offline', 'synthetic', 'ros', 'cli_options'),
    5: ('nodes', 'cli', 'api', 'demo'),
}


def test_every_import_points_to_a_lower_layer():
    import ast
    rank = {name: k for k, names in LAYERS.items() for name in names}
    package = ROOT / 'grf_modal'
    upward = []
    for path in package.rglob('*.py'):
        rel = path.relative_to(package)
        if rel.parts == ('__init__.py',):
            continue
        source = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        assert source in rank, f'{rel}: add its folder or module to LAYERS'
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or '').startswith('grf_modal.'):
                target = node.module.split('.')[1]
                if target != source and rank[target] >= rank[source]:
                    upward.append(f'{rel}: {node.module}')
    assert upward == []


def _code_lines(node) -> int:
    """A function's lines, its signature included and its docstring not."""
    import ast
    body = node.body
    doc = body[0] if body and isinstance(body[0], ast.Expr) and isinstance(
        getattr(body[0], 'value', None), ast.Constant) and isinstance(body[0].value.value, str) \
        else None
    lines = node.end_lineno - node.lineno + 1
    return lines - (doc.end_lineno - doc.lineno + 1 if doc else 0)


def test_no_module_over_600_lines_and_no_function_over_80():
    """Lines of code: a function's docstring is not counted."""
    import ast
    long = []
    for path in (ROOT / 'grf_modal').rglob('*.py'):
        source = path.read_text()
        rel = path.relative_to(ROOT)
        if source.count('\n') > 600:
            long.append(f'{rel}: {source.count(chr(10))} lines')
        long += [f'{rel}:{node.lineno} {node.name}: {_code_lines(node)} lines'
                 for node in ast.walk(ast.parse(source))
                 if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
                 and _code_lines(node) > 80]
    assert long == []


# ament_pep257's rules: pydocstyle's pep257 convention with its default ignores.
PEP257 = ['--convention=pep257',
          '--add-ignore=D100,D101,D102,D103,D104,D105,D106,D107,D203,D212,D404']


def test_every_docstring_follows_ament_pep257():
    """The whole package, as ament_pep257 checks a ROS package: one-line summaries ending in a
    period, a blank line before the description, the imperative mood."""
    out = subprocess.run([sys.executable, '-m', 'pydocstyle', *PEP257, 'grf_modal'], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout == '', out.stdout + out.stderr
