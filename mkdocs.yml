# The softfix manual: `make docs` generates docs/reference/ from the code (docs/gen_reference.py)
# and builds the site with `mkdocs build --strict` into site/ (a broken link fails the build).
site_name: softfix
site_description: Escape energies of soft fixtures (energy-bounded cages) from simulated manipulation
docs_dir: docs
site_dir: site
strict: true
# The generator and the hooks are code, not pages. Pages under repo/ are the repository's own files
# that the pages link to (benchmarks/RESULTS.md, CHANGELOG.md, ...), added by docs/hooks.py.
exclude_docs: |
  *.py
hooks:
  - docs/hooks.py

theme:
  name: material
  # The system's fonts: Material's default fetches Roboto from Google Fonts on every page, a request
  # that fails offline (a console error, seen by tests/test_pages_in_a_browser.py) and tells a third
  # party who reads the manual.
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            separate_signature: true
            show_signature_annotations: true
            heading_level: 2
            filters: ["!^_"]

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scenes:
      - Writing a scene: scenes.md
      - Your own geometry: geometry.md
      - The shipped scenes: examples.md
      - Config reference: reference/config.md
  - Running:
      - Commands: commands.md
      - Command reference: reference/commands.md
      - Long analyses and clusters: cluster.md
  - How it works:
      - The method: method.md
      - Validation and certificates: validation.md
      - Perturbation: perturbation.md
  - Measurements:
      - The paper's evaluation: paper.md
      - Benchmarks: benchmarks.md
      - benchmarks/RESULTS.md: repo/benchmarks/RESULTS.md
      - "Study: meshes kept as drawn": repo/benchmarks/studies/meshes_kept_as_drawn.md
      - "Study: contact slides": repo/benchmarks/studies/issue36_slides.md
      - "Study: polishing a stalled search": repo/benchmarks/studies/issue36_stall_polish.md
      - "Study: the fish in make paper": repo/benchmarks/studies/issue36_paper_fish.md
  - Python API: api.md
  - Development: development.md
  - Changelog: repo/CHANGELOG.md
  - Limitations: limitations.md
  - Generated outputs:
      - docs/paper/summary.md: paper/summary.md
      - docs/perturb/validation.md: perturb/validation.md
