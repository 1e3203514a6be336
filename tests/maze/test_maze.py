"""The talk's mazes: the tabular learner's tables, greedy paths, the TorchRL env, the CLI."""

from __future__ import annotations

import json
from collections import deque

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from circle_agent.maze import MAZE_1D, MAZE_2D, make_layout
from circle_agent.maze.tabular import greedy_path, learn_q_table
from circle_agent.tasks.maze.env import MazeEnv
from tests.conftest import REPO_ROOT, run_module

DOCUMENT_1D_TABLE = [
    [0.0, 0.59049, 0.6561, 0.729, 0.81, 0.0],  # left
    [0.6561, 0.729, 0.81, 0.9, 1.0, 0.0],  # right
]
"""The talk's converged table (rows -1 and 1, columns positions 0..5)."""


def test_1d_maze_converges_to_the_documents_table():
    q = learn_q_table(MAZE_1D, iterations=300, seed=0)
    torch.testing.assert_close(q, torch.tensor(DOCUMENT_1D_TABLE, dtype=torch.float64))


def shortest_path(layout, start, goals):
    """Breadth-first search over free cells; the states before a goal is reached."""
    queue, parent = deque([start]), {start: None}
    while queue:
        cell = queue.popleft()
        for dx, dy in layout.actions.values():
            nxt = (cell[0] + dx, cell[1] + dy)
            if nxt in goals:
                path = [cell]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return [layout.state(c) for c in reversed(path)]
            if layout.is_free(nxt) and nxt not in parent:
                parent[nxt] = cell
                queue.append(nxt)
    raise AssertionError("no path")


def test_2d_greedy_path_is_the_shortest_way_round_the_barriers():
    q = learn_q_table(MAZE_2D, iterations=3000, seed=0)
    path = greedy_path(MAZE_2D, q)
    assert path == shortest_path(MAZE_2D, MAZE_2D.start, set(MAZE_2D.targets))
    assert len(path) == 8  # eight moves round the barriers; straight down is blocked
    start = MAZE_2D.state(MAZE_2D.start)
    assert q[0, start] == 0.0 and q[1, start] > 0  # right is a barrier, only down is worth it


def test_extra_targets_as_in_the_document():
    cell = MAZE_2D.state((2, 2))
    right, down = 0, 1
    both_corners = learn_q_table(make_layout("2d", [[0, 4], [4, 4]]), 3000)
    assert both_corners[right, cell] == pytest.approx(both_corners[down, cell])  # equal effort
    far_second = learn_q_table(make_layout("2d", [[0, 4], [2, 0]]), 3000)
    assert far_second[down, cell] > far_second[right, cell]  # the first target is nearer


def test_bad_targets_are_rejected():
    with pytest.raises(ValueError, match=r"maze\.targets: \[1, 0\]"):
        make_layout("2d", [[1, 0]])  # a barrier
    with pytest.raises(ValueError, match=r"maze\.layout"):
        make_layout("3d")


def test_maze_env_specs_and_dynamics():
    env = MazeEnv(MAZE_1D, batch_size=4)
    check_env_specs(env)
    td = env.reset()
    assert torch.equal(td["state"], torch.full((4,), 3))
    assert torch.equal(td["observation"].argmax(-1), td["state"])
    td["action"] = torch.tensor([1, 1, 0, 0])  # right, right, left, left
    td = env.step(td)["next"]
    assert td["state"].tolist() == [4, 4, 2, 2]
    td["action"] = torch.tensor([1, 0, 0, 0])
    out = env.step(td)["next"]
    assert out["reward"].squeeze(-1).tolist() == [1.0, 0.0, 0.0, 0.0]
    assert out["terminated"].squeeze(-1).tolist() == [True, False, False, False]
    assert out["state"].tolist() == [4, 3, 1, 1]  # the target is never entered


def test_blocked_moves_stay_in_place():
    env = MazeEnv(MAZE_2D, batch_size=1)
    td = env.reset()
    td["action"] = torch.tensor([0])  # right, into the barrier next to the start
    out = env.step(td)["next"]
    assert out["state"].item() == MAZE_2D.state(MAZE_2D.start) and out["reward"].item() == 0


def test_maze_cli_prints_the_final_table(tmp_path):
    run_dir = tmp_path / "maze"
    result = run_module(
        "circle_agent.maze",
        ["maze=1d", "iterations=300", f"hydra.run.dir={run_dir}"],
        REPO_ROOT,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    table = json.loads(result.stdout.strip().splitlines()[-1])
    assert table["actions"] == ["left", "right"] and table["states"] == list(range(6))
    torch.testing.assert_close(torch.tensor(table["Q"]), torch.tensor(DOCUMENT_1D_TABLE))
    assert (run_dir / "q_table.png").stat().st_size > 1000
    assert list((run_dir / "wandb").glob("offline-run-*/files/media/images/maze/q_table*.png"))


def test_maze_cli_2d_with_targets_and_a_bad_target(tmp_path):
    run_dir = tmp_path / "maze2d"
    result = run_module(
        "circle_agent.maze",
        [
            "maze=2d",
            "iterations=2000",
            "maze.targets=[[0,4],[4,4]]",
            "logger=none",
            f"hydra.run.dir={run_dir}",
        ],
        REPO_ROOT,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert len(json.loads(result.stdout.strip().splitlines()[-1])["Q"]) == 4
    assert (run_dir / "state_values.png").is_file()
    bad = run_module(
        "circle_agent.maze",
        ["maze=2d", "maze.targets=[[1,0]]", f"hydra.run.dir={run_dir}"],
        REPO_ROOT,
    )
    assert bad.returncode == 2 and "maze.targets" in bad.stderr


@pytest.mark.slow  # a DQN training run to convergence
def test_dqn_pipeline_learns_the_tabular_greedy_policy_on_the_1d_maze(tmp_path):
    from circle_agent import load_policy
    from circle_agent.run.trainer import train
    from circle_agent.tasks.maze.metrics import q_table
    from tests.conftest import compose_config, task_for

    cfg = compose_config(
        [
            "env=maze1d",
            "loss.gamma=0.9",
            "collector.total_frames=4096",
            "collector.frames_per_batch=64",
            "collector.init_random_frames=512",
            "optim.updates_per_batch=4",
            "replay_buffer.batch_size=64",
            "exploration.annealing_frames=2000",
            "eval.interval=1024",
            "eval.steps=60",
            "eval.window_start=10",
            "logger=none",
            "train.progress_bar=false",
        ]
    )
    summary = train(cfg, tmp_path)
    assert summary["final_eval"]["optimal"] and summary["final_eval"]["steps"] == 2
    policy, loaded = load_policy(tmp_path / "checkpoints" / "latest.pt")
    layout = task_for(loaded).layout
    walkable = layout.walkable_states()
    dqn_greedy = q_table(policy, layout).argmax(0)[walkable]
    tabular_greedy = learn_q_table(layout, iterations=300).argmax(0)[walkable]
    assert torch.equal(dqn_greedy, tabular_greedy)  # right, from every cell
