"""``python -m srs_torchrl.audit [overrides]``: is a shaping config policy invariant? Checked exactly.

For a tabular env (four-rooms) the audit builds, for every subgoal series the config names, the
MDP over (cell, abstract subgoal state) that ``SubgoalShaping`` induces (the node of an ordered
or branching series, the set of subgoals achieved of a partial order: :func:`audit_series`
takes any of them) (``shaping.invariance.product_mdp``),
solves it by value iteration with and without the shaping term (same ``agent.gamma``,
``shaping.eta``, ``shaping.potential`` and ``shaping.terminal_potential``) and compares:

- ``policy_agrees`` / ``states_differ``: the greedy policies, state by state (a state differs when
  one policy's greedy action is worse than the other's by more than ``1e-9`` in that policy's
  own Q: exact ties are not differences); ``reachable_states_differ`` counts the differing
  product states that can occur from the start state;
- ``max_q_deviation``: ``max |Q_shaped + Phi - Q|`` over non-terminal product states (0 up to
  solver precision when the shaping is potential based for this episodic MDP: Ng et al. 1999,
  Grzes 2017);
- ``v_start``, ``v_start_shaped``, ``v_start_diff``: the optimal values at the start state's
  product state (its history ``[s0]``: a subgoal at the start state counts there, so
  ``Phi(start)`` is ``eta`` times that count, 0 otherwise) and ``|V_shaped - V|`` there;
- ``start_value_loss``: ``V*(start) - V^pi(start)`` in the *unshaped* MDP, where ``pi`` is the
  greedy policy of the shaped one: what following the shaped optimum costs in true return.

The time limit (``env.max_steps``) is a truncation and is not modelled: the MDP is the
infinite-horizon discounted one that the learners bootstrap towards.

First, for any env (pinball too), the subgoals that cannot be achieved as placed are listed (a
centre inside an obstacle or a wall, a circle the ball cannot enter: ``SUBGOALS:`` and
``unachievable_subgoals`` in ``audit.json``; ``srs_torchrl.shaping.feasibility``).

The report is printed as a table, followed by a verdict line, and written to ``audit.json`` in the
Hydra run dir (default ``outputs/audit/<date>/<time>_<env>_<shaping>``). The exit status is 0
whatever the verdict; a config the audit cannot check (a non-tabular env such as pinball, a
non-exact achiever) is refused with a message and exit status 2.

    python -m srs_torchrl.audit                                     # env=fourrooms shaping=hsrs
    python -m srs_torchrl.audit shaping=nrs
    python -m srs_torchrl.audit shaping=rsrs shaping.subgoals=generate shaping.generate_series=5
    python -m srs_torchrl.audit shaping.terminal_potential=authors shaping.eta=100   # not invariant
    python -m srs_torchrl.audit env.slip=0 shaping.subgoals=path/to/my_subgoals.csv
    python -m srs_torchrl.audit -m shaping=hsrs,rsrs,nrs shaping.terminal_potential=zero,authors
    python -m srs_torchrl.audit hydra.run.dir=/tmp/audit            # audit.json in /tmp/audit
"""
from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig

from srs_torchrl.shaping import SubgoalSeries
from srs_torchrl.shaping.invariance import ProductMDP, product_mdp, value_iteration
from srs_torchrl.train import CONF_DIR
from srs_torchrl.training.builders import build_base_env, build_series

__all__ = ["AuditRefused", "audit", "audit_series", "main", "subgoal_flags"]

log = logging.getLogger("srs_torchrl.audit")

#: Q differences at or below this are ties (the value iteration converges to ~1e-10).
TIE_TOL = 1e-9
#: ``max_q_deviation`` above this means the shaped Q is not the unshaped Q shifted by Phi.
Q_TOL = 1e-6
RUN_DIR = "outputs/audit/${now:%Y-%m-%d}/${now:%H-%M-%S}_${hydra:runtime.choices.env}_${hydra:runtime.choices.shaping}"
SWEEP_DIR = "outputs/audit/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}"


class AuditRefused(ValueError):
    """The config names something the exact audit cannot check."""


