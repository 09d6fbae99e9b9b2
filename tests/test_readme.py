"""The README and docs as a user reads them: examples run, commands exist, tables match the code."""

import re
from pathlib import Path

import pytest
import typer
import yaml

from harness.cli import app
from harness.sinks.record import COLUMNS
from harness.world.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
USER_DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def blocks(path: Path, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", path.read_text(), re.S)


def test_readme_is_a_short_guide_that_links_to_existing_docs():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 300
    for link in re.findall(r"\]\((docs/[^)#]+)", text):
        assert (ROOT / link).is_file(), link
    for doc in USER_DOCS:
        assert "DESIGN" not in doc.read_text(), doc.name  # users do not have the design notes


def test_readme_python_examples_run():
    interface, runner = blocks(ROOT / "README.md", "python")
    namespace: dict = {}
    exec(compile(interface, "README.md", "exec"), namespace)
    assert namespace["result"].obs_uav.shape == (256, 3, 26)
    assert namespace["obs"]["target"].shape == (23,)
    namespace = {}
    exec(compile(runner, "README.md", "exec"), namespace)
    steps, episodes = namespace["steps"], namespace["episodes"]
    assert len(steps) == sum(4 * (e["steps"] + 1) for e in episodes)


def test_readme_scenario_example_is_a_valid_scenario():
    (example,) = blocks(ROOT / "README.md", "yaml")
    scenario = load_scenario(yaml.safe_load(example))
    assert scenario.level == 2 and scenario.home.altitude_m == 300.0


def test_scripted_doc_example_runs():
    (chase,) = blocks(ROOT / "docs" / "scripted.md", "python")
    namespace: dict = {}
    exec(compile(chase.replace("1000, seed", "20, seed"), "scripted.md", "exec"), namespace)
    assert len(namespace["episodes"]) == 20 and {"success@10", "end_cause"} <= set(namespace["episodes"][0])


def test_record_doc_lists_every_column_in_order():
    text = (ROOT / "docs" / "record.md").read_text()
    rows = re.findall(r"^\| `(\w+)` \| (\w+) \|", text, re.M)
    assert rows == [(name, kind) for name, kind, _, _ in COLUMNS]


def _commands(text: str) -> list[str]:
    """Every `harness ...` command in inline code or code blocks."""
    spans = re.findall(r"`([^`\n]*harness [^`\n]*)`", text) + [
        line for block in re.findall(r"```(?:bash)?\n(.*?)```", text, re.S) for line in block.splitlines()]
    commands = []
    for span in spans:
        for part in re.split(r"&&|;", span):
            match = re.search(r"(?:^|\s|/)harness ([a-z][\w-]*)(?: \{([\w\\|-]+)\})?(.*)", part.strip())
            if match:  # `harness bench {world\|jsbsim} ...` names several subcommands
                subs = match.group(2).replace("\\", "").split("|") if match.group(2) else [""]
                commands += [f"{match.group(1)} {sub}{match.group(3)}" for sub in subs]
    return commands


def _resolve(words: list[str]):
    """The (sub)command the words name, and the words left."""
    command = typer.main.get_command(app)
    while hasattr(command, "commands") and words and words[0] in command.commands:
        command = command.commands[words.pop(0)]
    return command, words


@pytest.mark.parametrize("doc", [d for d in USER_DOCS if d.name != "experiments.md"], ids=lambda d: d.name)
def test_every_documented_command_and_option_exists(doc):
    commands = _commands(doc.read_text())
    for text in commands:
        command, rest = _resolve(text.split())
        assert not hasattr(command, "commands"), (doc.name, text)  # a real subcommand, not a group
        known = {opt for param in command.params for opt in (*param.opts, *param.secondary_opts)}
        for option in re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", " ".join(rest)):
            assert option in known | {"--help"}, (doc.name, text, option)
