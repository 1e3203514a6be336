"""Every documented command answers ``--help`` with its usage, options and an example."""

from __future__ import annotations

import pytest

from tests.conftest import REPO_ROOT, run_module

COMMANDS = {
    "circle_agent.train": ["config groups", "exploration: directional", "resume=RUN_DIR"],
    "circle_agent.evaluate": ["checkpoint=PATH", "eval.steps"],
    "circle_agent.report": ["RUN_OR_SWEEP_DIR"],
    "circle_agent.bench": ["repeats=N", "train_frames=N"],
    "circle_agent.noise": ["octaves", "logger: csv, none, wandb"],
    "circle_agent.maze": ["maze: 1d, 2d", "iterations"],
    "circle_agent.study": ["study.seeds", "ablation", "exploration"],
    "circle_agent.study.markdown": ["STUDY_DIR", "oracle=METRES"],
    "circle_agent.bench.her_relabels": ["steps=N", "draws=N"],
}


@pytest.mark.parametrize("module", sorted(COMMANDS))
def test_every_command_answers_help(module):
    result = run_module(module, ["--help"], REPO_ROOT, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    text = result.stdout
    assert "usage" in text.lower() and "example" in text.lower()
    assert f"python -m {module} " in text  # the usage line or an example names the command
    for option in COMMANDS[module]:
        assert option in text, option
    # Only the groups the app uses: never the schema folders of conf/.
    assert "schema/" not in text
    assert "``" not in text and ":func:" not in text  # plain text, not reST


def test_evaluate_refuses_an_unknown_flag_in_one_line():
    result = run_module("circle_agent.evaluate", ["--frobnicate"], REPO_ROOT)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and "--frobnicate" in lines[0]
