"""The garbage collector through a training command's start-up: paused from the command's
first import when it runs as the program, what its imports made frozen uncollected, on
again (with the start-up's objects frozen) before the trainer forks, and on from the start
of a multirun."""

from __future__ import annotations

import gc
import subprocess
import sys

import pytest

from tests.conftest import REPO_ROOT, TINY_RUN, command_env, compose_config


def _python(*lines: str) -> None:
    done = subprocess.run([sys.executable, "-c", "\n".join(lines)], cwd=REPO_ROOT,
                          env=command_env(), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]


def test_the_command_run_as_the_program_pauses_collection():
    _python(
        "import gc, runpy, sys",
        "sys.argv = ['circle_agent.train', '--help']",  # runs the module, exits after help
        "try:",
        "    runpy.run_module('circle_agent.train', run_name='__main__')",
        "except SystemExit as done:",
        "    assert done.code in (0, None), done.code",
        "assert 'torch' in sys.modules",
        "assert not gc.isenabled(), 'collection ran through the imports'",
        "assert gc.get_freeze_count() > 100_000, 'the imports were not frozen'",
    )


@pytest.mark.parametrize("how", ["import circle_agent.train",
                                 "import runpy; runpy.run_module('circle_agent.train', "
                                 "run_name='__mp_main__')"],
                         ids=["by name", "as a spawned process's main"])
def test_the_module_imported_otherwise_leaves_collection_on(how):
    _python("import gc", how, "assert gc.isenabled()", "assert gc.get_freeze_count() == 0")


def test_resuming_collects_freezes_and_turns_collection_on_once():
    _python(
        "import gc",
        "from circle_agent.run.startup import collection_paused, collection_resumed",
        "import torch",
        "collection_paused()",
        "garbage = [[]]; garbage[0].append(garbage); del garbage",  # a cycle, unreachable
        "assert not gc.isenabled()",
        "collection_resumed()",
        "assert gc.isenabled()",
        "frozen = gc.get_freeze_count()",
        "assert frozen > 10_000, frozen",
        "collection_resumed()",  # again (a sweep's next job): nothing more
        "assert gc.isenabled() and gc.get_freeze_count() == frozen",
    )


def test_kept_unscanned_freezes_garbage_uncollected_and_the_resume_collects_what_came_after():
    _python(
        "import gc, weakref",
        "from circle_agent.run.startup import collection_paused, collection_resumed, "
        "kept_unscanned",
        "class Node: pass",
        "def cycle():",
        "    node = Node(); node.me = node",  # unreachable once the function returns
        "    return weakref.ref(node)",
        "collection_paused()",
        "before = cycle()",
        "kept_unscanned()",
        "frozen = gc.get_freeze_count()",
        "assert frozen > 0 and before() is not None",
        "after = cycle()",
        "collection_resumed()",
        "assert after() is None, 'the resume did not collect what came after the freeze'",
        "assert before() is not None, 'a frozen object was scanned'",
        "assert gc.isenabled() and gc.get_freeze_count() >= frozen",
        "frozen = gc.get_freeze_count()",
        "kept_unscanned()",  # collection runs again: nothing more is frozen
        "assert gc.get_freeze_count() == frozen",
    )


def test_a_multirun_turns_collection_on_as_it_starts():
    _python(
        "import gc",
        "from omegaconf import OmegaConf",
        "from circle_agent.run.startup import collection_paused",
        "from circle_agent.run.sweeps import CollectionResumedForSweeps",
        "collection_paused()",
        "CollectionResumedForSweeps().on_multirun_start(OmegaConf.create({}))",
        "assert gc.isenabled() and gc.get_freeze_count() > 0",
    )


def test_the_train_config_registers_the_multirun_callback():
    from hydra import compose, initialize_config_dir

    from circle_agent.run.config import CONF_DIR

    with initialize_config_dir(str(CONF_DIR), version_base=None):
        cfg = compose("config", return_hydra_config=True)
    targets = [callback._target_ for callback in cfg.hydra.callbacks.values()]
    assert "circle_agent.run.sweeps.CollectionResumedForSweeps" in targets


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
        startup._paused = False  # this worker's later tests start as they would have
        gc.enable()
        gc.unfreeze()
    assert len(seen) == 1 and seen[0][0] and seen[0][1] > 0  # on, the heap frozen
    assert enabled_after
