"""MkDocs hook: the pages' LaTeX (``$$...$$``, via ``pymdownx.arithmatex``) as MathML at build time.

Browsers render MathML natively, so the site needs no JavaScript library and loads nothing from
outside the repository. ``latex2mathml`` is pure Python; a formula it cannot convert fails the
build.
"""

from __future__ import annotations

import html
import re

from latex2mathml.converter import convert

BLOCK = re.compile(r'<div class="arithmatex">\s*\\\[(.*?)\\\]\s*</div>', re.S)
INLINE = re.compile(r'<span class="arithmatex">\\\((.*?)\\\)</span>', re.S)


def _mathml(latex: str, display: str) -> str:
    return convert(html.unescape(latex).strip(), display=display)


def on_page_content(content: str, page, config, files) -> str:
    content = BLOCK.sub(lambda m: _mathml(m.group(1), "block"), content)
    return INLINE.sub(lambda m: _mathml(m.group(1), "inline"), content)
