"""The study runner: study files, job dirs read back, and real tiny studies end to end."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from circle_agent.study import runner, spec
from circle_agent.study.jobs import (
    DAMAGED,
    FINISHED,
    MISMATCH,
    UNFINISHED,
    inspect_job,
    override_difference,
)
from circle_agent.study.runner import Forwarded, sweep_command
from circle_agent.study.spec import (
    SEED_SETS,
    StudyError,
    available_studies,
    load_study,
    parse_command_line,
)

REPO_ROOT = Path(__file__).resolve().parent.parent
TINY = [
    "collector.total_frames=512",
    "collector.frames_per_batch=256",
    "eval.interval=256",
    "eval.steps=200",
    "eval.window_start=100",
    "logger=none",
    "collector=sync",
]
"""Training overrides that shrink every job of a study to a few seconds."""
TWO_ARMS = ["study.arms=[default,obs_xy]", "study.seeds=1", "study.reps=200"]


def run_study(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "circle_agent.study", *args],
        capture_output=True, text=True, env=env, cwd=REPO_ROOT, timeout=900,
    )


# ------------------------------------------------------------------ study files


def test_ablation_arms_are_the_leave_one_out_changes():
    study = load_study("ablation")
    # The study's own override comes first (its stop); it runs at today's default.
    shared = ("train.stop_when=circling",)
    arms = {arm.name: arm for arm in study.arms}
    assert study.reference == "default" and arms["default"].overrides == shared
    assert arms["obs_xy"].overrides == (*shared, "env.obs=xy")
    assert arms["origin_start"].overrides[1:] == (
        "env.random_heading=false", "env.start_radius=0.0"
    )
    assert arms["one_robot"].overrides[1:] == ("env.num_robots=1",)
    assert arms["n_step_1"].overrides[1:] == ("loss.n_steps=1",)  # the report's one-step target
    # Today's departures from the report, each put back alone.
    assert arms["no_layer_norm"].overrides[1:] == ("network.layer_norm=false",)
    assert arms["online_policy"].overrides[1:] == ("optim.ema=null",)
    assert arms["constant_lr"].overrides[1:] == ("optim.lr_end=null",)
    assert {arm.seeds for arm in arms.values()} == {10}
    assert len(arms) == 15


def test_an_arm_can_run_fewer_seeds_than_its_study(tmp_path, monkeypatch):
    monkeypatch.setattr(spec, "STUDY_CONF_DIR", tmp_path)
    (tmp_path / "few.yaml").write_text(
        "seeds: 4\narms: {a: [], b: {overrides: [optim.lr=0.01], seeds: 2}}\n"
    )
    arms = {arm.name: arm for arm in load_study("few").arms}
    assert arms["a"].seeds == 4 and list(arms["a"].seed_range) == [0, 1, 2, 3]
    assert arms["b"].seeds == 2 and list(arms["b"].seed_range) == [0, 1]
    assert arms["b"].overrides == ("optim.lr=0.01",)


def test_study_overrides_come_first_in_every_arm():
    study = load_study("ablation_add")
    assert all(arm.overrides[0] == "experiment=report" for arm in study.arms)
    assert study.arm("double_dqn").overrides[-1] == "loss=double_dqn"
    assert load_study("exploration").reference == "egreedy_frames"


@pytest.mark.parametrize("name", sorted(path.stem for path in spec.STUDY_CONF_DIR.glob("*.yaml")))
def test_every_arm_of_every_study_composes_and_builds_its_task(name):
    from tests.conftest import compose_config, task_for

    for arm in load_study(name).arms:
        task = task_for(compose_config(list(arm.overrides)))
        assert task.observation_size >= 2, arm.name


@pytest.mark.parametrize(("preset", "arm"), [("goal_her", "dense_her"), ("goal_dense", "dense")])
def test_goal_presets_are_the_her_study_arms_they_name(preset, arm):
    from omegaconf import OmegaConf

    from tests.conftest import compose_config

    study = load_study("her")
    arm_cfg = compose_config(list(study.arm(arm).overrides))
    assert OmegaConf.to_container(compose_config([f"experiment={preset}"])) == (
        OmegaConf.to_container(arm_cfg)
    )
    sparse = compose_config(list(study.arm("sparse_her").overrides))
    assert sparse.reward.kind == "sparse_band" and sparse.replay_buffer.kind == "her"


def test_positions_arms_see_positions_only():
    from tests.conftest import compose_config, task_for

    arms = {arm.name: arm for arm in load_study("positions").arms}
    sizes = {
        name: task_for(compose_config(list(arm.overrides))).observation_size
        for name, arm in arms.items()
    }
    assert sizes == {
        "xy_heading": 4, "xy": 2, "xy_history_2": 4, "xy_history_4": 8,
        "xy_history_2_differences": 4, "xy_history_4_differences": 8, "xy_displacement": 4,
        "report_xy": 2, "report_xy_history_2": 4, "report_xy_history_4": 8,
    }
    assert arms["report_xy_history_4"].seeds == 5 and arms["xy_history_4"].seeds == 10


def test_command_line_caps_seeds_selects_arms_and_passes_the_rest_on():
    study, options = parse_command_line(
        load_study("ablation"),
        ["study.seeds=2", "study.arms=[dqn,one_robot]", "collector=sync", "hydra/launcher=joblib"],
    )
    # The arms named, in the order named (the file has one_robot first).
    assert [(arm.name, arm.seeds) for arm in study.arms] == [("dqn", 2), ("one_robot", 2)]
    assert study.reference == "dqn"  # default is not selected: the first arm
    assert options.dir == Path("outputs/studies/ablation")
    assert (options.training, options.hydra) == (["collector=sync"], ["hydra/launcher=joblib"])
    job = spec.job_overrides(load_study("ablation_add").arm("robots_32"), options)
    assert job[-2:] == ["env.num_robots=32", "collector=sync"]  # the command line wins
    assert options.reuse == []
    _, one = parse_command_line(load_study("ablation"), ["study.reuse=kept.csv"])
    _, two = parse_command_line(load_study("ablation"), ["study.reuse=[own.csv,other.csv]"])
    assert (one.reuse, two.reuse) == ([Path("kept.csv")], [Path("own.csv"), Path("other.csv")])


def test_a_seed_set_names_the_seeds_every_arm_runs(tmp_path, monkeypatch):
    from circle_agent.study.runner import inspect_arms

    study, options = parse_command_line(
        load_study("ablation"), ["study.seeds=3", "study.seed_set=confirmation",
                                 f"study.dir={tmp_path}"]
    )
    assert {tuple(arm.seed_range) for arm in study.arms} == {(100, 101, 102)}
    plan = inspect_arms(study, options)[0]
    assert sorted(plan.jobs) == [100, 101, 102]
    assert plan.jobs[100].path == tmp_path / plan.arm.name / "seed100"
    assert plan.asked(100)[0] == "seed=100"
    monkeypatch.setattr(spec, "STUDY_CONF_DIR", tmp_path)
    (tmp_path / "confirm.yaml").write_text("seeds: 2\nseed_set: confirmation\narms: {a: []}\n")
    assert list(load_study("confirm").arm("a").seed_range) == [100, 101]
    tuning, _ = parse_command_line(load_study("confirm"), ["study.seed_set=tuning"])
    assert list(tuning.arm("a").seed_range) == [0, 1]


def test_the_reference_arm_can_be_named_on_the_command_line():
    study, _ = parse_command_line(load_study("ablation"), ["study.arms=[default,dqn]",
                                                           "study.reference=dqn"])
    assert study.reference == "dqn"
    assert parse_command_line(load_study("ablation"), [])[0].reference == "default"


@pytest.mark.parametrize(
    "args, message",
    [
        (["study.seed_set=holdout"], "study.seed_set must be one of tuning, confirmation"),
        (["study.arms=[default,nope]"], "no arm 'nope'"),
        (["study.seeds=0"], "study.seeds must be a positive integer"),
        (["study.reuse=[]"], "study.reuse: name at least one results.csv"),
        (["study.colour=red"], "unknown option study.colour"),
        (["study.arms=[default,dqn]", "study.reference=obs_xy"],
         "study.reference: 'obs_xy' is not one of the arms run"),
        (["seed=3"], "seed is set by the study"),
        (["env.obs=xy,xy_heading"], "is a sweep"),
        (["hydra.sweep.dir=/x"], "hydra.sweep.dir is set by the study"),
    ],
)
def test_bad_command_lines_are_one_line_errors(args, message):
    with pytest.raises(StudyError, match=message):
        parse_command_line(load_study("ablation"), args)


@pytest.mark.parametrize(
    "text, message",
    [
        ("arms: {a: []}\n", "seeds must be a positive integer"),
        ("seeds: 2\narms: {'a b': []}\n", "arm name 'a b'"),
        ("seeds: 2\narms: {figures: []}\n", "arm name 'figures'"),
        ("seeds: 2\narms: {a: [seed=1]}\n", "seed is set by the study"),
        ("seeds: 2\narms: {a: {overrides: [], seeds: -1}}\n", r"arms.a.seeds"),
        ("seeds: 2\narms: {a: []}\nreference: b\n", "reference 'b' is not an arm"),
        ("seeds: 2\narm: {a: []}\n", "unknown key 'arm'"),
        ("seeds: [\n", "not valid YAML"),
        ("seeds: 2\nseed_set: 100\narms: {a: []}\n", "seed_set must be one of"),
    ],
)
def test_bad_study_files_name_the_file_and_key(tmp_path, monkeypatch, text, message):
    monkeypatch.setattr(spec, "STUDY_CONF_DIR", tmp_path)
    (tmp_path / "bad.yaml").write_text(text)
    with pytest.raises(StudyError, match=message) as error:
        load_study("bad")
    assert "bad.yaml" in str(error.value) and "\n" not in str(error.value)


def test_unknown_study_is_one_line_naming_its_file():
    result = run_study("nope")
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1
    assert "conf/study/nope.yaml does not exist" in result.stderr
    assert "ablation" in result.stderr  # the studies there are


def test_sweep_command_runs_the_unfinished_seeds_into_the_arm_dir(tmp_path):
    study, options = parse_command_line(load_study("ablation"), [f"study.dir={tmp_path}", *TINY])
    from circle_agent.study.runner import ArmPlan

    plan = ArmPlan(study.arm("obs_xy"), spec.job_overrides(study.arm("obs_xy"), options))
    command = sweep_command(plan, [1, 3], tmp_path / "obs_xy", options)
    assert command[:5] == [sys.executable, "-m", "circle_agent.train", "-m", "seed=1,3"]
    assert command[5:8] == ["train.stop_when=circling", "env.obs=xy", "collector.total_frames=512"]
    assert command[-2:] == [f"hydra.sweep.dir={tmp_path}/obs_xy", "hydra.sweep.subdir=seed${seed}"]


# ------------------------------------------------------------------ job dirs


def _job(path: Path, overrides: list[str], summary: object = None, frames: int = 512,
         stop_when: str = "never") -> Path:
    (path / ".hydra").mkdir(parents=True)
    (path / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    config = {"collector": {"total_frames": frames}, "train": {"stop_when": stop_when},
              "env": {"num_robots": 32}}
    (path / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    if summary is not None:
        text = summary if isinstance(summary, str) else json.dumps(summary)
        (path / "summary.json").write_text(text)
    return path


def _summary(frames: int = 512, circled_at: int | None = None) -> dict:
    return {
        "frames": frames, "episodes": 64, "wall_time_s": 9.5,
        "first_circling_frames": circled_at, "first_circling_wall_time_s": circled_at and 4.0,
        "circling_rate": 1.0 if circled_at else 0.0,
        "final_eval": {"radius_error": 0.1, "center_offset": 0.2, "circling": bool(circled_at)},
    }


def test_job_states_from_what_the_dir_holds(tmp_path):
    asked = ["seed=0", "env.obs=xy"]
    recorded = ["seed=0", "env.obs=xy", "train.progress_bar=False"]  # as Hydra records them
    assert inspect_job(_job(tmp_path / "a", recorded, _summary()), asked).state == FINISHED
    killed = inspect_job(_job(tmp_path / "b", recorded, _summary(frames=256)), asked)
    assert (killed.state, killed.reason) == (UNFINISHED, "stopped at 256 of 512 frames")
    early = _job(tmp_path / "c", recorded, _summary(256, circled_at=256), stop_when="circling")
    assert inspect_job(early, asked).state == FINISHED  # train.stop_when: done at success
    assert inspect_job(_job(tmp_path / "d", recorded), asked).state == UNFINISHED
    damaged = inspect_job(_job(tmp_path / "e", recorded, "{not json"), asked)
    assert damaged.state == DAMAGED and "not valid JSON" in damaged.reason
    partial = inspect_job(_job(tmp_path / "f", recorded, {"frames": 512}), asked)
    assert partial.state == DAMAGED and "'episodes'" in partial.reason
    other = inspect_job(_job(tmp_path / "g", [*recorded, "collector.total_frames=2000"],
                             _summary()), asked)
    assert other.state == MISMATCH and "collector.total_frames=2000" in other.reason


def test_override_difference_compares_values_not_spelling():
    assert override_difference(["a.b=False", "c=2"], ["c=2", "a.b=false"], "x") is None
    assert override_difference(["seed=1"], ["seed=0"], "x") == "seed=1 was set, seed=0 is asked"
    assert "env.obs=xy is asked" in override_difference([], ["env.obs=xy"], "x")


# ------------------------------------------------------------------ real studies


def _rows(study_dir: Path) -> list[dict]:
    with (study_dir / "results.csv").open() as file:
        return list(csv.DictReader(file))


@pytest.fixture(scope="module")
def finished_study(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    study_dir = tmp_path_factory.mktemp("study") / "ablation"
    result = run_study("ablation", f"study.dir={study_dir}", *TWO_ARMS, *TINY)
    assert result.returncode == 0, result.stderr[-3000:]
    return study_dir, result


def test_a_tiny_study_writes_results_summary_and_figures(finished_study):
    study_dir, result = finished_study
    assert result.stdout.strip().splitlines()[-1] == str(study_dir / "summary.json")
    rows = _rows(study_dir)
    assert [(row["arm"], row["seed"]) for row in rows] == [("default", "0"), ("obs_xy", "0")]
    for row in rows:
        assert row["budget_frames"] == "512"
        assert float(row["final_radius_error"]) >= 0
        if row["circled"] == "False":
            assert row["frames_to_circling"] == "" and row["circling_rate"] == ""
    summary = json.loads((study_dir / "summary.json").read_text())
    default = summary["arms"]["default"]
    assert default["n"] == 1 and default["missing_seeds"] == []
    frames = default["metrics"]["frames_to_circling"]
    if rows[0]["circled"] == "False":  # censored at the budget, not dropped
        assert frames["iqm"] == 512 and frames["censored"] == 1
    assert set(summary["probability_of_improvement"]["frames_to_circling"]) == {"obs_xy"}
    assert "censored" in summary["censoring"]
    for name in ("intervals", "profile_radius_error", "radius_error_curves"):
        assert (study_dir / "figures" / f"{name}.png").stat().st_size > 1000
    assert (study_dir / "obs_xy" / "seed0" / ".hydra" / "overrides.yaml").exists()
    assert "Launching 1 jobs" in (study_dir / "obs_xy" / "study.log").read_text()


def test_the_readme_table_of_a_study(finished_study, capsys):
    from circle_agent.study.markdown import main

    study_dir, _ = finished_study
    assert main([str(study_dir), "oracle=0.002"]) == 0
    header, rule, *rows = capsys.readouterr().out.strip().splitlines()
    assert header.count("|") == rule.count("|") == 11
    assert [row.split(" | ")[0] for row in rows] == ["| `default`", "| `obs_xy`"]
    default, obs_xy = (row.split(" | ") for row in rows)
    assert default[1] == "-" and obs_xy[1] == "`env.obs=xy`"  # the arm's own overrides
    summary = json.loads((study_dir / "summary.json").read_text())
    error = summary["arms"]["obs_xy"]["metrics"]["final_radius_error"]["iqm"]
    assert obs_xy[7] == f"{error / 0.002:.0f}"  # x oracle
    frames = {name: arm["metrics"]["frames_to_circling"] for name, arm in summary["arms"].items()}
    if all(entry["censored"] == entry["n"] for entry in frames.values()):  # tiny runs
        assert obs_xy[4] == f"n/a ({frames['obs_xy']['n']} censored)"
        assert obs_xy[-1] == "n/a (all ties) |"
    else:
        improvement = summary["probability_of_improvement"]["frames_to_circling"]["obs_xy"]
        assert obs_xy[-1].startswith(f"{improvement['value']:.2f} [")
    assert main([str(study_dir / "nope")]) == 2
    assert "nope/summary.json" in capsys.readouterr().err


def _copy(finished_study, tmp_path) -> Path:
    copy = tmp_path / "ablation"
    shutil.copytree(finished_study[0], copy)
    return copy


def test_a_second_run_skips_every_finished_job(finished_study, tmp_path):
    study_dir = _copy(finished_study, tmp_path)
    before = (study_dir / "default" / "seed0" / "summary.json").stat().st_mtime_ns
    result = run_study("ablation", f"study.dir={study_dir}", *TWO_ARMS, *TINY)
    assert result.returncode == 0, result.stderr
    assert "2 finished earlier (skipped), 0 to run" in result.stdout
    assert "running seeds" not in result.stdout
    assert (study_dir / "default" / "seed0" / "summary.json").stat().st_mtime_ns == before
    assert _rows(study_dir) == _rows(finished_study[0])


def test_a_job_killed_before_its_summary_is_run_again(finished_study, tmp_path):
    study_dir = _copy(finished_study, tmp_path)
    (study_dir / "obs_xy" / "seed0" / "summary.json").unlink()
    result = run_study("ablation", f"study.dir={study_dir}", *TWO_ARMS, *TINY)
    assert result.returncode == 0, result.stderr
    assert "1 finished earlier (skipped), 1 to run" in result.stdout
    assert "obs_xy: running seeds 0" in result.stdout
    aside = study_dir / "obs_xy" / "seed0.incomplete-1"
    assert aside.is_dir() and not (aside / "summary.json").exists()
    assert (study_dir / "obs_xy" / "seed0" / "summary.json").exists()
    assert len(_rows(study_dir)) == 2


def test_job_dirs_made_with_other_overrides_are_refused(finished_study, tmp_path):
    study_dir = _copy(finished_study, tmp_path)
    before = (study_dir / "summary.json").read_text()
    result = run_study("ablation", f"study.dir={study_dir}", *TWO_ARMS, *TINY, "optim.lr=0.001")
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert str(study_dir / "default" / "seed0") in result.stderr
    assert "optim.lr=0.001 is asked but was not set" in result.stderr
    assert (study_dir / "summary.json").read_text() == before
    assert not list(study_dir.glob("*/seed0.incomplete-*"))


def test_a_job_made_before_a_default_changed_is_refused(finished_study, tmp_path):
    # A finished job whose recorded config is not what its overrides compose to now, as
    # after a change of a default: reusing it would give the old default's numbers.
    study_dir = _copy(finished_study, tmp_path)
    config_file = study_dir / "obs_xy" / "seed0" / ".hydra" / "config.yaml"
    config = yaml.safe_load(config_file.read_text())
    config["loss"]["gamma"] = 0.5
    config_file.write_text(yaml.safe_dump(config))
    before = (study_dir / "summary.json").read_text()
    result = run_study("ablation", f"study.dir={study_dir}", *TWO_ARMS, *TINY)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert str(study_dir / "obs_xy" / "seed0") in result.stderr
    assert "loss.gamma was 0.5 and is 0.97 now" in result.stderr
    assert (study_dir / "summary.json").read_text() == before
    # Reading finished jobs back (study.launch=false) still takes them as they are.
    result = run_study("ablation", f"study.dir={study_dir}", *TWO_ARMS, *TINY, "study.launch=false")
    assert result.returncode == 0, result.stderr


def test_rows_of_an_earlier_results_csv_stand_in_for_their_jobs(finished_study, tmp_path):
    # A later sitting keeps only results.csv (outputs/ are gone): its rows count, and only
    # the seeds without a row run.
    kept = tmp_path / "kept.csv"
    lines = (finished_study[0] / "results.csv").read_text().splitlines(keepends=True)
    assert lines[0].rstrip().endswith(",config_digest") and len(lines) == 3
    kept.write_text(lines[0] + lines[1])  # the default arm's row alone
    study_dir = tmp_path / "again"
    result = run_study(
        "ablation", f"study.dir={study_dir}", *TWO_ARMS, *TINY, f"study.reuse={kept}"
    )
    assert result.returncode == 0, result.stderr
    assert f"0 finished earlier (skipped), 1 kept from {kept}, 1 to run" in result.stdout
    assert "obs_xy: running seeds 0" in result.stdout and "default: running" not in result.stdout
    assert not (study_dir / "default").exists()
    assert _rows(study_dir)[0] == _rows(finished_study[0])[0]  # the row as it was read
    assert _rows(study_dir)[1]["config_digest"] == _rows(finished_study[0])[1]["config_digest"]
    summary = json.loads((study_dir / "summary.json").read_text())
    assert summary["arms"]["default"]["n"] == 1 and "stop_when" in summary
    assert set(summary["probability_of_improvement"]["frames_to_circling"]) == {"obs_xy"}


def test_a_kept_row_of_another_config_is_refused(finished_study, tmp_path):
    study_dir = tmp_path / "again"
    result = run_study(
        "ablation", f"study.dir={study_dir}", *TWO_ARMS, *TINY, "optim.lr=0.001",
        f"study.reuse={finished_study[0] / 'results.csv'}",
    )
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert "the row of default seed 0 was made with another config" in result.stderr
    assert not study_dir.exists()


def test_config_digest_ignores_the_seed_and_sees_any_other_key():
    from circle_agent.study.jobs import config_difference, config_digest

    config = {"seed": 0, "loss": {"gamma": 0.97}, "train": {"progress_bar": True}}
    same = {"seed": 7, "loss": {"gamma": 0.97}, "train": {"progress_bar": False}}
    assert config_digest(config) == config_digest(same)
    assert config_digest(config) != config_digest({**config, "loss": {"gamma": 0.99}})
    # A key added later with a null default (an option that is off) changes nothing ...
    later = {**config, "optim": {"lr_end": None}}
    assert config_digest(later) == config_digest(config)
    assert config_difference(config, later) is None
    # ... until it is set.
    assert config_digest({**config, "optim": {"lr_end": 0.001}}) != config_digest(config)
    assert config_difference(config, {**config, "optim": {"lr_end": 0.001}}) == (
        "optim.lr_end is 0.001 now and absent there"
    )


def test_config_digest_sees_the_value_of_an_interpolation_not_how_it_is_written():
    from circle_agent.study.jobs import config_difference, config_digest

    written = {"env": {"radius": 3.0, "position_scale": "${.radius}"}}
    plain = {"env": {"radius": 3.0, "position_scale": 3}}
    assert config_digest(written) == config_digest(plain)
    assert config_difference(written, plain) is None
    other = {"env": {"radius": 2.0, "position_scale": "${.radius}"}}
    assert config_digest(other) != config_digest(plain)
    assert config_difference(other, plain) == "env.position_scale was 2.0 and is 3 now"


def test_a_kept_row_stands_in_for_an_identical_job_of_another_arm(finished_study, tmp_path):
    # The leave-one-out's rows lent to a study whose arm has another name: it matches by
    # config digest and seed, and the row counts under this study's arm name.
    from circle_agent.study.results import read_kept_rows

    study, options = parse_command_line(load_study("ablation"), [
        f"study.dir={tmp_path}", "study.arms=[default]", "study.seeds=1", *TINY,
    ])
    source = finished_study[0] / "results.csv"
    rows = [{**row, "arm": "renamed"} for row in read_kept_rows(source)]
    plans = runner.inspect_arms(study, options)
    runner.keep_rows(plans, [(tmp_path / "own.csv", []), (source, rows)])
    (plan,) = plans
    assert set(plan.kept) == {0} and plan.kept[0]["arm"] == "default"
    assert plan.kept[0]["config_digest"] == plan.digest


@pytest.mark.parametrize(
    "text, message",
    [
        ("arm,seed\ndefault,0\n", "has no column 'circled'"),
        ("{header}\ndefault,zero{rest}\n", ":2: seed is 'zero', not a number"),
        ("{header}\ndefault,0,maybe{rest}\n", ":2: circled is 'maybe', not True or False"),
    ],
)
def test_a_bad_kept_results_csv_is_a_one_line_error(tmp_path, text, message):
    from circle_agent.study.results import COLUMNS, read_kept_rows

    path = tmp_path / "kept.csv"
    rest = "," * (len(COLUMNS) - 3) + "abc"
    path.write_text(text.format(header=",".join(COLUMNS), rest=rest))
    with pytest.raises(StudyError, match=message) as error:
        read_kept_rows(path)
    assert "\n" not in str(error.value)
    with pytest.raises(StudyError, match="cannot read"):
        read_kept_rows(tmp_path / "nope.csv")


def test_a_damaged_summary_is_named_without_a_traceback(finished_study, tmp_path):
    study_dir = _copy(finished_study, tmp_path)
    (study_dir / "obs_xy" / "seed0" / "summary.json").write_text('{"frames": 5')
    result = run_study(
        "ablation", f"study.dir={study_dir}", *TWO_ARMS, *TINY, "study.launch=false"
    )
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    assert f"damaged job dir {study_dir / 'obs_xy' / 'seed0'}: summary.json is not valid JSON" in (
        result.stderr
    )
    assert [row["arm"] for row in _rows(study_dir)] == ["default"]
    summary = json.loads((study_dir / "summary.json").read_text())
    assert summary["arms"]["obs_xy"]["missing_seeds"] == [0]


def test_a_failing_job_does_not_stop_the_study(tmp_path):
    study_dir = tmp_path / "failing"
    # eval.window_start 500 >= eval.steps 200: the train app refuses the job, not the sweep.
    overrides = [o for o in TINY if not o.startswith("eval.window_start")]
    result = run_study("ablation", f"study.dir={study_dir}", "study.arms=[default]",
                       "study.seeds=1", "study.reps=50", *overrides)
    assert result.returncode == 1
    assert "default: seed 0 did not finish" in result.stderr
    assert "Traceback" not in result.stderr
    assert result.stdout.strip().splitlines()[-1] == str(study_dir / "summary.json")
    assert json.loads((study_dir / "summary.json").read_text())["arms"]["default"]["n"] == 0


# ------------------------------------------------------------------ held-out goals


def _goal_row(arm: str, seed: int, circled: list[bool], error: float,
              outside: tuple[str, ...] = ()) -> dict:
    from circle_agent.study.results import _held_out_columns

    names = ["R1.5_c0_0", "R2.5_c2_-2", "R3.5_c0_0", "R4.5_c-2_2", *outside]
    won = dict(zip(names, circled, strict=True))
    held_out = {name: {"circling": won[name], "radius_error": error} for name in names}
    return {
        "arm": arm, "seed": seed, "circled": True, "frames_to_circling": 1000,
        "wall_s_to_circling": 1.0, "episodes_to_circling": 1.0, "final_radius_error": 0.1,
        "final_center_offset": 0.1, "circling_rate": 1.0, "budget_frames": 2000,
        "wall_s": 2.0, "episodes": 2.0, **_held_out_columns(held_out),
        "config_digest": "0123456789abcdef",
    }


def test_held_out_goals_are_counted_per_goal_and_per_seed(tmp_path):
    from circle_agent.study.results import held_out_circled, results_csv, summarise

    rows = [
        _goal_row("a", 0, [True, True, True, True], 0.1),
        _goal_row("a", 1, [True, False, True, True], 0.2),
        _goal_row("a", 2, [False, False, True, True], 0.3),
        _goal_row("a", 3, [False, False, False, True], 0.4),
    ]
    assert rows[1]["held_out_goals"] == "R1.5_c0_0=1;R2.5_c2_-2=0;R3.5_c0_0=1;R4.5_c-2_2=1"
    assert rows[2]["held_out_circling"] == 2
    assert held_out_circled(rows[3]) == {
        "R1.5_c0_0": False, "R2.5_c2_-2": False, "R3.5_c0_0": False, "R4.5_c-2_2": True
    }
    assert "R1.5_c0_0=1;R2.5_c2_-2=1" in results_csv(rows)
    study = spec.Study("s", tmp_path / "s.yaml", (spec.Arm("a", (), 4),), "a")
    held_out = summarise(study, tmp_path, rows, {}, reps=200)["arms"]["a"]["held_out"]
    rates = {goal: entry["value"] for goal, entry in held_out["goals"].items()}
    assert rates == {"R1.5_c0_0": 0.5, "R2.5_c2_-2": 0.25, "R3.5_c0_0": 0.75, "R4.5_c-2_2": 1.0}
    assert held_out["all_but_one"]["successes"] == 2  # seeds 0 and 1: at least 3 of 4
    assert held_out["radius_error"]["iqm"] == pytest.approx(0.25)  # the middle two seeds


def test_goals_outside_the_training_range_are_reported_apart(tmp_path):
    from circle_agent.study.markdown import held_out_table
    from circle_agent.study.results import summarise

    outside = ("outside_R5.5_c0_0",)
    rows = [
        _goal_row("a", 0, [True, True, True, False, True], 0.1, outside),
        _goal_row("a", 1, [True, True, False, False, True], 0.1, outside),
    ]
    # Circling the extrapolation goal does not count towards the interpolation ones.
    assert [row["held_out_circling"] for row in rows] == [3, 2]
    study = spec.Study("s", tmp_path / "s.yaml", (spec.Arm("a", (), 2),), "a")
    held_out = summarise(study, tmp_path, rows, {}, reps=200)["arms"]["a"]["held_out"]
    assert held_out["inside"] == 4 and held_out["all_but_one"]["successes"] == 1
    assert held_out["goals"]["outside_R5.5_c0_0"]["successes"] == 2
    header = held_out_table(summarise(study, tmp_path, rows, {}, reps=200)).splitlines()[0]
    assert "circles `outside_R5.5_c0_0`" in header and "circles 3+ of 4 inside" in header


def test_a_study_whose_held_out_goals_all_lie_outside_has_no_inside_column(tmp_path):
    from circle_agent.reporting.study_tables import held_out_rows
    from circle_agent.study.results import _held_out_columns, summarise

    names = ["outside_R2_c0_0", "outside_R4_c0_0"]
    row = {**_goal_row("fixed", 0, [True] * 4, 0.1), **_held_out_columns(
        {name: {"circling": True, "radius_error": 0.1} for name in names})}
    study = spec.Study("s", tmp_path / "s.yaml", (spec.Arm("fixed", (), 1),), "fixed")
    (table,) = held_out_rows(summarise(study, tmp_path, [row], {}, reps=200))
    assert row["held_out_circling"] == 0
    assert not any("inside" in column for column in table)
    assert table["circles outside_R2_c0_0"].startswith("1/1")


def test_held_out_goals_outside_the_training_draws_are_named_so():
    from tests.conftest import compose_config, task_for

    names = list(task_for(compose_config(["experiment=goal_her"])).held_out_evaluators())
    assert names == ["R1.5_c0_0", "R2.5_c2_-2", "R3.5_c0_0", "R4.5_c-2_2",
                     "outside_R5.5_c0_0", "outside_R0.75_c3_3"]
    fixed = compose_config(
        ["goal.in_observation=true", "goal.held_out=[[3.0,0.0,0.0],[2.0,0.0,0.0]]"]
    )
    assert list(task_for(fixed).held_out_evaluators()) == ["R3_c0_0", "outside_R2_c0_0"]


def test_arms_without_held_out_goals_have_no_held_out_summary(tmp_path):
    from circle_agent.study.results import _held_out_columns, summarise

    row = {**_goal_row("a", 0, [True] * 4, 0.1), **_held_out_columns(None)}
    study = spec.Study("s", tmp_path / "s.yaml", (spec.Arm("a", (), 1),), "a")
    assert "held_out" not in summarise(study, tmp_path, [row], {}, reps=200)["arms"]["a"]


def test_the_held_out_table_of_a_goal_study(tmp_path):
    from circle_agent.study.markdown import held_out_table
    from circle_agent.study.results import summarise

    rows = [_goal_row("her", seed, [True, seed < 2, True, False], 0.1) for seed in range(3)]
    study = spec.Study("s", tmp_path / "s.yaml", (spec.Arm("her", (), 3),), "her")
    table = held_out_table(summarise(study, tmp_path, rows, {}, reps=200)).splitlines()
    assert table[0].startswith("| arm | seeds | circles `R1.5_c0_0` | circles `R2.5_c2_-2` |")
    cells = [cell.strip() for cell in table[2].split("|")[1:-1]]
    assert cells[:2] == ["`her`", "3"]
    assert [cell.split()[0] for cell in cells[2:6]] == ["3/3", "2/3", "3/3", "0/3"]
    assert cells[6].startswith("2/3 ")  # 3 of 4 goals: seeds 0 and 1
    assert "circles 3+ of 4 inside" in table[0]
    assert cells[7].startswith("0.100 [0.100, 0.100]")


def _gone(pid: int, timeout: float = 30) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_a_signal_to_the_study_reaches_its_sweep_s_jobs_and_the_handlers_come_back():
    """Like a launcher's worker, the sweep's child would outlive the sweep if only the
    sweep's process were signalled."""
    before = signal.getsignal(signal.SIGTERM)
    start_job = "import subprocess, time; print(subprocess.Popen(['sleep', '60']).pid, flush=True)"
    sweep = subprocess.Popen(
        [sys.executable, "-c", f"{start_job}; time.sleep(60)"],
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,  # as launch() starts it
    )
    job = int(sweep.stdout.readline())
    try:
        with Forwarded(sweep) as forwarded:
            os.kill(os.getpid(), signal.SIGTERM)  # caught: this process goes on
            assert sweep.wait(timeout=30) == -signal.SIGTERM
        assert _gone(job), "the sweep's job outlived it"
        assert forwarded.signal == signal.SIGTERM
        assert signal.getsignal(signal.SIGTERM) is before
    finally:
        sweep.kill()
        with contextlib.suppress(ProcessLookupError):
            os.kill(job, signal.SIGKILL)


