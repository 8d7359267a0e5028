"""The one-step (TD(0)) target's discount, shared by this package's loss modules."""
from __future__ import annotations

from dataclasses import dataclass

from tensordict.utils import NestedKey
from torchrl.objectives.utils import ValueEstimators

__all__ = ["TD0Keys", "TD0TargetMixin"]


@dataclass
class TD0Keys:
    """The tensordict keys every TD(0) loss of this package reads or writes (a loss's
    ``_AcceptedKeys`` extends them); change them with ``set_keys``.

    Attributes:
        observation: state entry (and ``("next", observation)``), the modules' input.
        action: action entry; the executed next action is read at ``("next", action)``.
        reward: reward entry under ``"next"``.
        terminated: termination entry under ``"next"``.
        priority: where the absolute TD error is written.
        mask: optional bool entry; transitions where it is False do not contribute (a run that
            has used up its episode budget stops learning).
    """

    observation: NestedKey = "observation"
    action: NestedKey = "action"
    reward: NestedKey = "reward"
    terminated: NestedKey = "terminated"
    priority: NestedKey = "td_error"
    mask: NestedKey = "learn_mask"


class TD0TargetMixin:
    """``make_value_estimator(gamma=...)`` for losses whose only target is the one-step TD one.

    TorchRL's losses take the discount through ``make_value_estimator`` rather than a ``gamma``
    argument; ours compute their TD(0) target in ``forward`` and only need the discount.

    Examples:
        >>> class L(TD0TargetMixin): gamma = 0.99
        >>> l = L(); l.make_value_estimator(gamma=0.9); l.gamma
        0.9
    """

    default_value_estimator = ValueEstimators.TD0
    gamma: float = 0.99

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    def make_value_estimator(self, value_type: ValueEstimators = None, **hyperparams) -> None:
        """Sets the one-step (TD(0)) target's discount: ``make_value_estimator(gamma=0.99)``."""
        value_type = self.default_value_estimator if value_type is None else value_type
        if value_type != ValueEstimators.TD0:
            raise NotImplementedError(f"{type(self).__name__} supports the TD(0) target only, got {value_type}")
        gamma = float(hyperparams.get("gamma", self.gamma))
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma={gamma} must be in [0, 1]")
        self.gamma = gamma
