"""What building the docs site needs beyond the docs extra: KaTeX (docs/hooks/katex_assets.py)."""

import os
import sys
from pathlib import Path

import pytest

HOOKS = Path(__file__).resolve().parents[1] / "docs" / "hooks"


def need_katex() -> None:
    """Skip where KaTeX is not installed (apt install libjs-katex); under CI, whose script
    installs it, its absence is a failure."""
    sys.path.insert(0, str(HOOKS))
    import katex_assets

    try:
        katex_assets.katex_dir()
    except Exception as exc:  # mkdocs' PluginError: one line saying what to install
        if os.environ.get("CI"):
            pytest.fail(f"CI must install KaTeX: {exc}")
        pytest.skip(str(exc))
