"""One self-contained HTML page from a report's Markdown.

The flight report (``align-agent report``) and the campaign summary write
``summary.md``; :func:`write_page` renders the same text as ``index.html`` beside
it, so the page and the Markdown cannot disagree. Only the subset those
reports write is understood: ``#`` headings, paragraphs, ``- `` lists, pipe
tables and ``![alt](file)`` images, with inline ``code``. Images stay files
beside the page (relative links): the page opens from disk, no server needed.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

_IMAGE = re.compile(r"^!\[([^\]]*)\]\(([^)\s]+)\)$")
_CODE = re.compile(r"`([^`]+)`")
_RULE = re.compile(r"^\|(\s*:?-+:?\s*\|)+$")

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 72em; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; }
td:last-child, th:last-child { text-align: left; }
img { max-width: 100%; display: block; margin: 1em 0; border: 1px solid #ddd; }
code { background: #f3f3f3; padding: 0 0.2em; }
"""


def _inline(text: str) -> str:
    """Escaped text with ``code`` spans."""
    parts = _CODE.split(text)
    return "".join(f"<code>{html.escape(p)}</code>" if i % 2 else html.escape(p) for i, p in enumerate(parts))


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def markdown_to_html(md: str, title: str) -> str:
    """The page for ``md`` (the reports' Markdown subset), titled ``title``.

    Parameters
    ----------
    md : str
        Markdown as the reports write it.
    title : str
        The page's ``<title>``.

    Returns
    -------
    str
        A complete HTML5 document.
    """
    body = _Body()
    lines = md.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].rstrip()
        i += 1
        if line.startswith("|") and i < len(lines) and _RULE.match(lines[i].strip()):
            i = body.table(line, lines, i + 1)
        else:
            body.line(line)
    body.flush()
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
        + "\n".join(body.out)
        + "\n</body>\n</html>\n"
    )


class _Body:
    """The page's elements as the Markdown lines come: a paragraph and a list are open
    until a blank line or another element ends them."""

    def __init__(self):
        self.out: list[str] = []
        self.para: list[str] = []
        self.items: list[str] = []

    def flush(self) -> None:
        if self.para:
            self.out.append("<p>" + _inline(" ".join(self.para)) + "</p>")
            self.para.clear()
        if self.items:
            self.out.append("<ul>" + "".join(f"<li>{_inline(x)}</li>" for x in self.items) + "</ul>")
            self.items.clear()

    def line(self, line: str) -> None:
        """Any line but a table's: blank, heading, image, list item or paragraph text."""
        if not line.strip():
            self.flush()
            return
        if line.startswith("#"):
            self.flush()
            level = min(len(line) - len(line.lstrip("#")), 6)
            self.out.append(f"<h{level}>{_inline(line[level:].strip())}</h{level}>")
            return
        m = _IMAGE.match(line.strip())
        if m:
            self.flush()
            alt, src = html.escape(m.group(1)), html.escape(m.group(2))
            self.out.append(f'<figure><img src="{src}" alt="{alt}"><figcaption>{alt}</figcaption></figure>')
            return
        if line.startswith("- "):
            if self.para:
                self.flush()
            self.items.append(line[2:].strip())
            return
        if self.items:
            self.flush()
        self.para.append(line.strip())

    def table(self, head_line: str, lines: list[str], i: int) -> int:
        """The table whose head is ``head_line`` and whose rows start at ``lines[i]``
        (after the rule); returns the index of the first line after it."""
        self.flush()
        head = _cells(head_line)
        rows = []
        while i < len(lines) and lines[i].startswith("|"):
            rows.append(_cells(lines[i]))
            i += 1
        self.out.append(
            "<table><thead><tr>"
            + "".join(f"<th>{_inline(c)}</th>" for c in head)
            + "</tr></thead><tbody>"
            + "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in rows)
            + "</tbody></table>"
        )
        return i


def write_page(out_dir: Path, md: str, title: str) -> Path:
    """Write ``out_dir/index.html`` for ``md``; returns its path."""
    path = Path(out_dir) / "index.html"
    path.write_text(markdown_to_html(md, title), encoding="utf-8")
    return path
