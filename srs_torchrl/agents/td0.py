"""The one-step (TD(0)) target's discount, shared by this package's loss modules."""
from __future__ import annotations

from torchrl.objectives.utils import ValueEstimators

__all__ = ["TD0TargetMixin"]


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
