"""MkDocs hooks (mkdocs.yml loads them): tables that the docs take from the code, so they cannot drift.

``<!-- signals-table -->`` on a page becomes the table of the observation vector: every signal of
:data:`neurodob.signals.OBS_NAMES` in order, with its index constant and the comment beside it in
``neurodob/signals.py`` (what it is, and its unit).
"""
from __future__ import annotations

import re
from pathlib import Path

SIGNALS = Path(__file__).resolve().parent.parent / "neurodob" / "signals.py"
MARKER = "<!-- signals-table -->"


def signals_table() -> str:
    """The Markdown table of the observation vector."""
    from neurodob import signals as S

    comments = dict(re.findall(r'^\s+"(\w+)",\s*#\s*(.*)$', SIGNALS.read_text(), flags=re.M))
    constants = {getattr(S, c): c for c in dir(S) if c.isupper() and isinstance(getattr(S, c), int)
                 and c not in ("N_OBS",)}
    rows = ["| index | constant | name | what [unit] |", "|---|---|---|---|"]
    for i, name in enumerate(S.OBS_NAMES):
        rows.append(f"| {i} | `S.{constants[i]}` | `{name}` | {comments.get(name, '').replace('|', '/')} |")
    return "\n".join(rows)


def on_page_markdown(markdown: str, **kwargs) -> str:
    return markdown.replace(MARKER, signals_table()) if MARKER in markdown else markdown
