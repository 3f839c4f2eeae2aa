"""Pages and tables the code produces, made when the site is built (``mkdocs build``):

- ``settings.md``: every scenario's settings, the listing of ``cablesim settings``;
- ``commands/NAME.md``: one page per command, its usage from its argparse parser;
- ``changelog.md``: CHANGELOG.md;
- in any page, ``<!-- settings: CONTROLLER -->`` (that controller's ``controller.*`` settings
  in each scenario of its robot), ``<!-- scenarios -->`` (the scenario list),
  ``<!-- command-links -->`` and ``<!-- include: PATH -->`` (a file under ``docs/``, such as a
  benchmark's table, which its script writes; a missing file fails the build)."""

from __future__ import annotations

import re
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
SEE_ALSO = {  # command -> the page that explains it
    "list": ("Command line", "../cli.md"),
    "run": ("Seeing a run", "../seeing-a-run.md"),
    "plot": ("Seeing a run", "../seeing-a-run.md"),
    "settings": ("Settings of every scenario", "../settings.md"),
    "workspace": ("Sensing and the workspace", "../sensing-and-workspace.md"),
    "train-fk": ("Sensing and the workspace", "../sensing-and-workspace.md"),
    "sweep": ("Sweeps and robustness", "../sweeps.md"),
    "robustness": ("Sweeps and robustness", "../sweeps.md"),
}


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def settings_table(rows: list[dict], prefix: str = "") -> list[str]:
    """The rows as a Markdown table in a ``settings`` block (its style: docs/stylesheets);
    keys shown without ``prefix``, which the first column's head names."""
    key = f"key ({prefix}…)" if prefix else "key"
    lines = ['<div class="settings" markdown>', "", f"| {key} | value | unit | allowed | meaning |"]
    lines.append("|---|---|---|---|---|")
    for row in rows:
        value = f"`{row['value']}`" if row["value"] else ""
        name = row["key"].removeprefix(prefix)
        allowed = row["allowed"].replace("|", "|\u200b")  # a line may break after each choice
        cells = [f"`{name}`", value, row["unit"], allowed, row["meaning"]]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return lines + ["", "</div>"]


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
        lines += [f"## {name}", "", f"Robot `{listing['robot']}`, controller `{listing['controller']}`.", ""]
        lines += settings_table(listing["rows"]) + [""]
    return "\n".join(lines)


def controller_settings(controller: str) -> str:
    """The controller's ``controller.*`` rows in each scenario of its robot, scenarios with
    the same rows sharing one table."""
    import cablesim

    robot = cablesim.controllers()[controller]
    groups: dict[tuple, list[str]] = {}
    for name, scenario in cablesim.scenarios().items():
        if scenario.robot != robot:
            continue
        rows = [r for r in cablesim.settings(name, controller)["rows"] if r["section"] == "controller"]
        groups.setdefault(tuple(tuple(sorted(r.items())) for r in rows), []).append(name)
    out = []
    for rows_key, names in groups.items():
        rows = [dict(r) for r in rows_key]
        where = ", ".join(f"`{n}`" for n in names)
        out += [f"In {where} (`cablesim settings {names[0]} --controller {controller}`):", ""]
        out += (settings_table(rows, "controller.") if rows else ["(no settings)"]) + [""]
    return "\n".join(out)


def scenario_table() -> str:
    import cablesim

    lines = ["| scenario | robot | duration | default controller | what |", "|---|---|---|---|---|"]
    for name, s in cablesim.scenarios().items():
        cells = [f"`{name}`", s.robot, f"{s.duration:g} s", f"`{s.default_controller}`", s.description]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(lines)


def _commands():
    from cablesim.commands import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")  # noqa: SLF001
    helps = {a.dest: a.help for a in sub._choices_actions}  # noqa: SLF001
    return [(name, command, helps.get(name, "")) for name, command in sub.choices.items()]


def _command_page(name: str, command, summary: str) -> str:
    title, link = SEE_ALSO.get(name, ("Command line", "../cli.md"))
    return "\n".join([
        f"# cablesim {name}", "", f"{summary[:1].upper()}{summary[1:]}.", "",
        "Generated from the argparse parser when the site is built.", "",
        "```text", command.format_help().rstrip(), "```", "",
        f"More: [{title}]({link}); every command: [Command line](../cli.md).", "",
    ])  # fmt: skip


def on_files(files, config):
    files.append(File.generated(config, "settings.md", content=_settings_page()))
    files.append(File.generated(config, "changelog.md", content=(ROOT / "CHANGELOG.md").read_text()))
    for name, command, summary in _commands():
        page = _command_page(name, command, summary)
        files.append(File.generated(config, f"commands/{name}.md", content=page))
    return files


def _include(match: re.Match) -> str:
    path = DOCS / match.group(1).strip()
    if not path.is_file():
        raise FileNotFoundError(f"<!-- include: {match.group(1)} -->: {path} is missing (run its script)")
    return path.read_text()


def on_page_markdown(markdown, page, config, files):
    markdown = re.sub(r"<!-- include: (\S+) -->", _include, markdown)
    markdown = re.sub(r"<!-- settings: (\S+) -->", lambda m: controller_settings(m.group(1)), markdown)
    if "<!-- scenarios -->" in markdown:
        markdown = markdown.replace("<!-- scenarios -->", scenario_table())
    if "<!-- command-links -->" in markdown:
        links = "\n".join(f"- [`cablesim {n}`](commands/{n}.md): {h}" for n, _, h in _commands())
        markdown = markdown.replace("<!-- command-links -->", "\n" + links)
    return markdown
