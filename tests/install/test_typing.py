"""The type checker's configuration: it covers every package, and every ignore says why.

``make lint`` (and so ``make test``) runs ``mypy`` with ``[tool.mypy]`` of
``pyproject.toml``; these checks keep that configuration honest without running it again.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())
IGNORE = re.compile(r"#\s*type:\s*ignore(?P<codes>\[[^\]]*\])?(?P<rest>.*)")


def test_mypy_checks_every_top_level_package():
    packages = {p.split(".")[0] for p in CONFIG["tool"]["setuptools"]["packages"]}
    assert set(CONFIG["tool"]["mypy"]["files"]) == packages == {"gaitcore", "server"}


def test_unneeded_ignores_are_errors_and_mypy_is_a_test_dependency():
    mypy = CONFIG["tool"]["mypy"]
    assert mypy["warn_unused_ignores"] is True
    assert "ignore-without-code" in mypy["enable_error_code"]
    assert any(re.match(r"mypy\b", r) for r in CONFIG["project"]["optional-dependencies"]["test"])


def test_lint_runs_mypy():
    recipe = re.search(r"^lint:.*?\n((?:\t.*\n)+)", (ROOT / "Makefile").read_text(), re.M)
    assert recipe is not None and "-m mypy" in recipe.group(1)


def _has_reason(lines: list[str], i: int) -> bool:
    """A reason follows the ignore on its line, or is a comment just above the statement
    (or above the run of ignored lines it belongs to)."""
    if IGNORE.search(lines[i]).group("rest").strip().lstrip("#").strip():
        return True
    j = i - 1
    while j >= 0 and IGNORE.search(lines[j]):
        j -= 1
    return any(lines[k].lstrip().startswith("#") for k in (j, j - 1) if k >= 0)


def test_every_type_ignore_names_its_error_and_says_why():
    missing = []
    for path in sorted([*ROOT.glob("gaitcore/**/*.py"), *ROOT.glob("server/**/*.py")]):
        lines = path.read_text().splitlines()
        for i, line in enumerate(lines):
            m = IGNORE.search(line)
            if m and not (m.group("codes") and _has_reason(lines, i)):
                missing.append(f"{path.relative_to(ROOT)}:{i + 1}")
    assert not missing, f"type: ignore without an error code or a reason: {missing}"
