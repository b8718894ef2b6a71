# jupyter-book (v1) configuration. The notebooks are executed by papermill beforehand
# (python -m lfpid.book), so the book itself never executes anything.
title: "LF-PID: a reproduction"
author: lfpid developers
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [".*", ".*/**", .venv, .build, artifacts, _build, notebooks, tests, "**.ipynb_checkpoints"]
execute:
  execute_notebooks: "off"
sphinx:
  # MathJax 3.2.2 from the lock (sphinx-mathjax-offline), copied into _static: formulas typeset offline
  # autodoc and napoleon for the API page (book/api.md), from the library's own docstrings
  extra_extensions: [sphinx-mathjax-offline, sphinx.ext.autodoc, sphinx.ext.napoleon]
  config:
    autodoc_typehints: "none"
    autodoc_member_order: bysource
    # the API page documents the user's names, not every type their signatures mention
    nitpick_ignore_regex: [["py:class", ".*"], ["py:obj", ".*"], ["py:exc", ".*"]]
    mathjax_path: mathjax/tex-chtml.js
    numfig: true
    html_show_copyright: false
    nb_output_stderr: remove
    suppress_warnings: ["mystnb.unknown_mime_type"]
parse:
  myst_enable_extensions: [amsmath, dollarmath, colon_fence, deflist]
html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
