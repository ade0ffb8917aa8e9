"""The documentation is kept true: the README's and the guide's Python snippets run, the
README's headline results are summary.json's, every number a guide page quotes names a
value summary.json has, and the README stays a front page."""
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = sorted((ROOT / "docs").glob("**/*.md"))
SLOW_PAGES = {"optimisation.md"}   # its OCP solves take seconds each


def _summary_numbers():
    spec = importlib.util.spec_from_file_location(
        "summary_numbers", ROOT / "docs" / "_ext" / "summary_numbers.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def python_blocks(path: Path) -> list[str]:
    """The ```python blocks of a Markdown file, in order."""
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), re.MULTILINE | re.DOTALL)


def _pages_with_snippets():
    for path in (README, *PAGES):
        if python_blocks(path):
            marks = [pytest.mark.slow] if path.name in SLOW_PAGES else []
            yield pytest.param(path, id=str(path.relative_to(ROOT)), marks=marks)


@pytest.mark.parametrize("path", list(_pages_with_snippets()))
def test_the_python_snippets_run(path, tmp_path, monkeypatch):
    """Each page's snippets run in order in one namespace, as a reader would paste them,
    in a folder of their own that sees the committed reproduction/."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    (tmp_path / "reproduction").symlink_to(ROOT / "reproduction")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__snippet__"}
    for number, block in enumerate(python_blocks(path), 1):
        code = compile(block, f"{path.name}, python block {number}", "exec")
        exec(code, namespace)
    plt.close("all")


def test_the_readme_and_the_guide_have_snippets():
    assert python_blocks(README)
    assert sum(len(python_blocks(page)) for page in PAGES) >= 8


def test_the_headline_results_are_summary_json_s():
    table = _summary_numbers().headline_table()
    assert table in README.read_text(), (
        "README.md's headline results are stale: python docs/_ext/summary_numbers.py")


def test_every_number_a_page_quotes_is_in_summary_json():
    numbers = _summary_numbers()
    specs = [spec for page in PAGES
             for spec in re.findall(r"\{summary\}`([^`]+)`", page.read_text())]
    assert len(specs) >= 20
    for spec in specs:
        text = numbers.render(spec)
        assert text and text != "None", spec


def test_the_roles_render_what_summary_json_holds():
    numbers = _summary_numbers()
    summary = {"a": {"b": [0.5, {"c": 0.000281}]}}
    assert numbers.render("a.b.0", summary) == "0.5"
    assert numbers.render("a.b.1.c*1000:.2f", summary) == "0.28"
    with pytest.raises(KeyError):
        numbers.render("a.missing", summary)


def test_the_readme_is_a_front_page():
    lines = README.read_text().splitlines()
    assert len(lines) <= 200, len(lines)
    text = "\n".join(lines)
    assert text.index("make demo") < text.index("make test") < text.index("## ")
    for page in ("docs/getting_started.md", *(f"docs/guide/{p.name}" for p in
                                              sorted((ROOT / "docs" / "guide").glob("*.md")))):
        assert f"({page})" in text, page


def test_make_docs_builds_offline_with_warnings_as_errors():
    makefile = (ROOT / "Makefile").read_text()
    docs_rule = makefile.split("\ndocs:", 1)[1].split("\n\n", 1)[0]
    assert "sphinx-build" in docs_rule and "-W" in docs_rule and "--keep-going" in docs_rule
    test_all = makefile.split("\ntest-all:", 1)[1].split("\n\n", 1)[0]
    assert "$(MAKE) docs" in test_all
    conf = (ROOT / "docs" / "conf.py").read_text()
    assert "sphinx.ext.intersphinx" not in conf and "nitpicky = True" in conf


