"""Markdown to HTML for the generated report.

Hand-written on purpose: the report's Markdown is our own, in a small subset
(headings, paragraphs, bullet lists, pipe tables, fenced code, images, links,
``code``, **bold**, *italic*), and a converter of 80 lines is lighter than a
new dependency for one file.  Anything else passes through as text.
"""

from __future__ import annotations

import html
import re

__all__ = ["markdown_to_html"]

_STYLE = """body{font-family:system-ui,sans-serif;max-width:72rem;margin:2rem auto;padding:0 1rem;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:1rem 0;font-size:.9rem}
td,th{border:1px solid #ccc;padding:.25rem .5rem;text-align:left}th{background:#f3f3f3}
img{max-width:100%;border:1px solid #ddd}code{background:#f5f5f5;padding:0 .2rem}
pre{background:#f5f5f5;padding:.6rem;overflow-x:auto}"""


def _inline(text: str) -> str:
    out = html.escape(text, quote=False)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    out = re.sub(r"!\[([^\]]*)\]\(([^)\s]+)\)", r'<img alt="\1" src="\2">', out)
    out = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", r'<a href="\2">\1</a>', out)
    out = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)
    out = re.sub(r"(?<![\w*])\*([^*\s][^*]*)\*(?![\w*])", r"<em>\1</em>", out)
    return out


def _table(rows: list[str]) -> str:
    cells = [[c.strip() for c in r.strip().strip("|").split("|")] for r in rows]
    head, body = cells[0], [r for r in cells[1:] if not all(set(c) <= set("-: ") for c in r)]
    parts = ["<table><thead><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head)
             + "</tr></thead><tbody>"]
    parts += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body]
    return "\n".join(parts) + "</tbody></table>"


def markdown_to_html(text: str, title: str = "Reproduction") -> str:
    """Convert the report's Markdown to a standalone HTML page.

    Parameters
    ----------
    text : str
        The report's Markdown.
    title : str, default "Reproduction"
        The page's title.

    Returns
    -------
    str
        HTML.
    """
    lines = text.splitlines()
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            out.append("<pre><code>" + html.escape("\n".join(lines[i + 1:j])) + "</code></pre>")
            i = j + 1
            continue
        heading = re.match(r"(#{1,6})\s+(.*)", line)
        if heading:
            level = len(heading.group(1))
            out.append(f"<h{level}>{_inline(heading.group(2))}</h{level}>")
            i += 1
        elif line.lstrip().startswith("|"):
            j = i
            while j < len(lines) and lines[j].lstrip().startswith("|"):
                j += 1
            out.append(_table(lines[i:j]))
            i = j
        elif re.match(r"\s*[*-]\s+", line):
            items = []
            while i < len(lines) and lines[i].strip():
                if re.match(r"\s*[*-]\s+", lines[i]):
                    items.append(re.sub(r"^\s*[*-]\s+", "", lines[i]))
                else:  # continuation of the previous item
                    items[-1] += " " + lines[i].strip()
                i += 1
            out.append("<ul>" + "".join(f"<li>{_inline(it)}</li>" for it in items) + "</ul>")
        elif not line.strip():
            i += 1
        else:
            para = []
            while i < len(lines) and lines[i].strip() and not re.match(
                    r"(#{1,6}\s|\s*\||\s*[*-]\s|```)", lines[i]):
                para.append(lines[i].strip())
                i += 1
            out.append("<p>" + _inline(" ".join(para)) + "</p>")
    body = "\n".join(out)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>\n"
            f"<body>\n{body}\n</body></html>\n")
