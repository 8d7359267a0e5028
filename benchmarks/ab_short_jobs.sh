#!/bin/bash
# Alternating A/B short jobs of the real entry point, one tree after the other; prints steps/s
# from each job's summary.json (issue 25's measurement, docs/benchmarks.md).
#   bash benchmarks/ab_short_jobs.sh ROUNDS TREE [TREE ...]     # e.g. 4 /work/redesign_base /work/main
# Four-rooms: runs=100 episodes=200 (1000 envs); pinball: runs=40 episodes=1 env.max_steps=2000 (400 envs).
# Each line: round, tree, domain, steps/s, full-batch steps/s, env steps, wall s, load average.
PY=${PY:-python}
rounds=$1; shift
for round in $(seq 1 "$rounds"); do
  for t in "$@"; do
    for d in fr pb; do
      dir=$(mktemp -d)/job
      if [ $d = fr ]; then args="runs=100 episodes=200"; else args="env=pinball runs=40 episodes=1 env.max_steps=2000"; fi
      (cd "$t" && PYTHONPATH="$t" $PY -W ignore -m srs_torchrl.train $args progress=false logger=none hydra.run.dir="$dir" >/dev/null 2>&1)
      $PY -c "import json,os; s=json.load(open('$dir/summary.json')); print('$round $(basename "$t") $d', round(s['steps_per_second']), round(s.get('full_batch_steps_per_second',0)), s['env_steps'], round(s['wall_s'],2), os.getloadavg()[0])"
    done
  done
done
