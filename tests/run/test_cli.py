"""End to end through the real entry points, with a shrunken budget."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from tests.conftest import REPO_ROOT, TINY_RUN, run_module

PROCESS_WALL_S = "process_wall_s.txt"
"""Beside the fixture's run dir: the training process's wall time, start to exit."""


def wandb_runs(run_dir: Path) -> list[Path]:
    return sorted((run_dir / "wandb").glob("offline-run-*"))


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("run") / "job"
    started = time.perf_counter()
    result = run_module("circle_agent.train", [*TINY_RUN, f"hydra.run.dir={run_dir}"], REPO_ROOT)
    (run_dir.parent / PROCESS_WALL_S).write_text(f"{time.perf_counter() - started}\n")
    assert result.returncode == 0, result.stderr[-3000:]
    return run_dir


def test_training_run_leaves_wandb_run_checkpoints_and_trajectory(trained_run):
    runs = wandb_runs(trained_run)
    assert len(runs) == 1
    assert list(runs[0].glob("run-*.wandb")), "offline run has no data file"
    checkpoints = trained_run / "checkpoints"
    for name in ("latest.pt", "best.pt", "latest_trajectory.png", "best_trajectory.png"):
        assert (checkpoints / name).is_file(), name
    assert (checkpoints / "latest_trajectory.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((trained_run / "summary.json").read_text())
    assert summary["frames"] >= 640 and summary["evaluations"] >= 2
    # collector=async: the worker's own peak (torch, dm_control: well over 100 MB) is
    # counted with the trainer's; the forked evaluation at 320 frames is reported beside.
    assert summary["peak_rss_worker_mb"] >= 100
    assert summary["peak_rss_total_mb"] == pytest.approx(
        summary["peak_rss_mb"] + summary["peak_rss_worker_mb"])
    assert summary["peak_rss_evaluation_mb"] >= 100
    # The same processes with their shared pages once: less than the sum of their peaks,
    # more than torch alone.
    assert 150 < summary["resident_total_mb"] < summary["peak_rss_total_mb"]
    # Where the seconds went: every part of the loop was timed, and they add up to the run.
    split = summary["time_split_s"]
    assert min(split[part] for part in ("updates", "evaluation_rollouts", "figures")) > 0
    assert split["other"] >= 0
    # From the trainer's start to its summary: at least the run's clock (which stops at the
    # last batch, before the end's checkpoint and figures), at most the whole process.
    process_wall_s = float((trained_run.parent / PROCESS_WALL_S).read_text())
    assert summary["wall_time_s"] <= sum(split.values()) <= process_wall_s
    # From the process's start: Python's imports (torch at least) before the run's own clock.
    assert summary["process_to_first_batch_s"] > summary["startup_s"] > 0
    assert (trained_run / ".hydra" / "config.yaml").is_file()


def test_training_run_draws_the_reports_figures(trained_run):
    figures = trained_run / "figures"
    names = ["reward_profile", "epsilon", "returns", "trajectory", "policy_map_final"]
    for name in names:
        assert (figures / f"{name}.png").read_bytes()[:4] == b"\x89PNG", name
    rows = (figures / "episodes.csv").read_text().splitlines()
    assert rows[0] == "frames,episode,return,length,epsilon" and len(rows) > 1
    logged = {
        p.name.split("_")[0]
        for p in (trained_run / "wandb").glob("offline-run-*/files/media/images/figures/*.png")
    }
    assert {"returns", "epsilon", "trajectory", "reward", "policy"} <= logged


def test_evaluate_cli_prints_metrics_json(trained_run):
    result = run_module("circle_agent.evaluate", [f"checkpoint={trained_run}"], REPO_ROOT)
    assert result.returncode == 0, result.stderr[-2000:]
    metrics = json.loads(result.stdout.strip().splitlines()[-1])
    assert {"return", "radius_error", "center_offset", "laps", "circling"} <= set(metrics)
    assert metrics["steps"] == 60  # the run's eval.steps, read back from the checkpoint
    written = json.loads((trained_run / "checkpoints" / "eval.json").read_text())
    assert written == metrics


def test_evaluate_cli_accepts_overrides(trained_run):
    result = run_module(
        "circle_agent.evaluate",
        [f"checkpoint={trained_run}/checkpoints/latest.pt", "eval.steps=30", "eval.window_start=5"],
        REPO_ROOT,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert json.loads(result.stdout.strip().splitlines()[-1])["steps"] == 30


def test_evaluate_cli_writes_into_out_and_names_its_files(trained_run, tmp_path):
    out = tmp_path / "elsewhere"
    result = run_module(
        "circle_agent.evaluate", [f"checkpoint={trained_run}", f"out={out}"], REPO_ROOT
    )
    assert result.returncode == 0, result.stderr[-2000:]
    files = {"eval.json", "eval_trajectory.csv", "eval_trajectory.png"}
    assert {p.name for p in out.iterdir()} == files
    assert f"wrote {', '.join(sorted(files))} in {out}" in result.stderr


@pytest.mark.parametrize("kind", ["missing", "corrupt"])
def test_evaluate_cli_rejects_bad_checkpoints_with_exit_2(tmp_path, kind):
    path = tmp_path / "model.pt"
    if kind == "corrupt":
        path.write_bytes(b"PK\x03\x04 not really a zip")
    result = run_module("circle_agent.evaluate", [f"checkpoint={path}"], REPO_ROOT)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0]


def test_multirun_gives_each_job_its_own_dir_and_wandb_run(tmp_path):
    sweep_dir = tmp_path / "sweep"
    result = run_module(
        "circle_agent.train",
        ["-m", *TINY_RUN, "seed=0,1", f"hydra.sweep.dir={sweep_dir}"],
        REPO_ROOT,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    jobs = sorted(p for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit())
    assert [p.name for p in jobs] == ["0", "1"]
    runs = [wandb_runs(job) for job in jobs]
    assert all(len(r) == 1 for r in runs)
    run_ids = {r[0].name.rsplit("-", 1)[-1] for r in runs}
    assert len(run_ids) == 2
    for job in jobs:
        assert (job / "checkpoints" / "best.pt").is_file()


def test_csv_and_none_loggers(tmp_path):
    csv_dir, none_dir = tmp_path / "csv", tmp_path / "none"
    for logger, run_dir in (("csv", csv_dir), ("none", none_dir)):
        result = run_module(
            "circle_agent.train",
            [*TINY_RUN, f"logger={logger}", f"hydra.run.dir={run_dir}"],
            REPO_ROOT,
        )
        assert result.returncode == 0, result.stderr[-3000:]
    returns = (csv_dir / "csv" / "scalars" / "eval" / "radius_error.csv").read_text().splitlines()
    assert len(returns) >= 2
    assert not (csv_dir / "wandb").exists() and not (none_dir / "wandb").exists()
    assert (none_dir / "checkpoints" / "best.pt").is_file()


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("reward=nope", "reward=nope: no such option"),  # unknown option
        ("env.lienar_speed=0.3", "env.lienar_speed"),  # misspelled key
        ("optim.lr=fast", "optim.lr"),  # wrong type
        ("env.n_actions=1", "env.n_actions"),
        ("env.omega_min=1.0", "env.omega_min"),  # empty omega range
        ("env.linear_speed=0", "env.linear_speed"),
        ("env.radius=0", "env.radius"),
        ("env.radius=10", "env.radius"),  # not inside the arena
        ("env.max_steps=0", "env.max_steps"),
        ("replay_buffer.batch_size=200000", "replay_buffer.batch_size"),  # larger than the buffer
        ("optim.lr=0", "optim.lr"),
        ("loss.gamma=1.0", "loss.gamma"),
        ("eval.interval=0", "eval.interval"),
        ("~optim.lr", "~optim.lr: optim.lr cannot be deleted"),  # a key of a schema
        ("~optim", "optim: missing"),  # a whole group
        ("~seed", "seed: missing"),
        ("~resume", "~resume: nothing to delete (resume is null"),  # null unless set
        ("~no_such", "~no_such: nothing to delete"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, override, named):
    run_dir = tmp_path / "run"
    result = run_module(
        "circle_agent.train", [override, f"hydra.run.dir={run_dir}"], REPO_ROOT, timeout=120
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and named in lines[0], lines
    assert not run_dir.exists() or list(run_dir.iterdir()) == []  # nothing left behind


def test_a_run_says_only_what_a_user_acts_on_and_keeps_it(tmp_path):
    run_dir = tmp_path / "run"
    result = run_module(
        "circle_agent.train",
        [*TINY_RUN, f"hydra.run.dir={run_dir}", "train.progress_bar=true"],
        REPO_ROOT,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    said = result.stdout + result.stderr
    assert "[absl][INFO]" not in said and "[torchrl][INFO]" not in said
    assert "\x1b[" not in said  # no colour codes
    assert "ret=nan" not in said and "fps=" not in said  # one speed: tqdm's
    closing = result.stdout.strip().splitlines()
    assert closing[0].startswith("run dir: ") and closing[0] in (run_dir / "train.log").read_text()


@pytest.mark.parametrize(
    ("args", "hint"),
    [(["--total-timesteps", "2048"], "collector.total_frames=2048"),
     (["--optim-lr=0.01"], "optim.lr=0.01"), (["--zzz"], "config keys go as key=value")],
)
def test_a_flag_for_a_key_is_one_line_with_the_key_value_to_write(tmp_path, args, hint):
    result = run_module("circle_agent.train", args, tmp_path, timeout=120)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, lines
    flag = args[0].split("=")[0]
    assert lines[0].startswith(f"error: {flag}: not an option") and hint in lines[0]
    assert not (tmp_path / "outputs").exists()


def test_a_rejected_run_leaves_no_run_dir(tmp_path):
    result = run_module("circle_agent.train", ["env.n_actions=1"], tmp_path, timeout=120)
    assert result.returncode == 2 and "env.n_actions" in result.stderr
    assert (
        not (tmp_path / "outputs").exists()
        or [p for p in (tmp_path / "outputs").rglob("*") if p.is_file()] == []
    )
    assert list((tmp_path / "outputs").glob("*/*")) == []


@pytest.mark.parametrize(
    ("override", "line"),
    [
        (
            "optim.lrr=1e-3",
            "error: optim.lrr: no such key in optim (did you mean optim.lr?); the keys in "
            "optim: compile, ema, lr, lr_decay_frames, lr_end, max_grad_norm, updates_per_batch, "
            "weight_decay",
        ),
        ("train.stop_whenn=never", "(did you mean train.stop_when?)"),
        ("optimm.lr=1", "error: optimm: no such key (did you mean optim?); the keys: checkpoint"),
        (
            "reward=tangentail",
            "error: reward=tangentail: no such option (did you mean reward"
            "=tangential?); the options: inverse_cap, inverse_cap10, inverse_cap2_floor",
        ),
        (
            "collector.start_method=forkserver",
            "error: collector.start_method=forkserver: not one of its values: fork, spawn",
        ),
    ],
)
def test_a_misspelled_key_or_option_gets_its_near_miss(override, line):
    result = run_module("circle_agent.train", [override], REPO_ROOT, timeout=120)
    assert result.returncode == 2
    (only,) = result.stderr.strip().splitlines()
    assert line in only


@pytest.mark.parametrize(
    "override", ["optim.lrr=1e-3", "reward=tangentail", "collector.start_method=forkserver",
                 "eval.steps=abc", "eval.video=maybe"]
)
def test_evaluate_words_a_bad_override_as_train_does(override):
    train = run_module("circle_agent.train", [override], REPO_ROOT, timeout=120)
    evaluate = run_module("circle_agent.evaluate", ["policy=oracle", override], REPO_ROOT,
                          timeout=120)
    assert train.returncode == evaluate.returncode == 2
    assert evaluate.stderr.strip().splitlines() == train.stderr.strip().splitlines()
    (line,) = train.stderr.strip().splitlines()
    assert any(words in line for words in ("no such", "not one of its values", "not an integer",
                                           "not true or false")), line
    assert "full_key" not in line and "reference_type" not in line


@pytest.mark.parametrize(
    "override", ["optim.lrr=1e-3", "env.obs=xyz", "eval.steps=abc", "eval.video=maybe"]
)
def test_evaluate_of_a_checkpoint_words_a_bad_override_as_train_does(trained_run, override):
    train = run_module("circle_agent.train", [override], REPO_ROOT, timeout=120)
    evaluate = run_module("circle_agent.evaluate", [f"checkpoint={trained_run}", override],
                          REPO_ROOT, timeout=120)
    assert train.returncode == evaluate.returncode == 2
    # The run's own eval.steps=60 is warned about first: too short to show a lap.
    lines = [line for line in evaluate.stderr.strip().splitlines()
             if not line.startswith("warning: eval.steps=")]
    assert lines == train.stderr.strip().splitlines()


@pytest.mark.parametrize(
    ("override", "line"),
    [
        ("loss=dqn", "error: loss=dqn: a config group, which the trained run chose; set its "
         "keys instead (loss.KEY=VALUE)"),
        ("experiment=report", "error: experiment=report: a preset of the training command; the "
         "trained run's config was composed with its own"),
        ("+optim.foo=1", "error: +optim.foo=1: a trained run's config takes key=value for its "
         "own keys, not Hydra's + or ~"),
    ],
)
def test_evaluate_of_a_checkpoint_refuses_what_the_run_fixed_by_name(trained_run, override,
                                                                      line):
    result = run_module("circle_agent.evaluate", [f"checkpoint={trained_run}", override],
                        REPO_ROOT, timeout=120)
    assert result.returncode == 2
    lines = [line for line in result.stderr.strip().splitlines()
             if not line.startswith("warning: eval.steps=")]
    assert lines == [line]


def test_evaluate_of_a_checkpoint_takes_a_group_key_set_as_a_dict(trained_run):
    result = run_module("circle_agent.evaluate",
                        [f"checkpoint={trained_run}", "train={stop_when: circling}"],
                        REPO_ROOT, timeout=120)
    assert result.returncode == 0, result.stderr


def test_a_value_a_key_does_not_take_is_named_with_the_values_it_takes():
    from circle_agent.run.cli import explain

    message = (
        "Error merging override env.obs=xyz; Invalid value 'xyz', expected one of [xy, "
        "xy_heading]; full_key: env.obs; reference_type=TaskConfig; object_type=TaskConfig"
    )
    assert explain(message) == "env.obs=xyz: not one of its values: xy, xy_heading"


def test_evaluate_cli_names_both_shapes_when_the_network_does_not_fit(trained_run):
    result = run_module(
        "circle_agent.evaluate",
        [f"checkpoint={trained_run}", "network.num_cells=[50,50]"],
        REPO_ROOT,
    )
    assert result.returncode == 2
    # The run's own eval.steps=60 is warned about first: too short to show a lap.
    lines = [line for line in result.stderr.strip().splitlines()
             if not line.startswith("warning: eval.steps=")]
    assert len(lines) == 1
    assert "size mismatch" in lines[0] and "[100, 4]" in lines[0] and "[50, 4]" in lines[0]


@pytest.mark.parametrize("content", [b"", b"just some text\n"])
def test_evaluate_cli_rejects_empty_and_foreign_files(tmp_path, content):
    path = tmp_path / "model.pt"
    path.write_bytes(content)
    result = run_module("circle_agent.evaluate", [f"checkpoint={path}"], REPO_ROOT)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0]


def test_a_launcher_traceback_condenses_to_its_exception_line():
    from circle_agent.run.cli import condense

    hydra_output = (
        "Traceback (most recent call last):\n"
        '  File "/venv/hydra/_internal/utils.py", line 220, in run_and_report\n'
        "    return func()\n"
        "           ^^^^^^\n"
        '  File "/venv/ray/_private/worker.py", line 1952, in init\n'
        "    raise ValueError(\n"
        "ValueError: When connecting to an existing cluster, object_store_memory must not be"
        " provided.\n"
        "\n"
        "Set the environment variable HYDRA_FULL_ERROR=1 for a complete stack trace.\n"
    )
    assert condense(hydra_output) == (
        "ValueError: When connecting to an existing cluster, object_store_memory must not be"
        " provided."
    )
