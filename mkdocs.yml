# The documentation site: `make docs` builds it into site/ (mkdocs build --strict, warnings are
# errors); tests/test_docs_site.py builds it in CI. Pages generated from the code (the scenario
# keys, the engines' options, the scenario list, the gallery) and the example notebooks are
# added by the hook docs/hooks/site.py at build time.
site_name: pendulab
site_description: >-
  A double variable-length pendulum with counterweight, kinematic excitation and
  electromagnetic forcing, on a verified reference ODE and three multibody engines
repo_name: pendulab
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/site.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle:
        icon: material/brightness-7
        name: dark mode
    - scheme: slate
      toggle:
        icon: material/brightness-4
        name: light mode

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true

plugins:
  - search
  - mkdocs-jupyter:
      execute: false
      include_source: true
      ignore_h1_titles: true
  - mkdocstrings:
      handlers:
        python:
          # the package laid out by module name (docs/hooks/site.py, api_tree)
          paths: [build/api-tree]
          options:
            # Sphinx roles in the docstrings as inline code (docs/hooks/sphinx_roles.py)
            extensions:
              - docs/hooks/sphinx_roles.py:SphinxRoles
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Results: results.md
  - Gallery: gallery.md
  - Examples:
      - Two engines on one scenario: examples/compare_backends.ipynb
      - A paper figure: examples/reproduce_figure.ipynb
      - Validating an engine: examples/validate_engine.ipynb
  - Reference:
      - Scenario keys: reference/scenario-keys.md
      - Engine options: reference/engine-options.md
      - Bundled scenarios: reference/scenarios.md
      - Python API: api.md
  - The model:
      - Physics: physics.md
      - The paper's errata: errata.md
      - Scenario files: scenarios.md
      - Engines: engines.md
  - Development:
      - Design: design.md
      - Contributing: contributing.md
