"""mkdocs hooks of the documentation (mkdocs.yml ``hooks``).

The docstrings are written for Python's own tools (``help()``, Sphinx-style roles such as
``:func:`bind```), and mkdocstrings renders their text as Markdown, where a role stays as raw
text (":func:" before the name). This hook writes each role as the code it marks, as Sphinx
shows it: ``:class:`~a.b.C``` as ``C``, others as written.
"""

from __future__ import annotations

import re

_ROLE = re.compile(r":(?:func|class|meth|mod|data|attr|exc|obj):<code>(~?)([^<]+)</code>")


def _code(match: re.Match[str]) -> str:
    short, name = match[1], match[2]
    return f"<code>{name.rsplit('.', 1)[-1] if short else name}</code>"


def on_page_content(html: str, **_: object) -> str:
    """The page's HTML with each reST role written as its code."""
    return _ROLE.sub(_code, html)
