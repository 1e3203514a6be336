"""Every code block of README.md and of the docs pages (``docs/*.md``) does what it says.

- ``python`` blocks run, with the README's example run dir replaced by a run dir
  holding a checkpoint made here (untrained weights: the shapes and the calls
  are what is checked, not what a policy learned).
- ``bash`` blocks: each ``python -m circle_agent.<hydra app> ...`` command
  composes: ``--cfg job`` on the same overrides exits 0, once per job of a sweep
  (``-m``: the jobs expanded by Hydra's basic sweeper), and the training
  config it composes passes the project's checks. Other ``circle_agent``
  commands answer ``--help``. Commands of other programs (``pip``, ``ray``)
  are left out, each named in the test's parameters.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import re
import shlex
import sys

import pytest
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser

from circle_agent.run.checkpoint import BEST, CHECKPOINT_DIR
from tests.conftest import (
    REPO_ROOT,
    agent_for,
    checkpoint_for,
    compose_config,
    exploration_for,
)

DOCUMENTS = {
    str(path.relative_to(REPO_ROOT)): path.read_text()
    for path in [REPO_ROOT / "README.md", *sorted((REPO_ROOT / "docs").glob("*.md"))]
}
BLOCK = re.compile(r"^( *)```(\w*)\n(.*?)^\1```", re.DOTALL | re.MULTILINE)
EXAMPLE_RUN_DIR = "outputs/2026-12-12/10-00-00"
HYDRA_APPS = {
    "circle_agent.train": "circle_agent.train",
    "circle_agent.noise": "circle_agent.noise.__main__",
    "circle_agent.maze": "circle_agent.maze.__main__",
}
HELP_MAINS = {
    "circle_agent.evaluate": "circle_agent.run.evaluate_cli",
    "circle_agent.export": "circle_agent.run.export_cli",
    "circle_agent.report": "circle_agent.report",
    "circle_agent.bench": "circle_agent.bench.__main__",
    "circle_agent.study.markdown": "circle_agent.study.markdown",
    "circle_agent.study.robustness": "circle_agent.study.robustness",
}


def blocks(language: str, only: str | None = None) -> list[tuple[str, str]]:
    """``("file:line", code)`` of the documents' blocks in ``language`` (of ``only``)."""
    found = []
    for name, text in DOCUMENTS.items():
        if only is not None and name != only:
            continue
        for match in BLOCK.finditer(text):
            if match.group(2) == language:
                line = text[: match.start()].count("\n") + 1
                indent = len(match.group(1))
                code = "\n".join(row[indent:] for row in match.group(3).splitlines())
                found.append((f"{name}:{line}", code))
    return found


def commands() -> list[tuple[str, dict[str, str], list[str]]]:
    """Every command of the bash blocks: ``("file:line", env prefixes, argv)``."""
    found = []
    for line, code in blocks("bash"):
        for text in code.replace("\\\n", " ").splitlines():
            for part in text.split("&&"):
                argv, env = shlex.split(part, comments=True), {}
                while argv and re.match(r"^[A-Z_]+=", argv[0]):
                    key, _, value = argv.pop(0).partition("=")  # MUJOCO_GL=osmesa, ...
                    env[key] = value
                if argv:
                    found.append((line, env, argv))
    return found


def test_the_documents_have_the_blocks_this_test_reads():
    assert len(blocks("python")) >= 2 and len(blocks("bash")) >= 10
    assert any(argv[:3] == ["python", "-m", "circle_agent.train"] for *_, argv in commands())
    assert len(blocks("bash", only="README.md")) >= 3


# ------------------------------------------------------------------ python blocks


@pytest.fixture(scope="module")
def example_run_dir(tmp_path_factory):
    from circle_agent.run.export_cli import main as export_main

    cfg = compose_config(["eval.steps=50", "eval.window_start=10"])
    run_dir = tmp_path_factory.mktemp("run")
    checkpoint_for(agent_for(cfg), exploration_for(cfg), {}, cfg).save(
        run_dir / CHECKPOINT_DIR / BEST
    )
    assert export_main([f"checkpoint={run_dir}"]) == 0  # its checkpoints/export/
    return run_dir


@pytest.mark.parametrize(("line", "code"), blocks("python"), ids=lambda v: str(v)[:40])
def test_python_block_runs(line, code, example_run_dir, capsys):
    namespace: dict = {"__name__": f"block_{line}"}
    exec(compile(code.replace(EXAMPLE_RUN_DIR, str(example_run_dir)), line, "exec"), namespace)
    if "load_policy" in code:  # the evaluation env: one robot, eval.steps steps
        assert tuple(namespace["xy"].shape) == (50, 2)
        assert '"steps": 50' in capsys.readouterr().out.replace("'", '"')
    if "CircleController" in code:  # a command of the action grid at the linear speed
        assert namespace["v"] == 0.3 and namespace["omega"] in namespace["controller"].omegas
    if "gym.make" in code:
        assert namespace["observation"].tolist() == [0.0, 0.0, 1.0, 0.0]


