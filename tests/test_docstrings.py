"""One docstring dialect: prose, as the project writes it (style guide in the lead's notes).

A public module, class, function or method documents its arguments in sentences ("positions
(n, 2) m of the live robots; ..."), not in Google sections (`Args:`, `Returns:`, ...), NumPy
sections (a heading underlined with dashes) or reST fields (`:param x:`). ruff has no rule
that forbids sections, so this test is the lint rule; ruff.toml selects the pydocstyle rules
that fit the dialect.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SKIPPED_DIRS = {".venv", "build", "install", "log", ".git"}

SECTIONS = (
    "Args|Arguments|Parameters|Params|Keyword Args|Keyword Arguments|Other Parameters|"
    "Returns|Return|Yields|Yield|Raises|Warns|Attributes|Examples?|Notes?|Todo|See Also"
)
GOOGLE = re.compile(rf"^\s*(?:{SECTIONS}):\s*$", re.MULTILINE)
NUMPY = re.compile(rf"^\s*(?:{SECTIONS})\s*\n\s*-{{3,}}\s*$", re.MULTILINE)
REST = re.compile(r"^\s*:(?:param|type|returns?|rtype|raises?)\b[^:]*:", re.MULTILINE)


def python_files() -> list[Path]:
    files = []
    for path in sorted(ROOT.rglob("*.py")):
        relative = path.relative_to(ROOT)
        if not SKIPPED_DIRS & set(relative.parts):
            files.append(path)
    return files


def public_docstrings(source: str) -> list[tuple[str, int, str]]:
    """(name, line, docstring) of the module and of every public class, function and method
    (names without a leading underscore, and __init__)."""
    tree = ast.parse(source)
    found = [("module", 1, ast.get_docstring(tree) or "")]
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            public = not node.name.startswith("_") or node.name == "__init__"
            if public and ast.get_docstring(node):
                found.append((node.name, node.lineno, ast.get_docstring(node)))
    return found


def dialect_errors(source: str) -> list[str]:
    errors = []
    for name, line, text in public_docstrings(source):
        for kind, pattern in (("Google", GOOGLE), ("NumPy", NUMPY), ("reST", REST)):
            match = pattern.search(text)
            if match:
                errors.append(f"line {line} {name}: {kind} section {match.group().strip()!r}")
    return errors


@pytest.mark.parametrize("path", python_files(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_docstrings_are_prose(path):
    errors = dialect_errors(path.read_text())
    assert not errors, "; ".join(errors)


def test_sections_are_found():
    source = '''
def f(x):
    """Do it.

    Args:
        x: a thing.
    """

def g(x):
    """Do it.

    Returns
    -------
    int
    """

def h(x):
    """Do it.

    :param x: a thing.
    """

def _private(x):
    """Args:
        x: allowed in private helpers.
    """

def prose(x):
    """Return x; x (n, 2) m, the positions. Arguments in sentences are fine."""
'''
    assert [e.split(":")[0] for e in dialect_errors(source)] == [
        "line 2 f",
        "line 9 g",
        "line 17 h",
    ]
