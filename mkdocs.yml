site_name: wip-fmu
site_description: The TSMC + NDO unicycle controller of a published paper as FMI 2.0 and 3.0 co-simulation FMUs, with a master
docs_dir: docs
strict: true
hooks:
  - tools/mkdocs_hooks.py
extra_css:
  - stylesheets/extra.css
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scenario files: scenarios.md
  - Studies: studies.md
  - The model: model.md
  - The FMUs: fmus.md
  - Platforms: platforms.md
  - Other tools: tools.md
  - Compatibility matrix: compatibility.md
  - The master: master.md
  - Speed: speed.md
  - What is checked: reliability.md
  - Security: security.md
  - Python API: api.md
  - Layout of the code: layout.md
  - Extending: extending.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            show_source: false
            show_root_heading: true
            heading_level: 3
            docstring_style: sphinx
validation:
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
