"""Headless Chromium for the browser tests (the web viewer, the docs site)."""

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import web_viewer  # noqa: E402


def need_a_browser() -> None:
    """Skip where no browser can be installed; under CI (whose script installs Debian's
    chromium) a missing browser is a failure."""
    reason = None
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        reason = "playwright is not installed (pip install '.[dev]')"
    if reason is None and web_viewer.chromium() is None:
        reason = "no chromium on PATH (apt install chromium)"
    if reason is not None:
        if os.environ.get("CI"):
            pytest.fail(f"CI must install the browser: {reason}")
        pytest.skip(reason)
