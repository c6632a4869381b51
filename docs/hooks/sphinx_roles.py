"""MkDocs hook: the docstrings' Sphinx roles as links of the API reference.

The docstrings cross-reference with Sphinx roles (``:class:`~tactile_envs.gpis.Region```,
``:func:`policies.make_policy```, ``:meth:`title <target>```). Rendered as Markdown they read
``:class:<code>...</code>``; this hook turns each into an optional mkdocs-autorefs reference:
a link where the target is documented on the site, plain code where it is not (a relative name,
a third-party object), never a build warning.
"""

from __future__ import annotations

import html
import re

_ROLE = re.compile(
    r":(?:py:)?(?:class|func|meth|mod|data|attr|exc|obj|const|paramref):<code>([^<]*)</code>"
)
_TITLED = re.compile(r"^(?P<title>.*?)\s*&lt;(?P<target>[^&]+)&gt;$")


def _reference(match: re.Match[str]) -> str:
    text = match.group(1).strip()
    titled = _TITLED.match(text)
    if titled:
        title, target = titled["title"], titled["target"].strip()
    else:
        target = text.lstrip("~")
        # ``~a.b.C`` shows ``C``, as Sphinx does.
        title = target.rsplit(".", 1)[-1] if text.startswith("~") else target
    target = target.rstrip("()")
    if not re.fullmatch(r"[A-Za-z_][\w.]*", target):
        return f"<code>{title}</code>"
    return (
        f'<autoref identifier="{html.escape(target, quote=True)}" optional>'
        f"<code>{title}</code></autoref>"
    )


def on_page_content(html_text: str, **kwargs: object) -> str:
    return _ROLE.sub(_reference, html_text)
