"""How often a hindsight relabel pays: ``python -m circle_agent.bench.her_relabels``.

Fills the hindsight buffer of ``experiment=goal_her`` (or the config the
overrides compose) with ``steps`` steps of every robot driving uniformly random
omegas, then draws ``draws`` rows with every row picked for relabelling
(``her_ratio`` 1), once per strategy. For each strategy it prints:

* ``relabelled``: the share of the drawn rows that were relabelled, i.e. whose
  drawn step drove a circle that training commands (``Task.goal_functions``'s
  ``achieved_goal``, :func:`~circle_agent.tasks.turtlebot.goals.turning_circle`);
* ``paying``: the share of the relabelled rows paid the band, the reward of
  ``reward=sparse_band`` (within 0.25 m of the relabelled circle);
* ``own_paying``: the same share among rows relabelled with their own step's
  circle (1 by construction).

One JSON line per strategy.

usage: ``python -m circle_agent.bench.her_relabels [steps=N] [draws=N] [key=value ...]``

example: ``python -m circle_agent.bench.her_relabels steps=500 env.num_robots=32``
"""

from __future__ import annotations

import json
import sys

import torch

from circle_agent.bench.loop_rows import compose_default
from circle_agent.run.build import build_learner
from circle_agent.run.help import plain
from circle_agent.tasks.registry import REWARDS, make_task

STRATEGIES = ("future", "final", "episode", "random")


def shares(buffer, band, draws: int) -> dict[str, float]:
    """The relabelled share of ``draws`` rows, and the band's pay among them."""
    batch = buffer.sample(draws)
    relabelled = batch["relabelled"]
    paid = band(batch["next", "position"], batch["next", "velocity"], batch["goal"]) > 0
    own = relabelled & (batch["goal_source"] == batch["index"])
    return {
        "relabelled": relabelled.float().mean().item(),
        "paying": paid[relabelled].float().mean().item(),
        "own_paying": paid[own].float().mean().item(),
    }


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if {"-h", "--help"} & set(args):
        print(plain(__doc__))
        return 0
    own = {key: value for key, _, value in (arg.partition("=") for arg in args)
           if key in ("steps", "draws")}
    overrides = [arg for arg in args if arg.partition("=")[0] not in ("steps", "draws")]
    try:
        steps, draws = int(own.get("steps", 500)), int(own.get("draws", 20000))
        if steps < 50 or draws < 1:
            raise ValueError("steps: at least 50, draws: at least 1")
        cfg = compose_default(["experiment=goal_her", "seed=0", *overrides])
    except Exception as error:  # a bad number, or Hydra's override errors
        print(f"error: {str(error).splitlines()[0]}", file=sys.stderr)
        return 2
    task = make_task(cfg)
    torch.manual_seed(cfg.seed)
    rollout = task.make_env(seed=cfg.seed).rollout(steps, break_when_any_done=False)
    band = REWARDS.build(compose_default(["reward=sparse_band"]).reward, cfg.env.radius)
    for strategy in STRATEGIES:
        cfg.replay_buffer.her_ratio, cfg.replay_buffer.strategy = 1.0, strategy
        buffer = build_learner(cfg, task).buffer
        for first in range(0, steps, 50):
            buffer.extend(rollout[:, first:first + 50])
        torch.manual_seed(cfg.seed)
        row = {"strategy": strategy, "robots": task.num_envs, "steps": steps}
        row.update({key: round(value, 4) if value == value else None  # NaN: no such row
                    for key, value in shares(buffer, band, draws).items()})
        print(json.dumps(row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
