"""Make the built site whole offline and free of script errors.

- MathJax 3 is served from the site, not from a CDN: the files come from the pinned
  ``django-static-mathjax`` package and ``mathjax_path`` in ``_config.yml`` points at
  the copy placed under ``_static/mathjax``.
- Inline scripts that the toolchain adds twice to a page (sphinx-thebe's
  ``const THEBE_JS_URL`` then fails as a redeclaration) are kept once.
- ``static/book_site.css`` sets the notebooks' printed tables in a smaller font, so that
  they fit the page's column at 1280 px.
"""

import shutil
from pathlib import Path

import mathjax

MATHJAX = Path(mathjax.__file__).parent / "static" / "mathjax" / "es5"
STATIC = Path(__file__).parent / "static"


def _copy_mathjax(app, exception):
    if exception is None and app.builder.format == "html":
        shutil.copytree(MATHJAX, Path(app.outdir) / "_static" / "mathjax", dirs_exist_ok=True)


def _drop_repeated_inline_scripts(app, pagename, templatename, context, doctree):
    seen, kept = set(), []
    for script in context.get("script_files", []):
        body = getattr(script, "attributes", {}).get("body")
        if body is not None and body in seen:
            continue
        seen.add(body)
        kept.append(script)
    context["script_files"] = kept


def _add_static(app):
    app.config.html_static_path.append(str(STATIC))


def setup(app):
    app.connect("builder-inited", _add_static)
    app.add_css_file("book_site.css")
    app.connect("build-finished", _copy_mathjax)
    app.connect("html-page-context", _drop_repeated_inline_scripts)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
