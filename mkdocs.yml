site_name: sandframe
site_description: A cracked concrete structure on a DEM sand deposit under ground motion, as FMI 2.0 co-simulation FMUs
repo_name: sandframe
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
exclude_docs: |
  hooks/
not_in_nav: |
  /results/
hooks:
  - docs/hooks/reference.py
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            preload_modules: [master, sandframe_common]
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - Scenes and runs: guide/scenes.md
      - Scene parameters: guide/parameters.md
      - The deposit: guide/deposit.md
      - Site response: guide/site-response.md
      - The deposit in shear: guide/shear.md
      - The structure sways: guide/sway.md
      - Studies on Dask: guide/studies.md
      - FMUs in other tools: guide/fmus.md
      - Crack identification: guide/identification.md
      - Python API: guide/python.md
  - The model: model.md
  - Validation:
      - Overview: validation/index.md
      - The paper's examples: validation/paper.md
      - What accuracy costs: validation/accuracy.md
      - Results and their provenance: validation/results.md
  - Performance:
      - Today's numbers: performance.md
      - Performance log: performance-log.md
  - API reference: api.md
  - Contributing:
      - Architecture: contributing/architecture.md
      - Testing: contributing/testing.md
  - Changelog: changelog.md
