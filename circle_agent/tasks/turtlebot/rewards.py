"""Circle rewards: pure, vectorised functions of the robot's planar position.

Every reward in the project is a :class:`CircleReward`: it maps planar
positions ``[..., 2]`` (metres, world frame) and velocities ``[..., 2+]``
(m/s; only some variants read them) to rewards ``[...]``: a function of the
state reached, as the report's R(s). Given goals ``[..., 3]`` (radius, cx,
cy; ``goals.py``) it is measured about each commanded circle; without, about
the circle of ``radius`` round the origin. The formulas use only arithmetic,
``abs``, ``sum`` and ``clip``, so the same object serves the dm_control task
(NumPy arrays) and the TorchRL reward transform (batched torch tensors): a
variant is defined once.

The variants come from the report's Sec. 2.2 and Fig. 3: with ``e = |R - r|``
the distance from the target circle of radius ``R`` and ``r = |(x, y)|``,
the reward is ``1 / e``, capped so that it stays finite on the circle, and
optionally set to zero where it falls below a floor.

:func:`state_reward` is the one place where a reward is paid: of the float32
state, as the policy and the replay buffer hold it, in every step path.
The ``reward`` config group (schemas, checks, builders) is :data:`REWARDS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, TypeVar

import numpy as np
import torch
from omegaconf import MISSING, DictConfig

from circle_agent.common.options import Option, OptionGroup, require

Array = TypeVar("Array", np.ndarray, torch.Tensor)


def distance_from_origin(position: Array) -> Array:
    """Distance ``r`` of each planar position ``[..., 2]`` from the origin.

    The square root is torch's for NumPy input too: torch 2.13's float32 ``sqrt``
    differs from the correctly rounded one (NumPy's) in the last bit on about 0.7%
    of inputs (BENCHMARKS.md), so this keeps both array kinds on the same numbers.
    """
    squared = (position**2).sum(-1)
    if isinstance(squared, torch.Tensor):
        return squared.sqrt()
    squared = np.asarray(squared)  # a fresh array: its root is taken in place
    if squared.dtype.kind != "f":
        squared = squared.astype(np.float64)
    torch.from_numpy(squared.reshape(-1)).sqrt_()
    return squared


def radius_error(position: Array, radius: float | Array) -> Array:
    """Distance ``e = |R - r|`` of each position from the circle of radius ``R``."""
    return abs(distance_from_origin(position) - radius)


def about_goal(position: Array, goal: Array | None, radius: float) -> tuple[Array, float | Array]:
    """``position`` relative to the commanded centre, and the commanded radius.

    Without a goal: the position itself and ``radius``. With the centre (0, 0)
    the subtraction is exact, so today's circle gets the same numbers.
    """
    if goal is None:
        return position, radius
    return position - goal[..., 1:3], goal[..., 0]


@dataclass(frozen=True)
class CircleReward:
    """Base of all circle rewards; ``radius`` is the target circle's radius (m)."""

    radius: float
    reads_motion: ClassVar[bool] = False
    """Whether the reward needs the velocity (it cannot be recomputed from goals alone)."""

    def __call__(
        self, position: Array, velocity: Array | None = None, goal: Array | None = None
    ) -> Array:
        """Reward of being at ``position`` ``[..., 2]`` moving at ``velocity``, commanded
        ``goal`` ``[..., 3]`` -> ``[...]``."""
        raise NotImplementedError

    def of_distance(self, distance: torch.Tensor) -> torch.Tensor:
        """Reward as a function of the distance from the origin (for plots)."""
        return self(torch.stack([distance, torch.zeros_like(distance)], dim=-1))


@dataclass(frozen=True)
class InverseErrorReward(CircleReward):
    """``min(1 / e, cap)``, and 0 where that is below ``floor`` (report Fig. 3).

    ``cap=10, floor=0`` is Fig. 3a, ``cap=2, floor=0.3`` is Fig. 3c (the
    report's final choice); Fig. 3b is the same family with another cap.
    """

    cap: float = 10.0
    floor: float = 0.0

    def __call__(
        self, position: Array, velocity: Array | None = None, goal: Array | None = None
    ) -> Array:
        position, radius = about_goal(position, goal, self.radius)
        return self._of_error(radius_error(position, radius))

    def _of_error(self, error: Array) -> Array:
        # min(1/e, cap) == 1 / max(e, 1/cap): finite on the ring, no 1/0.
        reward = 1.0 / error.clip(min=1.0 / self.cap)
        if self.floor > 0:
            reward = reward * (reward >= self.floor)
        return reward


@dataclass(frozen=True)
class TangentialReward(InverseErrorReward):
    """The inverse-error reward, paid only for moving along the circle.

    ``min(1/e, cap) * |sin a|``, where ``a`` is the angle between the position
    and the velocity: full reward when driving tangentially (around the
    centre), none when driving straight towards or away from it. Spinning on
    the spot or weaving across the ring earns less than going round.
    """

    reads_motion: ClassVar[bool] = True

    def __call__(
        self, position: Array, velocity: Array | None = None, goal: Array | None = None
    ) -> Array:
        error, alignment = error_and_alignment(self, position, velocity, goal)
        return self._of_error(error) * alignment


def error_and_alignment(
    reward: CircleReward, position: Array, velocity: Array | None, goal: Array | None
) -> tuple[Array, Array]:
    """The distance ``e`` of each ``position`` from ``reward``'s circle (about ``goal``'s),
    and ``|sin a|``, ``a`` the angle between the position about the centre and the
    velocity (1 driving around the centre, 0 towards it)."""
    if velocity is None:
        raise ValueError(f"{type(reward).__name__} needs the velocity")
    position, radius = about_goal(position, goal, reward.radius)
    velocity = velocity[..., :2]
    cross = abs(position[..., 0] * velocity[..., 1] - position[..., 1] * velocity[..., 0])
    distance = distance_from_origin(position)
    alignment = cross / (distance * distance_from_origin(velocity)).clip(min=1e-9)
    return abs(distance - radius), alignment


@dataclass(frozen=True)
class AlongTheRingReward(CircleReward):
    """A reward ``pay(e, |sin a|)`` of the distance ``e`` from the ring and the alignment
    of the velocity with it (:func:`error_and_alignment`)."""

    reads_motion: ClassVar[bool] = True

    def __call__(
        self, position: Array, velocity: Array | None = None, goal: Array | None = None
    ) -> Array:
        error, alignment = error_and_alignment(self, position, velocity, goal)
        return self.pay(error, alignment)

    def pay(self, error: Array, alignment: Array) -> Array:
        raise NotImplementedError


@dataclass(frozen=True)
class SoftTangentialReward(AlongTheRingReward):
    """``|sin a| / (e + 1 / cap)``: the tangential reward with a soft cap.

    Far from the ring (``e >> 1 / cap``) it is the tangential ``1 / e``; on the ring it
    reaches ``cap``, as the capped one does, but it keeps rising all the way in (slope
    ``-cap**2`` at ``e = 0``), so a policy 1 cm off the ring earns less than one on it.
    """

    cap: float = 10.0

    def pay(self, error: Array, alignment: Array) -> Array:
        return alignment / (error + 1.0 / self.cap)


@dataclass(frozen=True)
class SmoothTangentialReward(SoftTangentialReward):
    """The soft tangential reward scaled by ``max(0, 1 - turn_cost * omega**2)``.

    ``omega`` is the yaw rate reached (rad/s, the velocity's third component). A
    policy that holds the ring by weaving between large left and right turns loses
    a share of the reward on every turn, in proportion to what the state pays; the
    turn the circle itself needs (``v / R``, 0.1 rad/s by default) costs
    ``turn_cost / 100`` of it.
    """

    turn_cost: float = 0.5

    def __call__(
        self, position: Array, velocity: Array | None = None, goal: Array | None = None
    ) -> Array:
        soft = super().__call__(position, velocity, goal)
        return soft * (1.0 - self.turn_cost * velocity[..., 2] ** 2).clip(min=0.0)


@dataclass(frozen=True)
class LorentzTangentialReward(AlongTheRingReward):
    """``cap * |sin a| / (1 + (e / width)**2)``: bounded by ``cap`` on the ring, half of
    it ``width`` metres off, falling as ``1 / e**2`` far away; a ring reward with no cap
    to flatten it, whose rise is steepest at ``e = width / sqrt(3)``."""

    cap: float = 10.0
    width: float = 0.1

    def pay(self, error: Array, alignment: Array) -> Array:
        scaled = error / self.width
        return self.cap * alignment / (1.0 + scaled * scaled)


@dataclass(frozen=True)
class SparseBandReward(CircleReward):
    """1 within ``band`` metres of the circle, else 0 (the report's Sec. 4 sparse case)."""

    band: float = 0.25

    def __call__(
        self, position: Array, velocity: Array | None = None, goal: Array | None = None
    ) -> Array:
        position, radius = about_goal(position, goal, self.radius)
        return (radius_error(position, radius) <= self.band) * 1.0


def state_reward(reward: CircleReward, position, velocity, goal=None) -> np.ndarray:
    """``reward`` of a state whose float64 ``position`` and ``velocity`` (NumPy, one row
    per robot) are first rounded to float32, as the policy's data hold them, about
    each robot's float32 ``goal`` (``None``: the reward's own circle).

    Every TurtleBot step path pays this: the batched env, the dm_control task
    behind ``DMControlWrapper``, the greedy rollout and the Gymnasium face, so
    one robot learns from the same numbers in all of them. It runs in NumPy
    float32, bit for bit the numbers of the same reward on torch tensors (as HER's
    relabelling pays it; tested), at a third of the cost on a few robots. Returns
    float32.
    """
    position = np.asarray(position, dtype=np.float32)
    velocity = np.asarray(velocity, dtype=np.float32)
    if goal is not None:
        goal = np.asarray(goal, dtype=np.float32)
    return np.asarray(reward(position, velocity, goal), dtype=np.float32)


# ---------------------------------------------------------------- the reward group


@dataclass
class RewardConfig:
    """Base of the ``reward`` group."""

    kind: str = MISSING


@dataclass
class InverseRewardConfig(RewardConfig):
    """``min(1 / |R - r|, cap)``, zero below ``floor`` (report Fig. 3)."""

    kind: str = "inverse"
    cap: float = 10.0
    floor: float = 0.0


@dataclass
class SoftTangentialRewardConfig(RewardConfig):
    """``|sin a| / (|R - r| + 1 / cap)``: tangential, paying for precision all the way in."""

    kind: str = "tangential_soft"
    cap: float = 10.0


@dataclass
class SmoothTangentialRewardConfig(RewardConfig):
    """``tangential_soft`` times ``max(0, 1 - turn_cost * omega**2)``: pays for holding
    the ring with small turns."""

    kind: str = "tangential_smooth"
    cap: float = 10.0
    turn_cost: float = 0.5


@dataclass
class LorentzTangentialRewardConfig(RewardConfig):
    """``cap * |sin a| / (1 + (|R - r| / width)**2)``: half the cap ``width`` metres off."""

    kind: str = "tangential_lorentz"
    cap: float = 10.0
    width: float = 0.1


@dataclass
class SparseBandRewardConfig(RewardConfig):
    """1 within ``band`` metres of the circle, else 0."""

    kind: str = "sparse_band"
    band: float = 0.25


def _check_cap(reward: DictConfig) -> None:
    require(reward.cap > 0, "reward.cap", "> 0", reward.cap)


def _check_inverse(reward: DictConfig) -> None:
    _check_cap(reward)
    require(reward.floor >= 0, "reward.floor", ">= 0", reward.floor)


def _check_smooth(reward: DictConfig) -> None:
    _check_cap(reward)
    require(reward.turn_cost >= 0, "reward.turn_cost", ">= 0", reward.turn_cost)


def _check_lorentz(reward: DictConfig) -> None:
    _check_cap(reward)
    require(reward.width > 0, "reward.width", "> 0", reward.width)


def _check_sparse_band(reward: DictConfig) -> None:
    require(reward.band > 0, "reward.band", "> 0", reward.band)


REWARDS = OptionGroup(
    "reward",
    {
        "inverse": Option(
            InverseRewardConfig,
            lambda c, radius: InverseErrorReward(radius=radius, cap=c.cap, floor=c.floor),
            _check_inverse,
        ),
        "tangential": Option(
            InverseRewardConfig,
            lambda c, radius: TangentialReward(radius=radius, cap=c.cap, floor=c.floor),
            _check_inverse,
        ),
        "tangential_soft": Option(
            SoftTangentialRewardConfig,
            lambda c, radius: SoftTangentialReward(radius=radius, cap=c.cap),
            _check_cap,
        ),
        "tangential_smooth": Option(
            SmoothTangentialRewardConfig,
            lambda c, radius: SmoothTangentialReward(
                radius=radius, cap=c.cap, turn_cost=c.turn_cost
            ),
            _check_smooth,
        ),
        "tangential_lorentz": Option(
            LorentzTangentialRewardConfig,
            lambda c, radius: LorentzTangentialReward(radius=radius, cap=c.cap, width=c.width),
            _check_lorentz,
        ),
        "sparse_band": Option(
            SparseBandRewardConfig,
            lambda c, radius: SparseBandReward(radius=radius, band=c.band),
            _check_sparse_band,
        ),
    },
)
"""``reward=<option>``: the reward of the circle of radius ``env.radius``
(``REWARDS.build(cfg.reward, radius)``)."""
