"""Row 7's floor: the project's update step jitted by JAX on one core, ``python -m
circle_agent.bench.jax_update [repeats=N] [calls=N] [steps=N] [serve=1] [key=value ...]``.

The same mathematics as ``loss.fast=true`` on the default config: the
``network.num_cells`` ReLU MLP (with ``network.layer_norm``, a LayerNorm with its scale
and shift between each hidden layer's linear map and its ReLU), double DQN with
``gamma ** steps_to_next_obs`` (``loss.n_steps``), the squared TD error, gradient clipping at
``optim.max_grad_norm``, Adam at ``optim.lr``, the soft target update with
``loss.tau``; with ``optim.ema``, the moving average of the online parameters after each
call, at the weight ``1 - (1 - ema) ** STEPS_PER_CALL`` (the project updates it once per
``optim.updates_per_batch`` steps). Each step samples its ``replay_buffer.batch_size`` transitions
uniformly from a full ``replay_buffer.size`` buffer inside the jitted function;
``STEPS_PER_CALL`` steps run in one call (``jax.lax.scan``). XLA is held to one
thread and the process to one core. Prints one JSON line: ``update_jax_ms``, the
median over ``repeats`` of the ms per step, and the versions. Needs ``jax`` and
``optax`` (``pip install -e .[peer]``); exit code 3 without them.

``steps=N`` sets ``calls`` to the calls of N steps or more. With ``serve=1`` it times on
request instead, so that the bench can take turns with it: once compiled it prints one JSON
line of facts, then answers each line read from its input with one JSON line,
``{"ms": ...}``, the ms per step of one repeat of ``calls`` calls; it ends at the end of
its input.
"""

from __future__ import annotations

import os

os.environ["XLA_FLAGS"] = (
    os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false "
    "intra_op_parallelism_threads=1"
).strip()

import itertools
import json
import statistics
import sys
import time

STEPS_PER_CALL = 4


