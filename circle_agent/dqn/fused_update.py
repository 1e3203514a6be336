"""The DQN gradient step written out for a small MLP, on flat parameter buffers
(``loss.fast=true``).

torchrl's ``DQNLoss`` with autograd, ``clip_grad_norm_``, ``torch.optim.Adam``
and ``SoftUpdate`` take about 60 tensor operations per step, each with
dispatch and autograd bookkeeping that costs more than its arithmetic on the
project's 4-100-100-21 network. :class:`FusedUpdate` computes the same step
(loss, TD errors, gradients, clipping, Adam, target update) with the forward
and backward passes spelled out as matrix products into preallocated
buffers (a ``LayerNorm`` after a hidden layer, ``network.layer_norm``, through
aten's own forward and backward ops, as autograd runs it): no autograd graph, one
buffer for all online parameters, one for their gradients, Adam's moments and the
target parameters, so that clipping, Adam and the soft update are one or two
operations each. torch has no such
fused step for a plain ``nn.Sequential``; ``torch.compile`` of the step
still runs the optimizer and autograd bookkeeping around the compiled
graph, at several times the cost (BENCHMARKS.md, row 7).

Every tensor stays where torchrl and torch keep it: the network's
parameters, the loss's target parameters and the optimizer's state become
views into the flat buffers, so the collector's policy, checkpoints,
``DQNLoss`` and ``Adam.step`` see the same values. A loaded checkpoint
replaces the optimizer's state tensors; the next step notices and binds
them again. ``tests/dqn/test_fused_update.py`` holds the step to torchrl's
(``loss.fast=false``) within float rounding.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate
from torchrl.objectives.utils import TargetNetUpdater
from torchrl.objectives.value import TD0Estimator

from circle_agent.dqn.loss import TensorDQNLoss
from circle_agent.dqn.network import QNET_PREFIX

CLIP_EPS = 1e-6
"""What ``torch.nn.utils.clip_grad_norm_`` adds to the norm before dividing."""

ONEDNN_MIN_DEPTH = 32
"""The shortest sum (inputs of a layer in the forward pass, outputs of a layer in the
backward pass to its input) that :func:`_product` sends to oneDNN."""


def _onednn_linear() -> Callable[..., torch.Tensor] | None:
    """oneDNN's linear layer as torch's inductor calls it on the CPU
    (``torch.ops.mkldnn._linear_pointwise``), where this build of torch has it."""
    if not torch.backends.mkldnn.is_available():
        return None
    try:
        return torch.ops.mkldnn._linear_pointwise.default
    except (AttributeError, RuntimeError):
        return None


_LINEAR = _onednn_linear()


def _product(
    x: torch.Tensor, weight: torch.Tensor, weight_t: torch.Tensor, bias: torch.Tensor | None,
    onednn: bool,
) -> torch.Tensor:
    """``x @ weight.t() (+ bias)``: oneDNN's linear kernel where ``onednn`` (and torch has
    it), else ``addmm``/``mm`` on ``weight_t`` (the transposed view of ``weight``).

    Both are the same float32 product, one through oneDNN and one through MKL's sgemm. At
    the Q network's shapes (a batch of 256 or 512 rows, sums over 100 values) oneDNN's
    kernel takes 0.55-0.75x the time of MKL's on the development machine's AMD EPYC
    (BENCHMARKS.md); over a first layer's 4 inputs MKL's is the faster one.
    """
    if onednn:
        return _LINEAR(x, weight, bias, "none", [], "")
    return torch.mm(x, weight_t) if bias is None else torch.addmm(bias, x, weight_t)


@dataclass
class _Norm:
    """A ``LayerNorm`` after a ``Linear`` layer: its shape, eps and parameters (views into
    the flat buffers)."""

    shape: list[int]
    eps: float
    weight: torch.Tensor
    bias: torch.Tensor
    target_weight: torch.Tensor
    target_bias: torch.Tensor
    grad_weight: torch.Tensor
    grad_bias: torch.Tensor


@dataclass
class _Layer:
    """One ``Linear`` layer (views into the flat buffers), the ``LayerNorm`` after it if
    any, and the activation after that."""

    weight: torch.Tensor
    bias: torch.Tensor | None
    target_weight: torch.Tensor
    target_bias: torch.Tensor | None
    grad_weight: torch.Tensor
    grad_bias: torch.Tensor | None
    activation: str | None  # "relu", "tanh", "elu" or None (the output layer)
    norm: _Norm | None = None

    def __post_init__(self) -> None:
        # Transposed views, made once: they follow the in-place updates.
        self.weight_t = self.weight.t()
        self.target_weight_t = self.target_weight.t()
        # A layer with fewer inputs than outputs gets its weight gradient as
        # x.t() @ grad, transposed into place: MKL's product the other way round
        # is several times slower for such shapes (the first layer's 4 inputs).
        self.narrow = self.weight.shape[1] < self.weight.shape[0]
        # The products through oneDNN: the forward pass's over the layer's inputs, the
        # backward pass's to the layer's input over its outputs (_product).
        outputs, inputs = self.weight.shape
        self.onednn_forward = _LINEAR is not None and inputs >= ONEDNN_MIN_DEPTH
        self.onednn_backward = _LINEAR is not None and outputs >= ONEDNN_MIN_DEPTH


_ACTIVATIONS = {nn.ReLU: "relu", nn.Tanh: "tanh", nn.ELU: "elu"}
# aten's backward ops as autograd calls them, each overload looked up once.
_THRESHOLD_BACKWARD = torch.ops.aten.threshold_backward.default
_LAYER_NORM_BACKWARD = torch.ops.aten.native_layer_norm_backward.default


def _activate_(x: torch.Tensor, kind: str | None) -> torch.Tensor:
    if kind == "relu":
        return x.relu_()
    if kind == "tanh":
        return x.tanh_()
    if kind == "elu":
        return nn.functional.elu_(x)
    return x


def _activation_backward(grad: torch.Tensor, out: torch.Tensor, kind: str) -> torch.Tensor:
    """The gradient through an activation, from its output ``out`` (as autograd does)."""
    if kind == "relu":
        return _THRESHOLD_BACKWARD(grad, out, 0)
    if kind == "tanh":
        return torch.ops.aten.tanh_backward(grad, out)
    return torch.ops.aten.elu_backward(grad, 1.0, 1, 1, True, out)


def _groups(qnet: nn.Sequential) -> list[tuple[int, int | None, str | None]] | str:
    """The network as ``(linear, layer_norm or None, activation or None)`` module indices
    and names, each hidden ``Linear`` followed by an optional ``LayerNorm`` (elementwise
    affine, over the last dim) and an activation, the last ``Linear`` alone; else why not."""
    modules, groups, index = list(qnet), [], 0
    while index < len(modules):
        if type(modules[index]) is not nn.Linear:
            return f"layer {index} ({modules[index]}) is not Linear"
        linear, norm, activation = index, None, None
        index += 1
        if index < len(modules) and type(modules[index]) is nn.LayerNorm:
            layer = modules[index]
            if not layer.elementwise_affine or layer.bias is None:
                return f"layer {index} is a LayerNorm without weight and bias"
            if tuple(layer.normalized_shape) != (modules[linear].out_features,):
                return f"layer {index} is a LayerNorm over more than the last dim"
            norm, index = index, index + 1
        if index < len(modules):
            layer = modules[index]
            if type(layer) not in _ACTIVATIONS:
                return f"layer {index} ({layer}) is not ReLU, Tanh or ELU"
            if isinstance(layer, nn.ELU) and layer.alpha != 1.0:
                return f"layer {index} is an ELU with alpha != 1"
            activation, index = _ACTIVATIONS[type(layer)], index + 1
        elif norm is not None:
            return "the last layer is not Linear"
        groups.append((linear, norm, activation))
    if groups[-1][2] is not None:
        return "the last layer is not Linear"
    return groups


def unsupported(loss: nn.Module, optimizer: torch.optim.Optimizer, updater: object) -> str | None:
    """Why :class:`FusedUpdate` cannot take this step (``None``: it can)."""
    if not isinstance(loss, TensorDQNLoss):
        return "the loss is not TensorDQNLoss (loss.fast=true on Linear layers)"
    estimator = loss.value_estimator
    if type(estimator) is not TD0Estimator or estimator.average_rewards:
        return "the value estimator is not TD(0)"
    if loss.reduction != "mean":
        return "the loss's reduction is not the mean"
    if type(optimizer) is not torch.optim.Adam or len(optimizer.param_groups) != 1:
        return "the optimizer is not Adam with one parameter group"
    group = optimizer.param_groups[0]
    if group["amsgrad"] or group["maximize"] or group["decoupled_weight_decay"]:
        return "Adam's amsgrad, maximize or decoupled weight decay is set"
    if not isinstance(updater, (SoftUpdate, HardUpdate)):
        return "the target updater is neither SoftUpdate nor HardUpdate"
    qnet = loss.qnet
    if not isinstance(qnet, nn.Sequential):
        return "the Q network is not an nn.Sequential"
    groups = _groups(qnet)
    if isinstance(groups, str):
        return groups
    keys = list(loss.value_network_params.keys(True, True))
    if any(tuple(key[: len(QNET_PREFIX)]) != QNET_PREFIX for key in keys):
        return "the loss has parameters outside the Q network"
    if keys != list(loss.target_value_network_params.keys(True, True)):
        return "the target parameters do not mirror the online ones"
    return None


def _separate_steps(optimizer: torch.optim.Optimizer, state_dict: dict) -> dict:
    """``Optimizer.state_dict`` post-hook: each parameter's ``step`` its own tensor, as
    ``Adam`` keeps them (the fused step shares one; another ``Adam`` given the shared one
    would add to it once per parameter)."""
    for param_state in state_dict["state"].values():
        if "step" in param_state:
            param_state["step"] = param_state["step"].clone()
    return state_dict


def _flatten(tensors: Sequence[torch.Tensor]) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """One contiguous buffer holding ``tensors``' values, and a view of it shaped as each."""
    flat = torch.cat([t.detach().reshape(-1) for t in tensors])
    views = [v.view_as(t) for v, t in zip(flat.split([t.numel() for t in tensors]), tensors,
                                          strict=True)]
    return flat, views


