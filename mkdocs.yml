# The user guide as a site: `make docs` builds it strictly into runs/site (a broken link fails),
# `make docs-serve` serves it while you edit. Pages are docs/*.md; the command reference
# (reference/cli.md) is generated from the lss parsers by docs/hooks/cli_reference.py.
site_name: lss user guide
site_description: Modular dynamic modelling of on-orbit assembly of large space structures, offline and on ROS 2
docs_dir: docs
site_dir: runs/site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

hooks:
  - docs/hooks/cli_reference.py
  - docs/hooks/repo_links.py

# The hooks are code, not pages.
exclude_docs: |
  hooks/

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  not_found: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  # Heading ids as GitHub makes them (Greek letters kept), so one link works on both.
  - toc:
      permalink: true
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
  - pymdownx.arithmatex:
      generic: true

extra_javascript:
  - javascripts/mathjax.js
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Use it:
      - Offline runs and plans: offline.md
      - Campaigns (sweeps, dispersions): campaigns.md
      - The distributed system: distributed.md
      - Topics and services: topics.md
      - Node parameters: parameters.md
      - Launch files: launch.md
      - Recording and bags: recording.md
      - Figures: figures.md
      - Live 3-D view: live-view.md
      - Control laws and swaps: control-laws.md
      - Control design (linear models, poles): control-design.md
      - Faults: faults.md
      - Security and reliability: security.md
      - Controllers on other machines: external-hosts.md
      - colcon and Docker: colcon-docker.md
      - The substructure database: database.md
  - Reference:
      - Command line: reference/cli.md
      - Formats: formats.md
      - The model: model.md
      - Numerics: numerics.md
      - Checks: checks.md
  - Develop:
      - Tests: tests.md
      - Architecture: architecture.md
      - Benchmarks: benchmarks.md