def pin_to_one_core() -> int | None:
    """Keep this process on the first core it may run on; that core (``None``: no affinity)."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    return core


def q_values(weights: list[dict], x):
    """The MLP's Q-values: each layer a dict of ``w`` (in, out) and ``b``, and with
    ``scale`` and ``shift`` a LayerNorm (nn.LayerNorm's biased variance and eps 1e-5)
    before the ReLU; the last layer has no activation."""
    import jax

    for index, layer in enumerate(weights):
        x = x @ layer["w"] + layer["b"]
        if "scale" in layer:
            mean = x.mean(axis=-1, keepdims=True)
            variance = ((x - mean) ** 2).mean(axis=-1, keepdims=True)
            x = (x - mean) * jax.lax.rsqrt(variance + 1e-5) * layer["scale"] + layer["shift"]
        if index < len(weights) - 1:
            x = jax.nn.relu(x)
    return x


def jitted_update(cfg, observation_size: int, n_actions: int):
    """``(run, carry)``: ``run(carry, key)`` takes ``STEPS_PER_CALL`` steps and returns the
    new carry and the losses."""
    import jax
    import jax.numpy as jnp
    import optax

    sizes = [observation_size, *cfg.network.num_cells, n_actions]
    layer_norm = bool(cfg.network.get("layer_norm"))
    key = jax.random.PRNGKey(0)
    params = []
    for index, (fan_in, fan_out) in enumerate(itertools.pairwise(sizes)):
        key, wkey, bkey = jax.random.split(key, 3)
        bound = 1 / fan_in**0.5  # nn.Linear's initialisation
        layer = {
            "w": jax.random.uniform(wkey, (fan_in, fan_out), minval=-bound, maxval=bound),
            "b": jax.random.uniform(bkey, (fan_out,), minval=-bound, maxval=bound),
        }
        if layer_norm and index < len(sizes) - 2:
            layer |= {"scale": jnp.ones(fan_out), "shift": jnp.zeros(fan_out)}
        params.append(layer)
    size, batch = cfg.replay_buffer.size, cfg.replay_buffer.batch_size
    key, *keys = jax.random.split(key, 7)
    buffer = {
        "observation": jax.random.normal(keys[0], (size, observation_size)),
        "next_observation": jax.random.normal(keys[1], (size, observation_size)),
        "action": jax.random.randint(keys[2], (size,), 0, n_actions),
        "reward": jax.random.uniform(keys[3], (size,)),
        "terminated": jax.random.uniform(keys[4], (size,)) < 0.002,
        "steps": jax.random.randint(keys[5], (size,), 1, cfg.loss.n_steps + 1),
    }
    optimizer = optax.chain(
        optax.clip_by_global_norm(cfg.optim.max_grad_norm or float("inf")),
        optax.adam(cfg.optim.lr),
    )
    gamma, tau = cfg.loss.gamma, cfg.loss.tau
    ema = cfg.optim.get("ema")
    ema_weight = None if ema is None else 1 - (1 - ema) ** STEPS_PER_CALL

    def loss_fn(weights, target, sample):
        q = q_values(weights, sample["observation"])
        q = jnp.take_along_axis(q, sample["action"][:, None], axis=1)[:, 0]
        next_action = jnp.argmax(q_values(weights, sample["next_observation"]), axis=1)
        next_q = q_values(target, sample["next_observation"])
        next_value = jnp.take_along_axis(next_q, next_action[:, None], axis=1)[:, 0]
        discount = gamma ** sample["steps"] * (1 - sample["terminated"])
        y = jax.lax.stop_gradient(sample["reward"] + discount * next_value)
        return jnp.mean((q - y) ** 2)

    def step(carry, step_key):
        weights, target, opt_state, average = carry
        index = jax.random.randint(step_key, (batch,), 0, size)
        sample = {name: values[index] for name, values in buffer.items()}
        loss, grads = jax.value_and_grad(loss_fn)(weights, target, sample)
        updates, opt_state = optimizer.update(grads, opt_state, weights)
        weights = optax.apply_updates(weights, updates)
        target = optax.incremental_update(weights, target, tau)
        return (weights, target, opt_state, average), loss

    @jax.jit
    def run(carry, run_key):
        carry, losses = jax.lax.scan(step, carry, jax.random.split(run_key, STEPS_PER_CALL))
        if ema_weight is not None:
            weights, target, opt_state, average = carry
            average = optax.incremental_update(weights, average, ema_weight)
            carry = weights, target, opt_state, average
        return carry, losses

    return run, (params, params, optimizer.init(params), params)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    options = {"repeats": 5, "calls": 200, "serve": 0, "steps": 0}
    rest = []
    for arg in args:
        name, _, value = arg.partition("=")
        if name in options:
            options[name] = int(value)
        else:
            rest.append(arg)
    try:
        import jax
        import optax
    except ImportError:
        print("error: jax and optax are not installed (pip install -e .[peer])", file=sys.stderr)
        return 3
    from circle_agent.bench.loop_rows import compose_default
    from circle_agent.tasks.registry import make_task

    if options["steps"]:
        options["calls"] = max(-(-options["steps"] // STEPS_PER_CALL), 1)
    cfg = compose_default(rest)
    task = make_task(cfg)
    core = pin_to_one_core()
    run, carry = jitted_update(cfg, task.observation_size, task.n_actions)
    state = {"carry": carry, "key": jax.random.PRNGKey(1)}

    def repeat(calls: int) -> float:
        """ms per step over ``calls`` calls, the last one's result waited for."""
        started = time.perf_counter()
        for _ in range(calls):
            state["key"], call_key = jax.random.split(state["key"])
            state["carry"], losses = run(state["carry"], call_key)
        losses.block_until_ready()
        return (time.perf_counter() - started) * 1e3 / (calls * STEPS_PER_CALL)

    repeat(1)  # compiles
    facts = {
        "update_jax_steps_per_call": STEPS_PER_CALL,
        "update_jax_layer_norm": bool(cfg.network.get("layer_norm")),
        "jax_core": core,
        "jax": jax.__version__,
        "optax": optax.__version__,
    }
    if options["serve"]:
        repeat(options["calls"])  # warmed up, as the bench warms its own steps
        print(json.dumps(facts), flush=True)
        for _ in sys.stdin:
            print(json.dumps({"ms": repeat(options["calls"])}), flush=True)
        return 0
    per_step = [repeat(options["calls"]) for _ in range(options["repeats"])]
    print(json.dumps({"update_jax_ms": round(statistics.median(per_step), 4), **facts}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
