"""Fixtures of the browser tests: Debian's chromium driven by Playwright, and the explorer
served by a real process, one of each per module.

Every test here is skipped, saying why, where Debian's chromium or Playwright is missing.
A module that sets ``VIZ = False`` is served without the live 3D view (faster to start,
one process fewer on a loaded machine).
"""

import importlib.util
from pathlib import Path

import pytest

from tests.ui_helpers import CHROMIUM_ARGS, chromium, running_server

HERE = Path(__file__).resolve().parent


def _missing() -> str | None:
    """Why the browser tests cannot run here, or None."""
    if chromium() is None:
        return "Debian chromium is not installed (apt-get install chromium)"
    if importlib.util.find_spec("playwright") is None:
        return "Playwright is not installed (pip install playwright)"
    return None


def pytest_collection_modifyitems(config, items):
    reason = _missing()
    if reason is None:
        return
    for item in items:
        if HERE in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.skip(reason=reason))


@pytest.fixture(scope="module")
def server(request):
    with running_server(viz=getattr(request.module, "VIZ", True)) as s:
        yield s


@pytest.fixture(scope="module")
def browser():
    reason = _missing()
    if reason is not None:
        pytest.skip(reason)
    playwright = pytest.importorskip("playwright.sync_api")
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=CHROMIUM_ARGS, headless=True)
        yield b
        b.close()
