# The manual: `mkdocs build --strict` (CI) or `mkdocs serve`. Pages are plain Markdown in docs/,
# linked to each other by relative .md paths, so they read on a forge as they do on the site.
site_name: TMDC Console
site_description: Web tuning console and hardware-in-the-loop tester for the TMDC quadrotor controller.
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false  # site/index.html reads from disk, no web server needed

theme:
  name: material
  font: false  # no web fonts fetched at run time: the system's own
  features:
    - navigation.sections
    - navigation.top
    - toc.follow
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

exclude_docs: |
  _ext/

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null  # the docstrings are prose, not Google/NumPy/Sphinx sections
            extensions: [docs/_ext/rst_roles.py]
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The console: console.md
  - Live flights in Foxglove: foxglove.md
  - The simulated vehicle and scenarios: simulation.md
  - The controller: controller.md
  - Benchmark: benchmark.md
  - TMDC against PX4's hover-thrust estimator: px4-hte.md
  - Hardware in the loop:
      - MAVLink link and safety: hil.md
      - The test vehicle: test-vehicle.md
  - Flight logs: flight-logs.md
  - Sweeps and auto-tune: sweeps.md
  - Speed: speed.md
  - Security and the threat model: security.md
  - Architecture and tests: architecture.md
  - API reference:
      - The controller: reference/controller.md
      - The Run interface: reference/runs.md
      - Logs and recordings: reference/logs.md