def _one_series(series: SubgoalSeries, n: int) -> SubgoalSeries:
    """Row ``n`` alone, without its padding slots (a padded slot is not a subgoal)."""
    idx = torch.nonzero(series.valid[n]).flatten()
    keep = torch.cat([torch.zeros(1, dtype=torch.long), idx + 1])
    succ = series.successors[n][keep][:, keep]
    requires = None
    if series.requires is not None:  # the predecessor bits, renumbered over the kept slots
        bits = (series.requires[n, idx].unsqueeze(-1) >> idx) & 1  # [k, k]: kept j requires kept i
        requires = (bits << torch.arange(idx.numel())).sum(-1).unsqueeze(0)
    return SubgoalSeries(series.centres[n : n + 1, idx], succ.unsqueeze(0), series.labels[n : n + 1], requires)


def _reachable(mdp: ProductMDP, start: int) -> torch.Tensor:
    """``[X]`` bool: product states reachable from ``start`` (episodes stop at terminal states)."""
    step = (mdp.P > 0).any(1)  # [X, X]
    seen = torch.zeros(step.shape[0], dtype=torch.bool)
    seen[start] = True
    frontier = seen.clone()
    while frontier.any():
        live = frontier & ~mdp.terminal
        nxt = step[live].any(0) & ~seen
        seen |= nxt
        frontier = nxt
    return seen


def _evaluate(mdp: ProductMDP, policy: torch.Tensor, gamma: float) -> torch.Tensor:
    """``V^pi`` of a deterministic policy ``[X]`` in ``mdp`` (terminal states worth 0)."""
    X = mdp.P.shape[0]
    rows = torch.arange(X)
    P_pi = mdp.P[rows, policy]  # [X, X]
    r_pi = (P_pi * mdp.R[rows, policy]).sum(-1)
    cont = (~mdp.terminal).double()
    A = torch.eye(X, dtype=torch.float64) - gamma * P_pi * cont.unsqueeze(0)
    try:
        return torch.linalg.solve(A, r_pi)
    except RuntimeError:  # gamma = 1 with a policy that never terminates
        return torch.full((X,), float("nan"), dtype=torch.float64)


def audit_series(P, env_reward, terminal, start, series, eta, gamma, potential, terminal_potential) -> dict:
    """The audit of one series (``num_series == 1``) on a tabular env; see the module docstring."""
    plain = product_mdp(P, env_reward, terminal, series, 0.0, gamma, potential, terminal_potential)
    shaped = product_mdp(P, env_reward, terminal, series, eta, gamma, potential, terminal_potential)
    Q0, Q1 = value_iteration(plain, gamma), value_iteration(shaped, gamma)
    live = ~plain.terminal
    V0, V1 = Q0.max(-1).values, Q1.max(-1).values
    a0, a1 = Q0.argmax(-1), Q1.argmax(-1)
    rows = torch.arange(Q0.shape[0])
    # Differ: the shaped optimum's action is worse for the true reward, or the other way round.
    differ = live & ((Q0[rows, a1] < V0 - TIE_TOL) | (Q1[rows, a0] < V1 - TIE_TOL))
    top2 = Q0.topk(2, -1).values if Q0.shape[1] > 1 else Q0
    ties = live & ((top2[:, 0] - top2[:, -1]) <= TIE_TOL) if Q0.shape[1] > 1 else torch.zeros_like(live)
    x0 = int(plain.initial[start])  # the history [start]: a subgoal at the start counts there
    reach = _reachable(plain, x0)
    dev = (Q1 + shaped.potential.unsqueeze(-1) - Q0).abs()[live]
    V_pi = _evaluate(plain, a1, gamma)
    K = series.num_subgoals
    succ = series.successors[0]
    edges = torch.nonzero(succ[1:, 1:]).tolist()  # (i, j): subgoal i precedes subgoal j
    chain = (edges == [[k, k + 1] for k in range(K - 1)]) and torch.nonzero(succ[0]).flatten().tolist() == [1]
    return {
        "label": int(series.labels[0]),
        "subgoals": [int(round(v)) for v in series.centres[0, :, 0].tolist()],
        "order": "partial" if series.is_partial_order else ("total" if chain else "branching"),
        "edges": None if chain and not series.is_partial_order else edges,
        "abstract_states": int(plain.num_nodes),
        "product_states": int(Q0.shape[0]),
        "states_compared": int(live.sum()),
        "ties": int(ties.sum()),
        "policy_agrees": not bool(differ.any()),
        "states_differ": int(differ.sum()),
        "reachable_states_differ": int((differ & reach).sum()),
        "max_q_deviation": float(dev.max()) if dev.numel() else 0.0,
        "v_start": float(V0[x0]),
        "v_start_shaped": float(V1[x0]),
        "v_start_diff": float((V1[x0] - V0[x0]).abs()),
        "start_value_loss": float(V0[x0] - V_pi[x0]),
    }


