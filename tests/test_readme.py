"""The README's code: the closed loop on your own robot runs and reaches its target; its schema tables are the
parser's."""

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


def test_the_own_robot_example_is_under_30_lines_and_reaches_its_target():
    code = _block("example-own-robot").split("```python\n", 1)[1].rsplit("```", 1)[0]
    assert len(code.strip().splitlines()) < 30
    out, cwd = io.StringIO(), os.getcwd()
    try:
        os.chdir(ROOT)
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README example", "exec"), {})
    finally:
        os.chdir(cwd)
    mm = float(re.search(r"end-effector (\d+\.\d) mm from its target", out.getvalue()).group(1))
    assert mm < 10.0                                      # from 0.42 m away, in 5 s


def test_the_readme_schema_is_the_parsers():
    assert _block("schema") == schema_markdown()
