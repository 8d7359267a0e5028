"""Training engines: each steps envs and learns; :mod:`srs_torchrl.training.runner` owns the job.

- :class:`CollectorEngine`: TorchRL's ``Collector`` over any TorchRL env, the learner's
  ``LossModule`` and optimizer (``engine=collector``).
- :class:`FusedSARSAEngine` (four-rooms) and :class:`FusedActorCriticEngine` (pinball): the same
  pure functions for all runs in one step, without the per-call overhead (``engine=fused``).
"""
from srs_torchrl.training.engines.base import OnPolicyEngine, TrainStats
from srs_torchrl.training.engines.collector import CollectorEngine, collector_carrier
from srs_torchrl.training.engines.fused_sarsa import FusedSARSAEngine, fused_unsupported

__all__ = ["CollectorEngine", "FusedSARSAEngine", "OnPolicyEngine", "TrainStats", "collector_carrier",
           "fused_engine_for"]


def fused_engine_for(experiment):
    """``(engine class, None)`` of the fused engine that runs ``experiment``, or ``(None, why not)``."""
    why = fused_unsupported(experiment)
    if why is None:
        return FusedSARSAEngine, None
    try:
        from srs_torchrl.training.engines.fused_actor_critic import FusedActorCriticEngine, ac_fused_unsupported
    except ImportError:  # pragma: no cover - until the pinball engine exists
        return None, why
    why_ac = ac_fused_unsupported(experiment)
    if why_ac is None:
        return FusedActorCriticEngine, None
    return None, f"{why}; {why_ac}"