# ------------------------------------------------------------------ bash blocks


def _hydra_jobs(args: list[str]) -> list[list[str]]:
    """The jobs of a command line: one, or a sweep's as Hydra's basic sweeper expands them."""
    sweep = "-m" in args or "--multirun" in args
    overrides = [a for a in args if a not in ("-m", "--multirun", "--cfg", "job")]
    if not sweep:
        return [overrides]
    parsed = OverridesParser.create().parse_overrides(overrides)
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


def _run_main(module: str, argv: list[str]) -> tuple[int, str]:
    main = importlib.import_module(module).main
    saved = sys.argv
    sys.argv, out = [module, *argv], io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            code = main() if module not in HELP_MAINS.values() else main(argv)
    except SystemExit as exit_:
        code = exit_.code
    finally:
        sys.argv = saved
    return code or 0, out.getvalue()


def _circle_agent_commands():
    for where, env, argv in commands():
        if argv[:2] == ["python", "-m"] and argv[2].startswith("circle_agent."):
            yield pytest.param(argv[2], argv[3:], env, id=f"{where}:{' '.join(argv[2:])[:60]}")


def test_commands_of_other_programs_are_only_pip_ray_wandb_and_git_show():
    others = {argv[0] for *_, argv in commands() if argv[:2] != ["python", "-m"]}
    assert others <= {"pip", "ray", "wandb", "git"}, others
    assert all(argv[:2] == ["git", "show"] for *_, argv in commands() if argv[0] == "git")


def test_a_git_show_names_a_file_of_that_commit():
    import shutil
    import subprocess

    shows = [argv[2] for *_, argv in commands() if argv[:2] == ["git", "show"]]
    assert shows, "no git show command in the docs"
    if shutil.which("git") is None or not (REPO_ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    shallow = subprocess.run(["git", "rev-parse", "--is-shallow-repository"], cwd=REPO_ROOT,
                             capture_output=True, text=True).stdout.strip()
    if shallow == "true":
        pytest.skip("a shallow clone holds no older commits")
    for show in shows:
        found = subprocess.run(["git", "cat-file", "-e", show], cwd=REPO_ROOT)
        assert found.returncode == 0, f"git show {show}: no such file at that commit"


@pytest.mark.slow  # each composes a whole Hydra app: seconds apiece, dozens of commands
@pytest.mark.parametrize(("module", "args", "env"), list(_circle_agent_commands()))
def test_bash_command_composes_or_answers_help(module, args, env, capsys, monkeypatch):
    for key, value in env.items():  # e.g. MUJOCO_GL=osmesa, which eval.video=true needs
        monkeypatch.setenv(key, value)
    if module in HYDRA_APPS:
        for job in _hydra_jobs(args):
            code, out = _run_main(HYDRA_APPS[module], [*job, "--cfg", "job"])
            assert code == 0, (job, capsys.readouterr().err)
            assert out.startswith(("seed:", "maze:", "iterations:"))
            if module == "circle_agent.train":
                from circle_agent.run.config import validate

                validate(compose_config([o for o in job if not o.startswith("hydra")]))
    elif module == "circle_agent.study":
        from circle_agent.study.spec import load_study, parse_command_line

        study, options = parse_command_line(load_study(args[0]), args[1:])
        assert study.arms and options.dir.name == args[0]
    else:
        assert module in HELP_MAINS, f"{module}: a README command this test does not know"
        code, out = _run_main(HELP_MAINS[module], ["--help"])
        assert code == 0 and "usage" in out.lower()


# ------------------------------------------------------------------ the landing page and the site


def test_the_readme_is_a_landing_page():
    lines = DOCUMENTS["README.md"].splitlines()
    assert len(lines) <= 300
    headings = [line for line in lines if line.startswith("## ")]
    for needed in ("## Install", "## Train", "## Watch the results", "## Read more"):
        assert needed in headings


def test_every_docs_page_is_in_the_site_and_the_site_builds(tmp_path):
    import subprocess

    import yaml

    config = yaml.safe_load((REPO_ROOT / "mkdocs.yml").read_text())
    in_nav = {page for entry in config["nav"] for page in entry.values()}
    assert in_nav == {name.removeprefix("docs/") for name in DOCUMENTS if name.startswith("docs/")}
    built = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
    )
    assert built.returncode == 0, built.stderr
    assert (tmp_path / "results" / "index.html").is_file()
