"""Pages and tables the code produces, made when the site is built (``mkdocs build``):
``settings.md`` (every scenario's settings, the listing of ``cablesim settings``), the usage of
every command in ``cli.md`` (from its argparse parser, at ``<!-- cli-usage -->``) and
``changelog.md`` (CHANGELOG.md)."""

from __future__ import annotations

from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[2]


def _settings_page() -> str:
    import cablesim

    lines = [
        "# Settings of every scenario",
        "",
        "Generated from the code when the site is built: the same rows as `cablesim settings`",
        "SCENARIO (each `--set section.key=value`, its value in the scenario, unit, allowed values,",
        "meaning).",
        "",
    ]
    for name in cablesim.scenarios():
        listing = cablesim.settings(name)
        lines += [f"## {name}", "", f"Robot `{listing['robot']}`, controller `{listing['controller']}`.", "",
                  "| key | value | unit | allowed | meaning |", "|---|---|---|---|---|"]  # fmt: skip
        for row in listing["rows"]:
            value = f"`{row['value']}`" if row["value"] else ""
            cells = [f"`{row['key']}`", value, row["unit"], row["allowed"], row["meaning"]]
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
        lines.append("")
    return "\n".join(lines)


def _cli_usage() -> str:
    from cablesim.cli import _build_parser

    parser = _build_parser()
    out = ["## Usage of every command", "", "Generated from the argparse parser when the site is built.", ""]
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")  # noqa: SLF001
    for name, command in sub.choices.items():
        out += [f"### cablesim {name}", "", "```text", command.format_help().rstrip(), "```", ""]
    return "\n".join(out)


def on_files(files, config):
    files.append(File.generated(config, "settings.md", content=_settings_page()))
    files.append(File.generated(config, "changelog.md", content=(ROOT / "CHANGELOG.md").read_text()))
    return files


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri == "cli.md":
        return markdown.replace("<!-- cli-usage -->", _cli_usage())
    return markdown
