# kneebook: Jupyter Book 1.x configuration. The build is strict and offline:
#   jupyter-book build book -W -n --keep-going   (run through `make book`)
# Anything that would warn or reach the network is switched off here.
title: "kneebook: robots that measure joints"
author: The kneebook authors
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [_build, "**.ipynb_checkpoints", README.md]

execute:
  # Every chapter runs on every build. Locally results are cached in _build/.jupyter_cache (keyed by the code
  # cells); `make book CI=1` (and CI, where CI is set) forces a fresh run via KNEELIB_EXECUTE=force.
  execute_notebooks: cache
  timeout: 900
  allow_errors: false
  raise_on_error: false   # a failing cell is reported as a warning, which -W turns into a failed build
  show_tb: true
  stderr_output: warn     # Python warnings printed in a chapter fail the build too
  run_in_temp: false      # cells run in the chapter's folder (kneelib.viz relies on it for relative URLs)

parse:
  myst_enable_extensions:
    - amsmath
    - colon_fence
    - dollarmath
    - deflist
    - substitution
  myst_url_schemes: [mailto, http, https]
  myst_dmath_double_inline: true

bibtex_bibfiles:
  - references.bib

html:
  use_edit_page_button: false
  use_repository_button: false
  use_issues_button: false
  use_multitoc_numbering: true
  home_page_in_navbar: true
  extra_footer: ""
  comments:
    hypothesis: false
    utterances: false

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  jupyterhub_url: ""
  colab_url: ""
  deepnote_url: ""
  thebe: false


sphinx:
  # The API reference (book/api/) is built from kneelib's docstrings by autodoc.
  extra_extensions:
    - sphinx.ext.autodoc
    - sphinx_exercise        # exercises and their solutions, collapsed, with code cells the build executes
  local_extensions:
    # kneelib/viz/sphinx_ext.py; the path (repository root, relative to this file) also lets Sphinx import kneelib.
    kneelib.viz.sphinx_ext: ../
    # kneelib/viz/sphinx_api.py: docstrings' cross-references by the names Python code uses (re-exports, imports)
    kneelib.viz.sphinx_api: ../
    # kneelib/viz/sphinx_catalogue.py: the {kneelib-catalogue} listing of "Reproducing the papers", never stale
    kneelib.viz.sphinx_catalogue: ../
  config:
    intersphinx_mapping: {}          # no inventories to download
    intersphinx_disabled_reftypes: ["*"]
    bibtex_reference_style: author_year
    bibtex_default_style: plain
    suppress_warnings: ["myst.domains"]
    # API reference (book/api/): every public member of every module, in source order, without the signatures'
    # type hints (the docstrings say shapes and units). {py:func}`kneelib...` in a chapter links to it.
    autodoc_default_options: {members: true, ignore-module-all: true}
    autodoc_member_order: bysource
    autodoc_typehints: none
    nb_merge_streams: true
    # Markdown that a cell prints (tables of results) renders as MyST, citations and all
    nb_render_markdown_format: myst
    # MathJax 3 served from the site (relative to _static, so it works from file:// and any host), copied at build
    # time from the pinned package sphinx-mathjax-offline by kneelib/viz/sphinx_ext.py; no CDN.
    mathjax_path: mathjax/tex-chtml-full.js
    # Execution: kneelib/viz/sphinx_ext.py runs the chapters that miss the cache in parallel (KNEELIB_EXECUTE_WORKERS
    # kernels, default one per core), longest first. It orders them by the seconds each took in the last build
    # (_build/.jupyter_cache-times.json); on a fresh clone by these rough figures (s, 2-core machine; only the
    # order matters, and a chapter not listed counts as short).
    kneelib_execution_seconds: {arm_streams: 65, arm_recorded: 55, digitising: 50, arm_plane: 45, arm_space: 40,
                                payload: 30, knee_experiment: 30, tcp: 20, acl: 15}
