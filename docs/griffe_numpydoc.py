"""A griffe extension for the API reference (mkdocs.yml loads it): this project's docstrings as Markdown.

The docstrings are numpydoc with two habits of their own, which the numpy parser would misread:

* parameter lines say ``name : what it is, with units`` (a description where numpydoc puts a type): inside
  the Parameters, Attributes and Other Parameters sections each becomes ``name`` with that text as its
  description, so the reference shows it as one;
* Sphinx roles (``:class:`~neurodob.road.geometry.Road```, ``:func:`rollout```) become code (``Road``,
  ``rollout``; a ``~`` keeps the last part, as Sphinx does), and a paragraph's closing ``::`` a colon.

The source is left as it is; only what the docs site renders changes.
"""
from __future__ import annotations

import re

import griffe

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|obj|exc|const|term|ref):`(~?)([^`]+)`")
SECTIONS = ("Parameters", "Attributes", "Other Parameters")
ITEM = re.compile(r"^([A-Za-z_*][\w*]*(?:\s*,\s*[A-Za-z_*][\w*]*)*) : (.+)$")


def _role(m: re.Match) -> str:
    tilde, target = m.groups()
    if "<" in target and target.endswith(">"):   # `text <target>`: the text
        return f"`{target[: target.index('<')].strip()}`"
    return f"`{target.rsplit('.', 1)[-1] if tilde else target}`"


def markdown(text: str) -> str:
    """``text`` (a cleaned docstring) with its parameter lines split and its roles as code."""
    lines = text.split("\n")
    out, in_section = [], False
    for i, line in enumerate(lines):
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if re.fullmatch(r"-{3,}", nxt.strip()) and line.strip():
            in_section = line.strip() in SECTIONS
        m = ITEM.match(line) if in_section else None
        if m:
            out += [m.group(1), "    " + m.group(2)]
        else:
            out.append(line)
    text = ROLE.sub(_role, "\n".join(out))
    return re.sub(r"(\S)::$", r"\1:", text, flags=re.M)


class NumpydocMarkdown(griffe.Extension):
    """Rewrites every docstring with :func:`markdown` as griffe loads it."""

    def on_instance(self, *, obj, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = markdown(obj.docstring.value)
