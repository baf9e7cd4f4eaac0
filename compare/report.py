"""Self-contained HTML reports (pictures embedded as base64 data URIs).

The report renders from the comparison's JSON result and never recomputes: every
number shown comes from that dict (``numbers_table``), so every number in the
report is also in the JSON.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

__all__ = ["numbers_table", "render_report", "embed_png"]

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:2em;max-width:1200px;color:#222}
h1{font-size:1.5em} h2{font-size:1.15em;margin-top:1.6em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;font-size:.9em} td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left}
th{background:#f4f4f4} .pics{display:flex;flex-wrap:wrap;gap:1em} figure{margin:0;max-width:560px}
figure img{max-width:100%;border:1px solid #ddd} figcaption{font-size:.85em;color:#555}
.note{font-size:.85em;color:#555}
"""


def embed_png(path_or_bytes) -> str:
    """A data URI of a PNG file (or bytes)."""
    data = path_or_bytes if isinstance(path_or_bytes, bytes) else Path(path_or_bytes).read_bytes()
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _fmt(v) -> str:
    if v is None:
        return "null"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "null"
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return html.escape(str(v))


def numbers_table(result: dict, keys: list[tuple[str, str]]) -> str:
    """An HTML table of (label, JSON key) rows, values taken from ``result``."""
    rows = "".join(f"<tr><th>{html.escape(label)}</th><td><code>{html.escape(key)}</code></td>"
                   f"<td>{_fmt(result.get(key))}</td></tr>" for label, key in keys)
    return f"<table><tr><th>quantity</th><th>JSON key</th><th>value</th></tr>{rows}</table>"


def render_report(title: str, sections: list[tuple[str, str]], pictures: list[tuple[str, str]]) -> str:
    """The whole page.

    Parameters
    ----------
    title : str
    sections : list of (heading, html)
    pictures : list of (caption, data URI)
    """
    pics = "".join(f'<figure><img alt="{html.escape(c)}" src="{u}"><figcaption>{html.escape(c)}</figcaption>'
                   f"</figure>" for c, u in pictures)
    body = "".join(f"<h2>{html.escape(h)}</h2>{s}" for h, s in sections)
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>"
            f"<div class='pics'>{pics}</div>{body}</body></html>")
