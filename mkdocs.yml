# The docs site: `pip install ".[docs]"`, then `mkdocs serve` (http://127.0.0.1:8000) or
# `mkdocs build --strict` (into site/; CI builds it so that a broken reference fails).
site_name: tactile-envs
site_description: >-
  Gymnasium environments and agent baselines for tactile shape estimation (GPIS) and
  task-oriented grasp planning on a simulated Barrett WAM + BarrettHand in MuJoCo.
repo_url: https://github.com/tactile-envs/tactile-envs
edit_uri: ""
docs_dir: docs
site_dir: site
strict: true
# a link to a missing page or heading is a warning, so `--strict` fails on it
validation:
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
# docs/hooks/ holds the build's hook, not pages
exclude_docs: |
  hooks/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Environments: envs.md
  - Policies: policies.md
  - Training: training.md
  - Evaluation: evaluation.md
  - Datasets: datasets.md
  - Learned shape prior: shape_prior.md
  - Thesis reproductions: reproductions.md
  - Results:
      - Measured results: results.md
      - Learned baselines: results_learned.md
  - Design: design.md
  - API reference:
      - tactile_envs: api/tactile_envs.md
      - Exploration and GPIS: api/exploration.md
      - Objects and simulation: api/objects_sim.md
      - Grasping: api/grasping.md
      - Training and results: api/training.md

hooks:
  - docs/hooks/sphinx_roles.py

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # the docstrings' sections are NumPy style (`Parameters` over a dashed line, `name:`
            # items); their linting is not this build's job, broken references are
            docstring_style: numpy
            docstring_options:
              warnings: false
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            merge_init_into_class: true
            show_if_no_docstring: false

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
