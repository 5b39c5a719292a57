"""The documentation site builds with every warning an error (a broken link, an API name that is
not found): `mkdocs build --strict`, as mkdocs.yml asks; and the README stays a front page."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]


def test_the_site_builds_strict(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    for page in ("index.html", "scenarios/index.html", "model/index.html", "api/index.html"):
        assert (tmp_path / "site" / page).is_file(), page
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert "wip_fmu.runs.execute" in api
    # the docstrings' reST roles are written as the code they mark (tools/mkdocs_hooks.py)
    assert "<code>bind</code>" in api and not re.search(r":(func|class|meth|mod):<code>", api)
    # names in table cells are not split (docs/stylesheets/extra.css, linked from every page)
    assert "stylesheets/extra.css" in api
    assert "word-break: normal" in (tmp_path / "site" / "stylesheets" / "extra.css").read_text()


def test_the_readme_is_a_front_page_that_points_into_the_docs():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    for page in ("getting-started", "scenarios", "studies", "model", "fmus", "tools", "master", "speed", "api"):
        assert f"(docs/{page}.md" in text, page
    assert "../shared" not in text and all("../shared" not in p.read_text() for p in (ROOT / "docs").glob("*.md"))


def test_the_citation_file_names_the_software_and_the_paper():
    yaml = pytest.importorskip("yaml")
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["cff-version"] == "1.2.0" and citation["type"] == "software" and citation["authors"]
    import wip_fmu

    assert citation["version"] == wip_fmu.__version__
    paper = citation["references"][0]
    assert paper["type"] == "article" and "Unicycle System under Bounded Disturbances" in paper["title"]


def _fmu_table(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("| `Wip") or line.startswith("| FMU |")]


def test_the_home_page_and_the_readme_show_the_same_fmus_and_platforms():
    """The two front pages (the repository's and the site's) say the same of what the FMUs are and
    where they run, each registered FMU a row: one edited without the other fails here."""
    from wip_fmu.registry import names

    readme, home = (ROOT / "README.md").read_text(), (ROOT / "docs" / "index.md").read_text()
    assert [row.split("`")[1] for row in _fmu_table(readme)[1:]] == names()
    assert _fmu_table(readme) == _fmu_table(home)

    def platforms(text: str) -> str:
        return " ".join(text.split("Platforms:", 1)[1].split("\n\n", 1)[0].split())

    assert platforms(readme) == platforms(home)


#: the figures of the docs that a run of the paper's scenario draws: the docs' file -> the run's
FIGURES = {
    "paper_overview.png": "overview.png",
    "paper_figure7.png": "figure7_disturbance.png",
    "paper_figure8.png": "figure8_sliding.png",
}


@pytest.mark.slow
def test_the_front_figure_and_the_papers_figures_are_what_a_run_draws_now(fmus, tmp_path):
    """`wip-fmu run paper --plot` drawn now against the figures the README and the docs show: the
    same size and at most an RMS of 3 (of 255) apart, which a font's antialiasing stays under and a
    changed panel, legend or band does not (a stale figure measured 12.8 and 28.7). Regenerate
    them with `wip-fmu run paper --plot -o OUT` and copy OUT's files over docs/figures/."""
    from matplotlib.testing.compare import compare_images

    from wip_fmu.cli import main

    paper, folder = str(ROOT / "scenarios" / "paper.toml"), str(fmus["WipPlant"].parent)
    assert main(["run", paper, "-q", "--plot", "-o", str(tmp_path), "--fmus", folder]) == 0
    for shown, drawn in FIGURES.items():
        failure = compare_images(str(ROOT / "docs" / "figures" / shown), str(tmp_path / drawn), tol=3)
        assert failure is None, f"docs/figures/{shown} is not what a run draws now: {failure}"
