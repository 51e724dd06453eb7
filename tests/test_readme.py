"""The README's Python example runs as printed."""

import re

from conftest import ROOT


def test_readme_python_example_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "README has a Python example"
    monkeypatch.chdir(ROOT)
    code = blocks[0].replace('path="proposed_both.png"', f'path="{tmp_path / "p.png"}"')
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert (tmp_path / "p.png").exists()
    assert isinstance(namespace["tau_m"], float)
