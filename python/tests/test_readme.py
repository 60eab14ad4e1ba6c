"""README's "From Python" example runs as written."""

import pathlib
import re

import decohere

README = pathlib.Path(__file__).resolve().parents[2] / "README.md"


def test_the_readme_example_runs(tmp_path, monkeypatch):
    text = README.read_text()
    section = text[text.index("## From Python") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    scope = {}
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["ex"].shape == (16, 2) and scope["g"].shape == (94,)
    assert (tmp_path / "agent.json").exists()
    assert decohere.Agent.load(tmp_path / "agent.json").param_len == 94
    assert scope["vec"].num_envs == 8
