"""The README's code: the closed loop on your own robot runs and reaches its target; the scenario schema it links
to is generated from the parser's tables, so it cannot drift from the code."""

import contextlib
import io
import os
import re
from pathlib import Path

from uvms_wbc.sim.schema_doc import schema_markdown

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def _block(marker: str) -> str:
    m = re.search(rf"<!-- {marker} -->\n(.*?)<!-- /{marker} -->", README, re.S)
    assert m, marker
    return m.group(1)


def test_the_own_robot_example_runs_in_15_lines_and_reaches_its_target(tmp_path):
    code = _block("example-own-robot").split("```python\n", 1)[1].rsplit("```", 1)[0]
    lines = code.strip().splitlines()
    first = next(i for i, line in enumerate(lines) if "load_uvms(" in line)
    assert len(lines) - first <= 15                      # from load_uvms to a run with its metrics
    code = code.replace('"tests/data/', f'"{ROOT}/tests/data/')
    out, cwd = io.StringIO(), os.getcwd()
    try:
        os.chdir(tmp_path)                                # its run folder goes under tmp_path/runs
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README example", "exec"), {})
    finally:
        os.chdir(cwd)
    mm = float(re.search(r"end-effector (\d+\.\d) mm from its target", out.getvalue()).group(1))
    assert mm < 10.0                                      # from 0.42 m away, in 6 s
    run = tmp_path / "runs" / "own-robot"
    assert {"run.h5", "metrics.json", "task_errors.png", "replay.html"} <= {f.name for f in run.iterdir()}


def test_the_readme_links_to_the_generated_schema_page():
    assert "](docs/guide/schema.md)" in README                # the README links to the schema ...
    assert "<!-- schema -->" not in README                   # ... and holds no copy of it that could drift
    page = (ROOT / "docs" / "guide" / "schema.md").read_text()
    assert page.splitlines().count("<!-- schema -->") == 1   # the line the docs build replaces with the schema
    extension = (ROOT / "docs" / "_ext" / "uvms_docs.py").read_text()   # the build fills it from the parser
    assert 'replace("<!-- schema -->", schema_markdown())' in extension
    assert schema_markdown().startswith("**Top level**")
