"""The campaign's QA page: one static HTML file with the figures beside it."""

from __future__ import annotations

import html
from dataclasses import dataclass, field


@dataclass
class Figure:
    file: str  # PNG beside index.html
    title: str
    caption: str  # what a good result looks like


@dataclass
class Section:
    title: str
    intro: str = ""
    tables: list = field(default_factory=list)  # (caption, header list, rows list)
    figures: list = field(default_factory=list)
    missing: list = field(default_factory=list)  # sentences: what was not produced and why


_STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:0;color:#1d2733;background:#f4f6f8}
header{background:#17324d;color:#fff;padding:18px 32px}
header h1{margin:0;font-size:22px} header p{margin:4px 0 0;opacity:.85}
nav{background:#fff;border-bottom:1px solid #d5dbe1;padding:8px 32px;position:sticky;top:0}
nav a{margin-right:18px;color:#17324d;text-decoration:none;font-weight:600}
main{padding:8px 32px 48px;max-width:1400px}
section{background:#fff;border:1px solid #d5dbe1;border-radius:6px;margin:18px 0;padding:14px 22px}
h2{font-size:19px;margin:6px 0 10px;color:#17324d}
figure{margin:14px 0;border-top:1px solid #eef1f4;padding-top:10px}
figure img{max-width:100%;height:auto;border:1px solid #e2e6ea}
figcaption{font-size:14px;color:#3c4a58;margin-top:6px} figcaption b{color:#1d2733}
table{border-collapse:collapse;font-size:14px;margin:8px 0 14px}
th,td{border:1px solid #d5dbe1;padding:4px 9px;text-align:left} th{background:#eef2f6}
.missing{color:#8a5300;background:#fff6e5;border:1px solid #f0d9a8;padding:6px 10px;border-radius:4px}
.ok{color:#1e6b34;font-weight:600} .bad{color:#a12a2a;font-weight:600}
"""

_SCRIPT = """
window.__errors = [];
window.addEventListener('error', function (e) { window.__errors.push(String(e.message || e.type)); }, true);
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var broken = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); });
  document.body.setAttribute('data-images', imgs.length);
  document.body.setAttribute('data-broken-images', broken.map(function (i) { return i.getAttribute('src'); }).join(' '));
  document.body.setAttribute('data-errors', window.__errors.length);
  document.body.setAttribute('data-loaded', 'yes');
});
"""


def _table(caption, header, rows):
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><caption style='text-align:left;font-weight:600;padding:4px 0'>{html.escape(caption)}</caption><tr>{head}</tr>{body}</table>"


def render_report(title: str, subtitle: str, sections: list[Section], *, refresh_s: float | None = None) -> str:
    """The whole page as a string (no external resources but the PNGs beside it).

    ``refresh_s`` makes an open browser reload the page that often (live reduction).
    """
    nav = "".join(f"<a href='#s{k}'>{html.escape(s.title)}</a>" for k, s in enumerate(sections))
    parts = []
    for k, s in enumerate(sections):
        items = [f"<section id='s{k}'><h2>{html.escape(s.title)}</h2>"]
        if s.intro:
            items.append(f"<p>{s.intro}</p>")
        for sentence in s.missing:
            items.append(f"<p class='missing'>{html.escape(sentence)}</p>")
        for caption, header, rows in s.tables:
            items.append(_table(caption, header, rows))
        for f in s.figures:
            items.append(
                f"<figure><img src='{html.escape(f.file)}' alt='{html.escape(f.title)}' loading='eager'>"
                f"<figcaption><b>{html.escape(f.title)}.</b> {html.escape(f.caption)}</figcaption></figure>"
            )
        items.append("</section>")
        parts.append("".join(items))
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>" + (f"<meta http-equiv='refresh' content='{refresh_s:g}'>" if refresh_s else "") + ""
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style><script>{_SCRIPT}</script></head>"
        f"<body><header><h1>{html.escape(title)}</h1><p>{html.escape(subtitle)}</p></header>"
        f"<nav>{nav}</nav><main>{''.join(parts)}</main></body></html>\n"
    )