class FusedUpdate:
    """Gradient steps of ``loss`` with ``optimizer`` and ``target_updater``, written out.

    ``fused(batch)`` takes one step on a sampled batch; ``fused.steps(samples,
    count)`` takes ``count`` steps, one per consecutive ``len(samples) // count``
    rows, with what the steps share (observations side by side, discounts,
    actions) gathered once. Both write each sample's TD error into
    ``samples["td_error"]`` (``DQNLoss``'s priority key) and return the losses,
    detached. The arithmetic, in torchrl's and torch's words:

    - ``DQNLoss.forward`` (double DQN or not, the TD(0) target with
      ``steps_to_next_obs``, ``l2``/``smooth_l1``/``l1``, the weighted mean
      with ``priority_weight``);
    - its gradient by hand, the activations' backward as autograd computes
      them (``threshold_backward`` and the like);
    - ``clip_grad_norm_`` (here the 2-norm of the flat gradient);
    - ``Adam(fused=True)``, the same kernel on the flat buffers;
    - ``SoftUpdate`` (one ``lerp_``) or ``HardUpdate`` (its own counter).

    ``on_non_finite(what)`` is called, before that step is applied, for a NaN
    or infinite loss or gradient norm. Build it where :func:`unsupported`
    returns ``None``.
    """

    def __init__(
        self,
        loss: DQNLoss,
        optimizer: torch.optim.Adam,
        target_updater: TargetNetUpdater,
        max_grad_norm: float | None = None,
    ):
        reason = unsupported(loss, optimizer, target_updater)
        if reason is not None:
            raise ValueError(f"FusedUpdate: {reason}")
        self.loss = loss
        self.optimizer = optimizer
        self.target_updater = target_updater
        self.max_grad_norm = max_grad_norm
        self._qnet: nn.Sequential = loss.qnet
        (self._observation_key,) = loss.value_network.module[0].in_keys
        self._keys = list(loss.value_network_params.keys(True, True))
        self._params = [loss.value_network_params.get(key) for key in self._keys]
        self._mask_keys = loss._loss_mask_keys()
        self._bind()

    # ------------------------------------------------------------------ the flat buffers

    def _bind(self) -> None:
        """Move parameters, targets, gradients and Adam's state into flat buffers; the
        tensors torchrl and torch hold become views of them. Adam's per-parameter
        ``step`` is one shared tensor (the parameters always step together)."""
        params, targets = self._params, self._targets()
        self._flat, views = _flatten(params)
        for param, view in zip(params, views, strict=True):
            param.data = view
        self._target, target_views = _flatten(targets)
        for target, view in zip(targets, target_views, strict=True):
            target.data = view
        self._param_ptrs = [view.data_ptr() for view in views]
        self._target_ptrs = [view.data_ptr() for view in target_views]
        self._grad, grad_views = _flatten([torch.zeros_like(p) for p in params])

        state = self.optimizer.state
        steps = {float(state[p]["step"]) for p in params if "step" in state[p]}
        if len(steps) > 1:
            raise ValueError("FusedUpdate: Adam's parameters are at different steps")
        self._step = torch.tensor(steps.pop() if steps else 0.0, dtype=torch.float32)
        (self._exp_avg, avg_views), (self._exp_avg_sq, sq_views) = (
            _flatten([state[p].get(name, torch.zeros_like(p)) for p in params])
            for name in ("exp_avg", "exp_avg_sq")
        )
        for param, avg, sq in zip(params, avg_views, sq_views, strict=True):
            state[param] = {"step": self._step, "exp_avg": avg, "exp_avg_sq": sq}
        if not getattr(self.optimizer, "_fused_update_hook", False):
            self.optimizer.register_state_dict_post_hook(_separate_steps)
            self.optimizer._fused_update_hook = True

        position = {key: index for index, key in enumerate(self._keys)}
        modules = list(self._qnet)
        self._layers = []
        for linear, norm_index, activation in _groups(self._qnet):
            w = position[(*QNET_PREFIX, str(linear), "weight")]
            b = position.get((*QNET_PREFIX, str(linear), "bias"))

            def pick(tensors: list[torch.Tensor], b: int | None = b) -> torch.Tensor | None:
                return None if b is None else tensors[b]

            norm = None
            if norm_index is not None:
                nw = position[(*QNET_PREFIX, str(norm_index), "weight")]
                nb = position[(*QNET_PREFIX, str(norm_index), "bias")]
                module = modules[norm_index]
                norm = _Norm(list(module.normalized_shape), module.eps, views[nw], views[nb],
                             target_views[nw], target_views[nb], grad_views[nw], grad_views[nb])
            self._layers.append(_Layer(
                views[w], pick(views), target_views[w], pick(target_views),
                grad_views[w], pick(grad_views), activation, norm,
            ))

    def _bound(self) -> bool:
        """Whether the tensors torchrl and torch hold are still views of the buffers (a
        loaded optimizer state or a parameter given new storage is not)."""
        state = self.optimizer.state
        return (
            [p.data_ptr() for p in self._params] == self._param_ptrs
            and [t.data_ptr() for t in self._targets()] == self._target_ptrs
            and all(state[p].get("step") is self._step for p in self._params)
            and state[self._params[0]]["exp_avg"].data_ptr() == self._exp_avg.data_ptr()
            and state[self._params[0]]["exp_avg_sq"].data_ptr() == self._exp_avg_sq.data_ptr()
        )

    def _targets(self) -> list[torch.Tensor]:
        return [self.loss.target_value_network_params.get(key) for key in self._keys]

    # ------------------------------------------------------------------ the steps

    def __call__(
        self, batch: TensorDictBase, on_non_finite: Callable[[str], None] | None = None
    ) -> torch.Tensor:
        return self.steps(batch, 1, on_non_finite)[0]

    def steps(
        self,
        samples: TensorDictBase,
        count: int,
        on_non_finite: Callable[[str], None] | None = None,
    ) -> torch.Tensor:
        """``count`` gradient steps, step ``i`` on rows ``i * size : (i + 1) * size`` of
        ``samples``; their losses."""
        if not self._bound():
            self._bind()
        for key in self._mask_keys:
            if samples.get(key, None) is not None:
                raise ValueError(f"FusedUpdate: the batch has a loss mask ({key})")
        loss_module = self.loss
        keys = loss_module.tensor_keys
        estimator = loss_module.value_estimator

        def rows(key, default=None, trailing=None):
            value = samples.get(key, default)
            if value is None:
                return None
            return value.reshape(count, -1, *(value.shape[1:] if trailing is None else trailing))

        observation = rows(self._observation_key)
        next_observation = rows(("next", self._observation_key))
        size = observation.shape[1]
        action = rows(keys.action, trailing=(1,))
        reward = rows(("next", keys.reward), trailing=(1,))
        terminated = rows(("next", keys.terminated), samples.get(("next", keys.done)), (1,))
        steps = rows(estimator.tensor_keys.steps_to_next_obs, trailing=(1,))
        gamma = estimator.gamma if steps is None else estimator.gamma ** steps
        discount = gamma * (~terminated).int()  # td0_return_estimate's factor of the bootstrap
        weights = None
        if loss_module.use_prioritized_weights in (True, "auto"):
            weights = rows(keys.priority_weight, trailing=(1,))
        online_input = observation
        if loss_module.double_dqn:  # the online network on both observations at once
            online_input = torch.cat([observation, next_observation], dim=1)
        if weights is None:
            slopes = torch.full((count, 1, 1), 1.0 / size)
        else:
            slopes = weights / weights.sum(1, keepdim=True)
        priority = torch.empty(count, size, 1)
        distance = priority if loss_module.loss_function == "l2" else torch.empty_like(priority)
        for index, step_rows in enumerate(zip(
            online_input.unbind(0), next_observation.unbind(0), action.unbind(0),
            reward.unbind(0), discount.unbind(0), slopes.unbind(0), priority.unbind(0),
            distance.unbind(0), strict=True,
        )):
            norm = self._step_on(*step_rows)
            if on_non_finite is not None:
                # The loss first: a clamped slope (smooth_l1, l1) keeps an infinite
                # loss's gradient finite.
                if not math.isfinite(float(distance[index].sum())):
                    on_non_finite("the loss")
                if not math.isfinite(norm):
                    on_non_finite("a gradient")
            self._apply(norm)
        samples.set(keys.priority, priority.reshape(count * size, 1), inplace=True)
        if weights is None:
            return distance.mean(dim=(1, 2))
        return (distance * weights).sum(dim=(1, 2)) / weights.sum(dim=(1, 2))

    def _forward(
        self,
        x: torch.Tensor,
        target: bool = False,
        keep: list | None = None,
        norms: list | None = None,
    ):
        """The Q network on ``x`` with the online (or target) parameters; ``keep`` collects
        each layer's input for the backward pass, ``norms`` each layer's ``LayerNorm``
        input, mean and reciprocal standard deviation (``None`` without one)."""
        for layer in self._layers:
            if keep is not None:
                keep.append(x)
            if target:
                weight, weight_t, bias = layer.target_weight, layer.target_weight_t, \
                    layer.target_bias
            else:
                weight, weight_t, bias = layer.weight, layer.weight_t, layer.bias
            x = _product(x, weight, weight_t, bias, layer.onednn_forward)
            norm = layer.norm
            if norm is not None:  # aten's op, as autograd runs nn.LayerNorm
                pre = x
                x, mean, rstd = torch.native_layer_norm(
                    pre, norm.shape, norm.target_weight if target else norm.weight,
                    norm.target_bias if target else norm.bias, norm.eps,
                )
                if norms is not None:
                    norms.append((pre, mean, rstd))
            elif norms is not None:
                norms.append(None)
            x = _activate_(x, layer.activation)
        return x

    def _backward(
        self, grad_q: torch.Tensor, inputs: list[torch.Tensor], norms: list
    ) -> None:
        """Each layer's parameter gradients into the flat gradient buffer."""
        grad = grad_q
        for position in range(len(self._layers) - 1, -1, -1):
            layer, x = self._layers[position], inputs[position]
            if layer.narrow:
                layer.grad_weight.copy_(torch.mm(x.t(), grad).t())
            else:
                torch.mm(grad.t(), x, out=layer.grad_weight)
            if layer.grad_bias is not None:
                torch.sum(grad, 0, out=layer.grad_bias)
            if position:
                grad = _product(grad, layer.weight_t, layer.weight, None, layer.onednn_backward)
                previous = self._layers[position - 1]
                grad = _activation_backward(grad, x, previous.activation)
                if previous.norm is not None:
                    norm, (pre, mean, rstd) = previous.norm, norms[position - 1]
                    grad, grad_weight, grad_bias = _LAYER_NORM_BACKWARD(
                        grad, pre, norm.shape, mean, rstd, norm.weight, norm.bias,
                        [True, True, True],
                    )
                    norm.grad_weight.copy_(grad_weight)
                    norm.grad_bias.copy_(grad_bias)

    def _step_on(
        self,
        online_input: torch.Tensor,
        next_observation: torch.Tensor,
        action: torch.Tensor,
        reward: torch.Tensor,
        discount: torch.Tensor,
        slope: torch.Tensor,
        priority: torch.Tensor,
        distance: torch.Tensor,
    ) -> float:
        """The gradient of one batch into the flat gradient buffer, its squared TD errors
        into ``priority`` and its per-sample losses into ``distance`` (``[size, 1]``
        each; ``slope`` is each sample's weight in the mean); returns the gradient's
        norm."""
        size = action.shape[0]
        inputs: list[torch.Tensor] = []
        norms: list = []
        q = self._forward(online_input, keep=inputs, norms=norms)
        next_target_q = self._forward(next_observation, target=True)
        if self.loss.double_dqn:
            q, next_online_q = q[:size], q[size:]
            inputs = [x[:size] for x in inputs]
            norms = [None if kept is None else tuple(t[:size] for t in kept) for kept in norms]
            next_value = next_target_q.gather(-1, next_online_q.argmax(-1, keepdim=True))
        else:
            next_value = next_target_q.max(-1, keepdim=True).values
        error = q.gather(-1, action) - (reward + discount * next_value)  # torchrl's order
        torch.mul(error, error, out=priority)
        kind = self.loss.loss_function
        if kind == "l2":  # distance is priority
            slope = error * (slope * 2)
        elif kind == "smooth_l1":
            distance.copy_(nn.functional.smooth_l1_loss(error, torch.zeros_like(error),
                                                        reduction="none"))
            slope = error.clamp(-1.0, 1.0).mul_(slope)
        else:
            torch.abs(error, out=distance)
            slope = error.sign().mul_(slope)
        self._backward(torch.zeros_like(q).scatter_(-1, action, slope), inputs, norms)
        return float(torch.linalg.vector_norm(self._grad))

    def _apply(self, norm: float) -> None:
        """Clip the gradient as ``clip_grad_norm_`` does, then Adam and the target update."""
        if self.max_grad_norm is not None:
            coefficient = self.max_grad_norm / (norm + CLIP_EPS)
            if coefficient < 1.0:
                self._grad.mul_(coefficient)
        self._adam()
        self._update_target()

    def _adam(self) -> None:
        group = self.optimizer.param_groups[0]
        beta1, beta2 = group["betas"]
        self._step.add_(1)
        torch._fused_adam_(
            [self._flat], [self._grad], [self._exp_avg], [self._exp_avg_sq], [],
            [self._step], lr=group["lr"], beta1=beta1, beta2=beta2,
            weight_decay=group["weight_decay"], eps=group["eps"], amsgrad=False, maximize=False,
        )

    def _update_target(self) -> None:
        updater = self.target_updater
        if isinstance(updater, SoftUpdate):
            self._target.lerp_(self._flat, 1 - updater.eps)
        else:
            updater.step()  # HardUpdate: copies in place into the target views
