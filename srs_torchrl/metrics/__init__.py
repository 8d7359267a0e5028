"""Performance measures computed from episode logs (no trainer imports)."""
from srs_torchrl.metrics.performance import asymptotic_performance, moving_average, time_to_threshold
from srs_torchrl.metrics.summary import summarize_runs

__all__ = ["asymptotic_performance", "moving_average", "summarize_runs", "time_to_threshold"]
