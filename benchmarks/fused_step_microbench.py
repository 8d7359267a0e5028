"""Time per fused four-rooms step (``FusedSARSAEngine._iterate``), eager or under torch.compile.

    python benchmarks/fused_step_microbench.py <runs per series> <compile 0|1> [profile]

Builds the default HSRS job with ``runs`` runs per series (envs = 10 x runs), warms up 300 steps,
times 3000 and prints microseconds per step and env steps per second; ``profile`` adds a cProfile
table of 2000 more steps.
"""
import torch, time, sys, warnings; warnings.filterwarnings("ignore")
torch.set_num_threads(1)
from hydra import compose, initialize_config_dir
from srs_torchrl.config import register_configs
from srs_torchrl.config_dir import CONF_DIR
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.domains.fourrooms.engine import FusedSARSAEngine
register_configs()
runs = int(sys.argv[1]); comp = sys.argv[2] == "1"
with initialize_config_dir(CONF_DIR, version_base="1.3"):
    cfg = compose("config", overrides=["output_dir=/tmp/u", f"runs={runs}", "episodes=2000"])
torch.manual_seed(0)
x = build_experiment(cfg)
e = FusedSARSAEngine(x, cfg.episodes, compile=comp)
e._t0 = time.perf_counter(); e._wall_before = 0
e._open(None)
for _ in range(300): e._iterate()
t = time.perf_counter(); n0 = e.stats.env_steps
N = 3000
for _ in range(N): e._iterate()
dt = time.perf_counter() - t
print(f"runs={runs} compile={comp}: {dt/N*1e6:.0f} us/step, {(e.stats.env_steps-n0)/dt:,.0f} steps/s")
if len(sys.argv) > 3:
    import cProfile, pstats
    cProfile.run("for _ in range(2000): e._iterate()", "/tmp/prof")
    pstats.Stats("/tmp/prof").sort_stats("tottime").print_stats(15)
