# The docs site: `make docs` builds it into out/site with warnings as errors (mkdocs build --strict).
site_name: neurodob
site_description: A MuJoCo testbed for vehicle lateral control and the NeuroDOB reference implementation
docs_dir: docs
site_dir: out/site
strict: true
use_directory_urls: false
exclude_docs: |
  *.py
theme:
  name: material
  font: false          # no web fonts: the site reads offline
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Install: install.md
  - User guide: guide.md
  - Tutorials:
      - A controller in a dm_control episode: tutorials/dm_control.md
      - A side-by-side video: tutorials/video.md
      - Your controller on the task suite: tutorials/suite.md
      - A driver of your own: tutorials/driver_plugin.md
  - API reference: api.md
  - Architecture: ARCHITECTURE.md
  - Results: results.md
  - NeuroDOB in closed loop: closed_loop.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
hooks:
  - docs/hooks.py      # tables taken from the code (the observation vector)
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:            # the docstrings' own habits (name : description, Sphinx roles) as Markdown
              - docs/griffe_numpydoc.py:NumpydocMarkdown
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            heading_level: 3
            show_signature_annotations: false
            separate_signature: true
validation:          # every link and anchor checked: with strict, a broken one fails the build
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
