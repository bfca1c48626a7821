# The documentation site: `make docs` (mkdocs build --strict, warnings are errors).
# The front page is README.md; the API reference is generated from the numpydoc
# docstrings of every public module of nsctrl (docs/site/hooks.py).
site_name: nsctrl
site_description: Null-space control of redundant manipulators, derived, generated to C, simulated, checked
docs_dir: docs
site_dir: build/site
strict: true
use_directory_urls: false
theme:
  name: material
  font: false        # no Google Fonts: the site works offline (and its test has no network)
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
    - search.suggest
hooks:
  - docs/site/hooks.py
exclude_docs: |
  site/
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.arithmatex:
      generic: true
