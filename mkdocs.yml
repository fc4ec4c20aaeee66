# The docs site: `make docs` builds it into site/ (strict: a broken link or anchor, a missing
# image, a page left out of the nav or a docstring that fails to render fails the build);
# `make docs-check` opens it in headless Chromium.
site_name: reward-curriculum
site_description: Gymnasium environments with multi-term rewards and off-policy agents with a two-stage reward curriculum.
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false  # the system's fonts: the site loads nothing from elsewhere
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - search.suggest
    - search.highlight
    - content.code.copy
    - toc.follow

hooks:
  - scripts/mkdocs_hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            extensions:
              - scripts/mkdocs_hooks.py:SphinxRoles
            heading_level: 3
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_symbol_type_heading: true
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            members_order: source
            filters: ["!^_"]

markdown_extensions:
  - tables
  - attr_list
  - md_in_html
  - admonition
  - pymdownx.highlight
  - pymdownx.superfences
  - toc:
      permalink: true
      # GitHub's anchors, so a link like agents.md#which-switch-rule works on both.
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

# The published runs' raw files (config.json, metrics.jsonl): read by the report, not by the site.
exclude_docs: |
  results/**/runs/
# The report's generated tables, quoted on the results pages (and still built as pages of their own).
not_in_nav: |
  results/**/tables/*.md

nav:
  - Home: index.md
  - Environments:
      - Overview: envs.md
      - DM Control: envs/dmc.md
      - Mobile robot: envs/robot.md
      - PushT: envs/pusht.md
      - Highway: envs/highway.md
  - Agents: agents.md
  - Stable-Baselines3: sb3.md
  - Sweeps: sweeps.md
  - Report: report.md
  - Performance: performance.md
  - Tutorials:
      - tutorials/README.md
      - tutorials/01-environments.md
      - tutorials/02-your-own-reward.md
      - tutorials/03-training-and-reading-a-run.md
      - tutorials/04-sb3.md
      - tutorials/05-sweeps.md
  - Results:
      - results/README.md
      - Report: results/report.md
      - Highway: results/highway/README.md
      - Highway report: results/highway/report.md
      - Own reward: results/own-reward/README.md
      - Own-reward report: results/own-reward/report.md
      - Ablations: results/ablations/README.md
      - Ablations report: results/ablations/report.md
  - API reference:
      - api/index.md
      - rc_envs: api/rc_envs.md
      - Environments: api/envs.md
      - rc_agents: api/rc_agents.md
      - rc_agents.sb3: api/sb3.md
