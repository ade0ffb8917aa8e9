"""Sphinx configuration of monopod's documentation site (`make docs`).

Builds offline: no intersphinx, nothing fetched. The gallery runs examples/ small
(MONOPOD_EXAMPLE_SMALL=1, as the tests do) so that the build stays short on 2 cores.
"""
import os
import re
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ["MONOPOD_EXAMPLE_SMALL"] = "1"
os.environ.setdefault("MONOPOD_EXAMPLE_OUT", tempfile.mkdtemp(prefix="monopod-gallery-"))

from docstring_tidy import tidy_docstring

from monopod.version import __version__

project = "monopod"
author = "the monopod developers"
copyright = "the monopod developers"
version = release = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinxarg.ext",
    "sphinx_gallery.gen_gallery",
    "summary_numbers",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "gallery/*.ipynb", "gallery/*.py",
                    "gallery/*.zip", "gallery/*.json"]
default_role = "code"

myst_enable_extensions = ["colon_fence", "dollarmath", "deflist"]
myst_heading_anchors = 3

autodoc_default_options = {"members": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_mock_imports = []
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()

nitpicky = True
# References into other projects are not checked (no intersphinx: the site builds offline);
# every reference to monopod's own objects is.
nitpick_ignore_regex = [
    (r"py:.*", r"(?!monopod\b).*"),
]

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "gallery",
    "filename_pattern": r".*\.py$",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "matplotlib_animations": False,
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "image_scrapers": ("gallery_files.written_files_scraper",),
}

html_theme = "pydata_sphinx_theme"
html_title = f"monopod {__version__}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_static_path = []
html_copy_source = False
html_show_sourcelink = False



def _tidy(app, what, name, obj, options, lines):
    lines[:] = tidy_docstring(lines, module=what == "module")


def _documented_modules() -> list[str]:
    """The modules the API pages document, in the order of their pages."""
    pages = (DOCS / "api" / "index.rst").read_text().split(":maxdepth: 1", 1)[1].split()
    return [line.split("::", 1)[1].strip()
            for page in pages
            for line in (DOCS / "api" / f"{page}.rst").read_text().splitlines()
            if line.startswith(".. automodule::")]


def _public_names(module) -> list[str]:
    """What autodoc documents of `module`: its __all__, else what it defines (classes and
    functions by their __module__, data by an assignment at the top of its source)."""
    if hasattr(module, "__all__"):
        return list(module.__all__)
    source = Path(module.__file__).read_text()
    return [name for name, value in vars(module).items() if not name.startswith("_")
            and (getattr(value, "__module__", None) == module.__name__
                 or re.search(rf"^{name}\s*[:=]", source, re.MULTILINE))]


def facade_table() -> str:
    """The facade page's list: every name of monopod.__all__, linked to where its API page
    documents it (made at build time, so that it follows __all__)."""
    import importlib

    import monopod
    homes = {}
    for module_name in _documented_modules():
        if module_name == "monopod":
            continue
        module = importlib.import_module(module_name)
        for name in _public_names(module):
            value = getattr(module, name, None)
            homes.setdefault(id(value), f"{module_name}.{name}")
    rows = []
    for name in monopod.__all__:
        value = getattr(monopod, name)
        summary = (value.__doc__ or "").strip().split("\n\n", 1)[0].replace("\n", " ")
        home = homes.get(id(value))
        if home is None and name == "__version__":
            rows.append(f"   * - ``{name}``\n     - the installed version, "
                        "``monopod --version``")
            continue
        if home is None:
            raise ValueError(f"monopod.{name} is not documented on any API page")
        if not callable(value) or isinstance(value, dict):
            summary = f"``{type(value).__name__}``"
        rows.append(f"   * - :py:obj:`{name} <{home}>`\n     - "
                    + tidy_docstring([summary], module=False)[0])
    return (".. list-table::\n   :header-rows: 1\n   :widths: 30 70\n\n"
            "   * - name\n     - what it is\n" + "\n".join(rows) + "\n")


def _fill_facade(app, docname, source):
    if docname == "api/facade":
        source[0] = source[0].replace(".. facade-table::", facade_table())


def setup(app):
    """Docstrings tidied before numpydoc reads them; the facade's table made."""
    app.connect("autodoc-process-docstring", _tidy, priority=100)
    app.connect("source-read", _fill_facade)
