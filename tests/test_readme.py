"""The README's Python example runs as printed."""

import re

from conftest import ROOT


def test_readme_python_example_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "README has a Python example"
    monkeypatch.chdir(ROOT)
    printed = 'path="results/proposed_both.png"'
    assert printed in blocks[0], "the example writes its figure under results/, not into the repository"
    code = blocks[0].replace(printed, f'path="{tmp_path / "figures" / "p.png"}"')
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert (tmp_path / "figures" / "p.png").exists()
    assert isinstance(namespace["tau_m"], float)
    assert namespace["stiffer"].get("plant.K") == 150.0 and namespace["stiffer"].get("model.K") == 100.0
    assert namespace["study"].n == 20 and 0 <= namespace["study"].summary()["meets_bound"] <= 1