def _tabular_env(cfg: DictConfig):
    if cfg.env.name != "fourrooms":
        raise AuditRefused(
            f"env={cfg.env.name!r} is not tabular: the exact audit solves the (state, subgoal) MDP by value "
            f"iteration and needs an env with a transition matrix (available: env=fourrooms)"
        )
    if cfg.env.achiever.kind != "exact":
        raise AuditRefused(f"env.achiever.kind={cfg.env.achiever.kind!r}: the exact audit takes the exact achiever "
                           f"(a subgoal is a state)")
    return build_base_env(cfg.env, 1, "cpu", cfg.seed)


def audit(cfg: DictConfig) -> dict:
    """The audit report of a config (a dict, as written to ``audit.json``)."""
    sh = cfg.shaping
    env = _tabular_env(cfg)
    gamma = float(cfg.agent.gamma)
    head = {
        "env": cfg.env.name, "shaping": sh.name, "potential": sh.potential, "subgoals": sh.get("subgoals"),
        "eta": float(sh.eta), "gamma": gamma, "terminal_potential": sh.get("terminal_potential"),
        "slip": float(cfg.env.slip), "slip_mode": cfg.env.slip_mode, "start": env.start, "goal": env.goal,
        "tie_tol": TIE_TOL, "horizon": "infinite (the env.max_steps truncation is not modelled)",
    }
    if sh.potential == "none":
        if sh.name != "none":
            raise AuditRefused(f"shaping={sh.name!r} has potential=none: set shaping.potential to counter or naive")
        return {**head, "invariant": True, "q_shifted_by_phi": True, "series": [],
                "verdict": "INVARIANT: shaping=none adds no shaping term (trivially policy invariant)"}
    if sh.potential not in ("counter", "naive"):
        raise AuditRefused(f"shaping.potential={sh.potential!r}: the audit checks counter and naive potentials")
    P = env.transition_matrix()
    terminal = torch.zeros(env.n_states, dtype=torch.bool)
    terminal[env.goal] = True
    env_reward = terminal.double() * env.goal_reward
    series, _ = build_series(cfg, env)
    rows = []
    for n in range(series.num_series):
        rows.append(audit_series(P, env_reward, terminal, env.start, _one_series(series, n), float(sh.eta), gamma,
                                 sh.potential, sh.terminal_potential))
    changed = [r for r in rows if not r["policy_agrees"]]
    max_dev = max(r["max_q_deviation"] for r in rows)
    what = (f"shaping={sh.name} (potential={sh.potential}, eta={float(sh.eta):g}, "
            f"terminal_potential={sh.terminal_potential}, gamma={gamma:g}, slip={float(cfg.env.slip):.3g})")
    if changed:
        verdict = (f"NOT INVARIANT: {what} changes the optimal policy for {len(changed)}/{len(rows)} series "
                   f"(up to {max(r['reachable_states_differ'] for r in rows)} reachable states; worst true-value "
                   f"loss at the start {max(r['start_value_loss'] for r in rows):.3g}; "
                   f"max |Q_shaped + Phi - Q| = {max_dev:.3g})")
    elif max_dev > Q_TOL:
        verdict = (f"INVARIANT (greedy policies agree for all {len(rows)} series) but Q_shaped != Q - Phi "
                   f"(max deviation {max_dev:.3g}): {what} is not potential based here; a larger eta may "
                   f"change the policy")
    else:
        verdict = (f"INVARIANT: {what} leaves the optimal policy unchanged for all {len(rows)} series "
                   f"(max |Q_shaped + Phi - Q| = {max_dev:.3g})")
    return {**head, "invariant": not changed, "q_shifted_by_phi": max_dev <= Q_TOL,
            "max_q_deviation": max_dev, "max_v_start_diff": max(r["v_start_diff"] for r in rows),
            "series": rows, "verdict": verdict}


