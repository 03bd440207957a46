# The documentation site: python -m mkdocs build --strict -f gyrodesign/docs/mkdocs.yml
# (the pages are here because the repository's top level is fixed; tests/test_docs.py builds
# it strict and runs the tutorials' examples).
site_name: gyrodesign
site_description: Gyroscopic stabilisers for single-track vehicles (Lot & Fleming)
docs_dir: pages
site_dir: ../../results/site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [../..]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 3
            members_order: source
            show_signature_annotations: false
            separate_signature: true
nav:
  - Getting started: index.md
  - Tutorials:
      - The paper in ten minutes: tutorials/paper-in-ten-minutes.md
      - Your own vehicle: tutorials/your-own-vehicle.md
  - The public API: api.md
  - The layers:
      - How the package is built: layers/index.md
      - Vehicles: layers/vehicle.md
      - The model: layers/model.md
      - Analysis: layers/analysis.md
      - Stabilisers: layers/stabilisers.md
      - Simulation: layers/simulation.md
      - Optimal control: layers/optimal.md
      - Robust control: layers/robust.md
      - From design to hardware: layers/export.md
      - The application storey: layers/application.md
