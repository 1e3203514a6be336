"""The history of a run's greedy evaluations: the best so far and the success rate."""

from __future__ import annotations

from dataclasses import dataclass

from circle_agent.tasks.evaluation import Evaluation


@dataclass
class EvaluationHistory:
    """Evaluations of one run: the best so far and how reliably it keeps succeeding.

    Greedy DQN policies flicker; ``success_rate`` is the share of evaluations,
    from the first successful one on, that succeed (for the TurtleBot: the
    ``circling_rate``).
    """

    count: int = 0
    first_success: int | None = None
    """Index of the first successful evaluation."""
    successes_since_first: int = 0
    best_key: tuple[bool, float] | None = None

    def add(self, evaluation: Evaluation) -> bool:
        """Record an evaluation; ``True`` if it is the best so far."""
        if evaluation.success and self.first_success is None:
            self.first_success = self.count
        if self.first_success is not None and evaluation.success:
            self.successes_since_first += 1
        self.count += 1
        # Success beats failure; then the task's score (e.g. lower radius error) wins.
        key = (evaluation.success, evaluation.metrics.score)
        is_best = self.best_key is None or key > self.best_key
        if is_best:
            self.best_key = key
        return is_best

    @property
    def success_rate(self) -> float:
        if self.first_success is None:
            return 0.0
        return self.successes_since_first / (self.count - self.first_success)

    def state_dict(self) -> dict:
        return {
            "count": self.count,
            "first_success": self.first_success,
            "successes_since_first": self.successes_since_first,
            "best_key": None if self.best_key is None else list(self.best_key),
        }

    def load_state_dict(self, state: dict) -> None:
        self.count = state.get("count", 0)
        self.first_success = state.get("first_success")
        self.successes_since_first = state.get("successes_since_first", 0)
        best = state.get("best_key")
        self.best_key = None if best is None else (bool(best[0]), float(best[1]))
