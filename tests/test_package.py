"""What a user expects of the package: a licence, a citation, a repository that stands alone (its citations
resolve inside it), and one vocabulary in the README and the command line's tables."""

from __future__ import annotations

import re
import subprocess
import tomllib
from pathlib import Path

from uvms_wbc.sim.experiments import NEVER, format_table

ROOT = Path(__file__).resolve().parents[1]
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".json", ".cff", ".cfg", ".yml", ".yaml", ".urdf", ""}


def _repository_files() -> list[Path]:
    try:
        names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        files = [ROOT / n for n in names.splitlines()]
    except (OSError, subprocess.CalledProcessError):
        files = [p for p in ROOT.rglob("*") if ".git" not in p.parts]
    return [p for p in files if p.is_file() and p.suffix in TEXT_SUFFIXES]


def test_licence_and_citation():
    licence = (ROOT / "LICENSE").read_text()
    assert licence.startswith("BSD 3-Clause License") and "uvms_wbc developers" in licence
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"]["text"] == "BSD-3-Clause"
    cff = (ROOT / "CITATION.cff").read_text()
    assert "type: software" in cff and 'doi: "10.3390/jmse13081447"' in cff
    for fact in ("family-names: Liu", "family-names: Chen", "family-names: Zhang", "family-names: Gao",
                 "volume: 13", "issue: 8", "start: 1447", "year: 2025"):
        assert fact in cff, fact


def test_the_repository_refers_to_nothing_outside_it():
    internal = re.compile("shared" + "/|issue [0-9]|PAPER" + "-EQUATIONS")
    hits = [f"{p.relative_to(ROOT)}:{i}" for p in _repository_files()
            for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1) if internal.search(line)]
    assert hits == []


def test_every_cited_section_of_the_equations_page_exists():
    page = (ROOT / "docs" / "equations.md").read_text()
    sections = set(re.findall(r"^## §(\d+) ", page, re.M))
    cited = {}
    for p in _repository_files():
        text = p.read_text(errors="replace")
        if p.name == "equations.md" or "§" not in text:
            continue
        cited.update({n: p.relative_to(ROOT) for n in re.findall(r"§(\d+)", text)})
    assert cited and set(cited) <= sections, {n: str(f) for n, f in cited.items() if n not in sections}


def _readme_results_table() -> tuple[list[str], list[list[str]]]:
    text = (ROOT / "README.md").read_text()
    lines = [ln for ln in text.splitlines() if ln.startswith("| scenario | controller | RMSE (N)")]
    assert len(lines) == 1
    rows = text.split(lines[0])[1].split("\n\n")[0].strip().splitlines()[1:]
    cells = lambda ln: [c.strip() for c in ln.strip("|").split("|")]  # noqa: E731
    return cells(lines[0]), [cells(r) for r in rows]


def test_the_readme_and_the_cli_table_use_the_same_columns_and_mark():
    header, rows = _readme_results_table()
    nan = float("nan")
    table = {"scenario": "x", "failures": {}, "rows": {"case3": {
        "controller": "cwbc", "lambda_f": 0.018, "rmse": 1.49, "settling_time": nan, "overshoot": 3.53,
        "transition_overshoot": 3.53, "transition_peak_rate": 28.8, "settling_time_smoothed": 1.7,
        "rise_time": 0.47, "settled_at": nan, "t_insert": 4.09, "force_mean_last_2s": 9.86, "complete": True}}}
    cli = format_table(table).splitlines()
    cli_header = [c.strip() for c in cli[2].strip("|").split("|")]
    assert set(header) - {"scenario"} <= set(cli_header), set(header) - set(cli_header)
    cli_row = dict(zip(cli_header, [c.strip() for c in cli[4].strip("|").split("|")], strict=True))
    assert cli_row["ST (s)"] == NEVER and cli_row["settled at (s)"] == NEVER
    never_in_readme = {c for r in rows for c in r if not re.fullmatch(r"[-\d.]+|5\.\d.*|CWBC.*|HWBC|OWBC", c)}
    assert never_in_readme == {NEVER}
