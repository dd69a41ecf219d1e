site_name: hindsight
site_description: Goal-conditioned reinforcement learning with Hindsight Experience Replay
docs_dir: docs
exclude_docs: |
  hooks/
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      primary: indigo
extra_css:
  - stylesheets/extra.css
markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
hooks:
  - docs/hooks/reference.py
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
            show_root_full_path: false
            members_order: source
            heading_level: 2
            show_signature_annotations: true
            separate_signature: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Your own goal env: own-env.md
  - Presets and results: presets.md
  - Concepts: concepts.md
  - Architecture: architecture.md
  - Reproduction: reproduction.md
  - Extensions: extensions.md
  - Reliability: reliability.md
  - Distributed: distributed.md
  - Reference:
      - Command line: reference/cli.md
      - Config: reference/config.md
      - Python API: reference/api.md
  - Lab notes: lab-notes.md
