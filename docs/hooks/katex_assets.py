"""KaTeX in the built site, so that its math (``pymdownx.arithmatex``) renders offline and with
no CDN: the release's ``katex.min.js``, ``katex.min.css`` and fonts are copied into
``assets/katex/`` of the site when it is built.

Where they come from, the first that exists:

- ``CABLESIM_KATEX_DIR``: a KaTeX ``dist`` folder (for example the ``package/dist`` of
  ``npm pack katex``, unpacked);
- Debian's ``libjs-katex`` package (``apt install libjs-katex``), which ``.ci/run`` installs.

A build that finds neither fails with one line that says what to install."""

from __future__ import annotations

import os
from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

DEBIAN_KATEX = Path("/usr/share/javascript/katex")
TARGET = "assets/katex"
FILES = ("katex.min.js", "katex.min.css")


def katex_dir() -> Path:
    """The KaTeX dist folder the site's assets are copied from."""
    override = os.environ.get("CABLESIM_KATEX_DIR")
    candidates = [Path(override)] if override else [DEBIAN_KATEX]
    for folder in candidates:
        if all((folder / name).is_file() for name in FILES) and (folder / "fonts").is_dir():
            return folder
    where = f"CABLESIM_KATEX_DIR={override}" if override else str(DEBIAN_KATEX)
    raise PluginError(
        f"KaTeX not found at {where}: apt install libjs-katex, or set CABLESIM_KATEX_DIR to the "
        "dist folder of the katex npm package (katex.min.js, katex.min.css, fonts/)"
    )


def on_files(files, config):
    source = katex_dir()
    paths = [source / name for name in FILES]
    paths += sorted(p for p in (source / "fonts").iterdir() if p.suffix == ".woff2")
    for path in paths:
        relative = path.relative_to(source).as_posix()
        files.append(File.generated(config, f"{TARGET}/{relative}", content=path.read_bytes()))
    return files
