"""What the docs say holds: every relative link resolves inside the repository, every doc
cites the package's own equations page, and the numbers a doc or a help text states are
those of the specs they describe (read here with plain YAML, a second reader)."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from arnnedvsc_ros.cli import build_parser

REPO = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
PAGES = sorted([REPO / "README.md", REPO / "benchmarks" / "RESULTS.md",
                *(REPO / "docs").rglob("*.md")])
WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def _links(page: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)  # code is not a link
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t)]


def test_every_relative_link_resolves_inside_the_repository():
    bad = []
    for page in PAGES:
        for target in _links(page):
            path = target.split("#", 1)[0]
            if not path:
                continue  # an anchor on the same page
            dest = (page.parent / path).resolve()
            if not dest.exists() or REPO.resolve() not in (dest, *dest.parents):
                bad.append(f"{page.relative_to(REPO)}: {target}")
    assert not bad, bad
    assert sum(len(_links(p)) for p in PAGES) > 30  # the pages do link (the regex reads them)


def test_nothing_points_outside_the_repository():
    for page in PAGES:
        text = page.read_text()
        assert "../shared" not in text and "/work/" not in text, page


def test_every_doc_cites_the_equations_page():
    eq = REPO / "docs" / "equations.md"
    assert eq.exists()
    missing = [p.name for p in (REPO / "docs").glob("*.md")
               if p != eq and not any(t.split("#")[0] == "equations.md" for t in _links(p))]
    assert not missing, missing
    assert "docs/equations.md" in _links(REPO / "README.md")


def test_robustness_help_counts_the_spec_ablations():
    doc = yaml.safe_load((REPO / "config" / "sweep_full.yaml").read_text())
    # the spec's own comments name its ablations
    text = (REPO / "config" / "sweep_full.yaml").read_text()
    marked = {m for m in re.findall(r"^  (\w+):.*#.*ablation", text, flags=re.M)}
    marked |= {c for c in doc["controllers"] if c.startswith("robot_")}
    n = len(marked)
    assert n >= 2
    sub = build_parser()._subparsers._group_actions[0].choices["robustness"]
    helptext = " ".join(sub.format_help().split())
    assert f"and {WORDS[n]} ablations" in helptext, helptext
    page = (REPO / "docs" / "robustness.md").read_text()
    assert page.count(": ablation: `robot") == n


def test_tuning_page_states_the_spec_runs_per_trial():
    spec = yaml.safe_load((REPO / "config" / "tune_robot.yaml").read_text())
    runs = len(spec["scenarios"]) * spec["seeds"]
    twins = len(spec["objective"]["ablation"]["scenarios"]) * spec["seeds"]
    seconds = spec["set"]["sim.duration"]
    text = " ".join((REPO / "docs" / "tuning.md").read_text().split())
    assert f"has {runs} runs of {seconds:g} s per trial, plus {twins} learning-off twins" in text
    assert "full Python closed loop" not in text
