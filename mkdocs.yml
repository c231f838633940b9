site_name: drivetrain
site_description: Vehicle drivetrain oscillation analysis - shuffle versus cyclic irregularity
repo_name: drivetrain
docs_dir: docs
strict: true
# no site_url / repo_url: the site is built and served locally, it links nothing outside
copyright: drivetrain developers, MIT licence
extra:
  generator: false       # no "Made with Material for MkDocs" link in the footer

theme:
  name: material
  font: false            # system fonts: the site loads nothing from outside
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

hooks:
  - docs/hooks/examples.py
  - docs/hooks/validation_figures.py
  - docs/hooks/mathml.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false

exclude_docs: |
  hooks/

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - Vehicle files and units: guide/vehicle-files.md
      - Modal analysis and sensitivities: guide/modal-and-sensitivities.md
      - Measures and "how much": guide/measures.md
      - Campbell diagram: guide/campbell.md
      - Forced response: guide/forced-response.md
      - Time simulation and measurements: guide/simulation.md
      - Order analysis of run-ups: guide/orders.md
      - Modes and damping from measurements: guide/identification.md
      - Drivability manoeuvres and metrics: drivability-manoeuvres.md
      - Engine model: guide/engine.md
      - Study report: guide/report.md
      - Sweeps and production scatter: guide/sweeps.md
      - State-space models and FMU export: guide/export.md
      - Live explorer in the browser: guide/explore.md
  - Theory:
      - The method: theory/method.md
      - Energy sensitivities: theory/sensitivities.md
      - Engine and tire models: theory/models.md
      - Non-linear drivetrain elements: theory/nonlinear-elements.md
      - Beyond the paper: theory/beyond.md
  - Examples:
      - examples/index.md
      - Modal analysis and sensitivities: examples/modal_and_sensitivities.md
      - How much: examples/how_much.md
      - Palliation measures: examples/palliation_measures.md
      - A network by hand: examples/custom_network.md
      - Forced response: examples/forced_response.md
      - Tip-in shuffle: examples/tip_in_shuffle.md
      - Anti-jerk control: examples/anti_jerk.md
      - Engine model: examples/engine_model.md
      - Verification (paper 4.5): examples/verification.md
  - Validation: validation.md
  - API reference:
      - api/index.md
      - drivetrain (errors, units, results): api/core.md
      - network: api/network.md
      - vehicles: api/vehicles.md
      - modal: api/modal.md
      - sensitivity: api/sensitivity.md
      - methodology: api/methodology.md
      - response: api/response.md
      - simulation, tires, chassis: api/simulation.md
      - analysis and io: api/analysis-io.md
      - engine: api/engine.md
      - sweep: api/sweep.md
      - plotting: api/plotting.md
      - report: api/report.md
      - explore: api/explore.md
  - Development:
      - Architecture: development/architecture.md
      - Reference vehicle values: research/reference-vehicle-values.md
      - Contributing: development/contributing.md
      - Changelog: development/changelog.md
