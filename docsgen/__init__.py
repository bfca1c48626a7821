"""Measured results in the docs, generated from a run: ``python -m docsgen`` (``make
docs-results``) rewrites every marked block of the pages in :data:`PAGES`; ``--check``
(``make check-results``, and tests/test_docs_results.py) compares them with a fresh run.

A block is the text between ``<!-- results:NAME -->`` and ``<!-- /results:NAME -->`` on
lines of their own (a table) or inline in a sentence; NAME is a key of
:data:`docsgen.registry.TABLES`. Moving a block to another page keeps it pinned as long
as the page matches :data:`PAGES`.
"""

#: The pages (globs relative to the repository root) whose marked blocks are generated.
PAGES = ("README.md", "docs/*.md", "docs/**/*.md")