@pytest.mark.parametrize("path", sorted((REPO_ROOT / "docs" / "results").glob("*.csv")))
def test_the_kept_results_are_of_the_configs_their_arms_compose_to_now(path, tmp_path):
    # README's tables come from these rows; after a change of a default they are stale and
    # must be rerun (study.reuse would refuse them).
    from circle_agent.study.results import read_kept_rows

    rows = read_kept_rows(path)
    # A CSV is its study's (positions.csv) or a set of it (frames_fused.csv: frames).
    studies = available_studies().split(", ")
    name = max((s for s in studies if path.stem == s or path.stem.startswith(f"{s}_")), key=len)
    kept = set()
    seed_sets = {"confirmation" if row["seed"] >= SEED_SETS["confirmation"] else "tuning"
                 for row in rows}
    for seed_set in seed_sets:  # a study's CSV keeps the rows of both seed sets
        args = [f"study.dir={tmp_path}", f"study.seed_set={seed_set}"]
        study, options = parse_command_line(load_study(name), args)
        plans = runner.inspect_arms(study, options)
        runner.keep_rows(plans, [(path, rows)])
        kept |= {(plan.arm.name, seed) for plan in plans for seed in plan.kept}
    assert rows and all((row["arm"], row["seed"]) in kept for row in rows)
