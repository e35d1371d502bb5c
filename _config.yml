# Jupyter Book 1.x configuration (pinned in environment.txt).
title: "α-stability of flat systems under Newton–Raphson tracking: the paper, checked and extended"
author: The flatnr developers
copyright: "2026"
only_build_toc_files: true
exclude_patterns:
  - .venv/*
  - _build/*
  - "**/.ipynb_checkpoints"
  - .pytest_cache/*
  - .ruff_cache/*
  - README.md

execute:
  # The execution cache does not see changes to flatnr/, so every build executes.
  # (`make test` builds from a copy set to `cache`, filled by its own nbval run of the
  # notebooks moments before: see the Makefile.)
  execute_notebooks: force
  timeout: 300          # seconds per cell (nbval's too, in the Makefile)
  allow_errors: false

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist

bibtex_bibfiles:
  - book/references.bib

html:
  home_page_in_navbar: true

sphinx:
  extra_extensions:
    - sphinx_proof
    - sphinx.ext.autodoc   # book/api.md: the reference pages from flatnr's docstrings
    - numpydoc
  local_extensions:
    book_site: book/_ext
  config:
    html_context:
      default_mode: auto   # the theme logs an error on a first visit without it
    mathjax_path: mathjax/tex-mml-chtml.js
    bibtex_reference_style: author_year
    # text/markdown outputs (the notebooks' tables) are MyST, for the whole book: tables
    # and $…$ math (the default, CommonMark, has no tables; gfm has no math)
    nb_render_markdown_format: myst
    nb_execution_raise_on_error: true
    nb_execution_show_tb: true
    nb_ipywidgets_js: {}   # no widget JavaScript from a CDN: the site must work offline
    # book/api.md: autodoc documents the class members; numpydoc only formats the sections.
    numpydoc_show_class_members: false
    numpydoc_class_members_toctree: false
    # No intersphinx (the build is offline): types of other packages named in flatnr's
    # docstrings stay unresolved. Only those are ignored, never flatnr's own names.
    nitpick_ignore_regex:
      - [py:class, "(numpy|np|scipy|sympy|sp|control|ct|matplotlib|numba)(\\..+)?"]
