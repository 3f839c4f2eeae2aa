site_name: cablesim
site_description: MuJoCo simulation and model predictive control of a spatial cable robot and an underactuated brachiation robot
docs_dir: docs
theme:
  name: material
  font: false  # no web fonts: the build fetches nothing
  features:
    - navigation.sections
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Command line: cli.md
  - Python API: api.md
  - API reference: reference.md
  - The models: models.md
  - Controllers:
      - Cable robot (iol-lmpc, iol-pd, ctc-tdqp, hold): cable-controllers.md
      - Brachiation NMPC (nmpc): brachiation-nmpc.md
      - Travelling controller (swing-rti): swing-rti.md
      - Settings of every scenario: settings.md
  - Seeing a run: seeing-a-run.md
  - Running reliably: reliability.md
  - Sweeps and robustness: sweeps.md
  - Sensing and the workspace: sensing-and-workspace.md
  - Gymnasium environments: environments.md
  - Extending: extending.md
  - Benchmarks: benchmarks.md
  - Changelog: changelog.md
hooks:
  - docs/hooks/generate.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: null
            show_source: false
            members_order: source
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
exclude_docs: |
  hooks/
