"""The README's Python examples run as written."""

import re
from pathlib import Path


def readme_python_blocks() -> list[str]:
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, re.S)


def test_readme_python_examples_run():
    interface, chase = readme_python_blocks()  # "Python interface", then "Scripted baselines"
    namespace: dict = {}
    exec(compile(interface, "README.md", "exec"), namespace)
    assert namespace["result"].obs_uav.shape == (256, 3, 26)
    assert namespace["obs"]["target"].shape == (23,)
    namespace = {}
    exec(compile(chase, "README.md", "exec"), namespace)
    episodes = namespace["episodes"]
    assert len(episodes) == 1000 and {"success@10", "end_cause"} <= set(episodes[0])
