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
  - Command line:
      - Overview: cli.md
      - cablesim list: commands/list.md
      - cablesim run: commands/run.md
      - cablesim plot: commands/plot.md
      - cablesim settings: commands/settings.md
      - cablesim workspace: commands/workspace.md
      - cablesim sweep: commands/sweep.md
      - cablesim robustness: commands/robustness.md
      - cablesim train-fk: commands/train-fk.md
      - cablesim import-caspr: commands/import-caspr.md
      - cablesim stiffness: commands/stiffness.md
  - Python API: api.md
  - API reference: reference.md
  - Robots:
      - The cable robot: robots/cable.md
      - Any cable robot: robots/any-cable-robot.md
      - The brachiation robot: robots/brachiation.md
      - On a power line: robots/powerline.md
  - Controllers:
      - iol-lmpc: controllers/iol-lmpc.md
      - iol-pd: controllers/iol-pd.md
      - ctc-tdqp: controllers/ctc-tdqp.md
      - hold: controllers/hold.md
      - nmpc: controllers/nmpc.md
      - swing-rti: controllers/swing-rti.md
      - swing-line: controllers/swing-line.md
      - zero: controllers/zero.md
      - Settings of every scenario: settings.md
  - The trace and the metrics: trace.md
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
  - docs/hooks/katex_assets.py
extra_css:
  - assets/katex/katex.min.css
  - stylesheets/extra.css
extra_javascript:
  - assets/katex/katex.min.js
  - javascripts/math.js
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
  - md_in_html
  - pymdownx.arithmatex:
      generic: true
exclude_docs: |
  hooks/
  benchmarks/