def format_table(report: dict) -> str:
    cols = [("series", "label", "{}"), ("subgoals", "subgoals", "{}"), ("agree", "policy_agrees", "{}"),
            ("differ", "states_differ", "{}"), ("reach.differ", "reachable_states_differ", "{}"),
            ("max|Q'+Phi-Q|", "max_q_deviation", "{:.3g}"), ("V(start)", "v_start", "{:.6f}"),
            ("V'(start)", "v_start_shaped", "{:.6f}"), ("|V'-V|(start)", "v_start_diff", "{:.3g}"),
            ("value loss", "start_value_loss", "{:.3g}")]
    cells = [[h for h, _, _ in cols]]
    for r in report["series"]:
        row = []
        for _, key, fmt in cols:
            v = r[key]
            if key == "subgoals":
                v = "-".join(str(s) for s in v) + ("" if r["edges"] is None else f" {r['order']} {r['edges']}")
            elif key == "states_differ":
                v = f"{v}/{r['states_compared']}"
            row.append(fmt.format(v))
        cells.append(row)
    widths = [max(len(c[i]) for c in cells) for i in range(len(cols))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(row, widths)) for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def subgoal_flags(cfg: DictConfig) -> list[str]:
    """The subgoals of the config's series that cannot be achieved as placed (any env): a centre in
    an obstacle or a wall, or out of the ball's reach (``srs_torchrl.shaping.feasibility``)."""
    from srs_torchrl.shaping.feasibility import fourrooms_flags, pinball_flags

    if cfg.shaping.name == "none" or cfg.env.name not in ("fourrooms", "pinball"):
        return []
    env = build_base_env(cfg.env, 1, "cpu", cfg.seed)
    series, extra = build_series(cfg, env)
    by: dict[int, list] = {}
    for n in range(series.num_series):
        by.setdefault(int(series.labels[n]), [series.centres[n, k].tolist() for k in range(int(series.lengths[n]))])
    if cfg.env.name == "pinball":
        radius = cfg.env.achiever.radius
        if radius is None:
            radius = float(extra["radius"].reshape(-1)[0]) if "radius" in extra else 0.04
        flags = pinball_flags(env.map, by, float(radius))
    else:
        flags = fourrooms_flags(env, {label: [int(c[0]) for c in cs] for label, cs in by.items()})
    return [f.text() for f in flags]


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> None:
    torch.set_num_threads(max(int(cfg.threads), 1))
    flags = subgoal_flags(cfg)
    if flags:
        print(f"SUBGOALS: {len(flags)} cannot be achieved as placed: " + "; ".join(flags))
    elif cfg.shaping.name != "none":
        print("SUBGOALS: every subgoal lies in free space and can be reached")
    try:
        report = audit(cfg)
    except AuditRefused as e:
        print(f"audit refused: {e}", file=sys.stderr)
        sys.exit(2)
    report["unachievable_subgoals"] = flags
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "audit.json").write_text(json.dumps(report, indent=1))
    if report["series"]:
        print(format_table(report))
    print(f"VERDICT: {report['verdict']}")
    print(f"report: {out / 'audit.json'}")


def _default_dirs(argv: list[str]) -> list[str]:
    """Audit outputs go under ``outputs/audit/`` unless the command line says otherwise."""
    extra = []
    if not any(a.lstrip("+~").startswith("hydra.run.dir=") for a in argv):
        extra.append(f"hydra.run.dir={RUN_DIR}")
    if not any(a.lstrip("+~").startswith("hydra.sweep.dir=") for a in argv):
        extra.append(f"hydra.sweep.dir={SWEEP_DIR}")
    return extra


if __name__ == "__main__":
    sys.argv += _default_dirs(sys.argv[1:])
    main()
