"""The garbage collector through a training command's start-up: paused from the command's
first import, on again (with the start-up's objects frozen) before the trainer forks."""

from __future__ import annotations

import gc
import subprocess
import sys

import pytest

from tests.conftest import REPO_ROOT, TINY_RUN, command_env, compose_config


def test_the_train_command_pauses_collection_until_it_is_resumed():
    code = "\n".join([
        "import gc",
        "import circle_agent.train",  # the command's module: torch and Hydra imported
        "assert not gc.isenabled(), 'collection runs through the imports'",
        "assert gc.get_freeze_count() == 0",
        "from circle_agent.run.startup import collection_resumed",
        "garbage = [[]]; garbage[0].append(garbage); del garbage",  # a cycle, unreachable
        "collection_resumed()",
        "assert gc.isenabled()",
        "assert gc.get_freeze_count() > 10_000, gc.get_freeze_count()",
        "collection_resumed()",  # a second call (a sweep's next job) changes nothing
        "assert gc.isenabled()",
    ])
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO_ROOT, env=command_env(),
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]


def test_resuming_what_was_not_paused_changes_nothing():
    from circle_agent.run.startup import collection_resumed

    frozen = gc.get_freeze_count()
    collection_resumed()
    assert gc.isenabled() and gc.get_freeze_count() == frozen


@pytest.mark.parametrize("collector", ["sync", "async"])
def test_the_trainer_resumes_collection_before_it_builds_its_collector(tmp_path, monkeypatch,
                                                                       collector):
    from circle_agent.run import startup, trainer

    seen = []

    def refuse(*args, **kwargs):
        seen.append((gc.isenabled(), gc.get_freeze_count()))
        raise RuntimeError("no collector in this test")

    monkeypatch.setattr(trainer, "make_collector", refuse)
    startup.collection_paused()
    try:
        with pytest.raises(RuntimeError, match="no collector"):
            trainer.Trainer(compose_config([*TINY_RUN, f"collector={collector}"]), tmp_path, "run")
    finally:
        enabled_after = gc.isenabled()
        gc.enable()
        gc.unfreeze()
    assert len(seen) == 1 and seen[0][0] and seen[0][1] > 0  # on, the heap frozen
    assert enabled_after
