"""Performance measures computed from episode logs (no trainer imports)."""
from srs_torchrl.metrics.performance import asymptotic_performance, moving_average, time_to_threshold
from srs_torchrl.metrics.success import epochs_to_success, summarize_success
from srs_torchrl.metrics.summary import summarize_episodes, summarize_runs

__all__ = ["asymptotic_performance", "epochs_to_success", "moving_average", "summarize_episodes", "summarize_runs", "summarize_success",
           "time_to_threshold"]
