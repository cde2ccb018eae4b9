# The documentation site: `mkdocs build --strict` (a broken link, a missing page, a docstring
# mkdocstrings cannot parse or a tutorial that raises fails the build). Needs the `docs` extra.
site_name: dqhybrid
site_description: Rigid-body pose control with unit dual quaternions and the hybrid hysteresis controller
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow

exclude_docs: |
  _hooks/

hooks:
  - docs/_hooks/reproduce.py
  - docs/_hooks/api_count.py

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.arithmatex:  # the docstrings' :math: roles (docs/_hooks/sphinx_roles.py), typeset by MathJax
      generic: true

extra_css:
  - stylesheets/extra.css  # the tutorials' code cells scroll instead of being clipped

extra_javascript:
  - javascripts/mathjax.js

plugins:
  - search
  # explicit, so that it registers the headings and the anchors of docs/api/*.md ([](){#dqhybrid.systems}),
  # which the docstrings' cross-references to a module link to (mkdocstrings' implicit one does not)
  - autorefs
  - mkdocs-jupyter:
      include: ["getting-started.py", "concepts.py", "adding-a-component.py", "tutorials/*.py"]
      execute: true
      allow_errors: false
      kernel_name: python3
      cache: false
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            # the docstrings' Sphinx roles (:class:`Plant`) become cross-references at build time
            extensions:
              - docs/_hooks/sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            members_order: source
            filters: ["!^_"]
            heading_level: 3
            merge_init_into_class: true
            show_if_no_docstring: true

nav:
  - Home: index.md
  - Getting started: getting-started.py
  - Concepts: concepts.py
  - Tutorials:
      - The algebra and its interop: tutorials/algebra.py
      - "Experiment 1 by hand": tutorials/experiment1.py
      - A Monte Carlo sweep and its heat map: tutorials/sweep.py
      - A manipulator run and its GIF: tutorials/manipulator.py
      - The dynamic level: tutorials/dynamics.py
      - Tracking a moving reference: tutorials/tracking.py
      - "The Panda at the torque level": tutorials/torque.py
  - Reproduction:
      - How the experiments are run: reproduction.md
      - "Report of a quick run": reproduction/report.md
  - Design:
      - Conventions: conventions.md
      - Architecture: architecture.md
      - How to add a component: adding-a-component.py
      - Writing a plugin: plugins.md
      - Components and their parameters: components.md
      - Composable blocks: blocks.md
      - The dynamic level: dynamics.md
      - "A law on a robot: Stepper": realtime.md
  - API reference:
      - api/index.md
      - "Layer 0: algebra, streams, jit, params, mechanics, testing": api/foundations.md
      - "Layer 1: hybrid": api/hybrid.md
      - "Layer 2: control, analysis": api/control.md
      - "Layer 2.5: systems": api/systems.md
      - "Layer 3: robots": api/robots.md
      - "Layer 4: experiments, montecarlo": api/experiments.md
      - "Layer 5: plots": api/plots.md
