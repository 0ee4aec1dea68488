"""``hil bench broadcast``: the propagation experiment of seed section 2.2.5.

A robot learns of an event and broadcasts once per period; each teammate hears
each broadcast with probability ``p``. How many broadcasts until every
teammate has heard it? The seed ran 1000 trials per team size for
p = 0.9, 0.5, 0.1 (Figures 2.4-2.6: teams of 2-10; Figures 2.7-2.9: 10-100).

A team of size N is the sender and N - 1 receivers. The number of broadcasts
until receiver r first hears one is T_r (a geometric variable under the i.i.d.
model), and the team is informed after T = max_r T_r. For the i.i.d. model
the closed form is E[T] = sum_{k>=0} 1 - (1 - (1-p)^k)^(N-1); the same sum with
a Gilbert-Elliott survival function gives the bursty model's exact mean
(``hil.devices.radio_models.closed_form_all_informed``), printed beside the
simulation for both.

The simulation draws every link's first arrival with the loss models the radio
relay uses (``hil.devices.radio_models``), vectorised with numpy over runs x receivers.
With 1000 runs a mean's standard error is up to ~3 % of it (p = 0.1, N = 2),
so the agreement check of the closed form runs the i.i.d. conditions again
with ``--check-runs`` (default 100000) runs.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from hil.devices.radio_models import GilbertElliott, IidLoss, LossModel, closed_form_all_informed
from hivemind.benchmarks import conditions
from hivemind.command_line import count, for_people, number

SEED_FIGURES = {  # (set, p) -> the seed's figure number
    ("small", 0.9): "2.4",
    ("small", 0.5): "2.5",
    ("small", 0.1): "2.6",
    ("large", 0.9): "2.7",
    ("large", 0.5): "2.8",
    ("large", 0.1): "2.9",
}


def _floats(text: str) -> list[float]:
    """``--p``: arrival probabilities, each above 0 and at most 1."""
    one = number("--p", hi=1, above=0)
    return [one(x) for x in text.split(",") if x.strip()]


def _ints(text: str) -> list[int]:
    """Team sizes, 2 to 10000 each ('' for none)."""
    one = count(2, 10_000, "team sizes")
    return [one(x) for x in text.split(",") if x.strip()]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "broadcast",
        help="broadcasts until a whole team hears an event (seed 2.2.5, Figs 2.4-2.9)",
        description=for_people(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--p", type=_floats, default=[0.9, 0.5, 0.1], help="arrival probabilities")
    p.add_argument(
        "--team-sizes", type=_ints, default=list(range(2, 11)), help="small teams (2,...,10)"
    )
    p.add_argument(
        "--large-team-sizes",
        type=_ints,
        default=list(range(10, 101, 10)),
        help="large teams (10,20,...,100); '' for none",
    )
    p.add_argument("--runs", type=count(1, 100_000_000, "--runs"), default=1000,
                   help="trials per condition (1000)")
    p.add_argument(
        "--model",
        default="iid",
        help="iid, gilbert, or both as 'iid,gilbert' (Gilbert-Elliott bursty loss)",
    )
    p.add_argument(
        "--rho", type=number("--rho", lo=0, hi=1), default=0.5,
        help="Gilbert state correlation, 0 = iid (0.5)"
    )
    p.add_argument("--check-runs", type=count(0, 100_000_000, "--check-runs"),
                   default=100_000, help="runs of the i.i.d. check (0: none)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print the JSON object only")
    p.add_argument("--plot", help="write the figures (PNG) here")
    p.set_defaults(func=main)


def make_model(name: str, p: float, rho: float) -> LossModel:
    if name == "iid":
        return IidLoss(1.0 - p)
    if name == "gilbert":
        return GilbertElliott.from_arrival(p, rho)
    raise ValueError(f"unknown model {name!r}: iid or gilbert")


def simulate(model: LossModel, team_size: int, runs: int, rng: np.random.Generator) -> np.ndarray:
    """Broadcasts until all of team_size - 1 receivers have heard, for each run."""
    receivers = team_size - 1
    if receivers < 1:
        return np.zeros(runs, dtype=np.int64)
    first = model.first_arrivals(rng, (runs, receivers))
    return np.asarray(first.max(axis=1))


def condition(
    model_name: str, p: float, team_size: int, runs: int, rho: float, rng: np.random.Generator
) -> dict[str, Any]:
    model = make_model(model_name, p, rho)
    t = simulate(model, team_size, runs, rng)
    cf_mean, cf_std = closed_form_all_informed(model, team_size - 1)
    mean = float(t.mean())
    return {
        "p": p,
        "team_size": team_size,
        "receivers": team_size - 1,
        "model": model_name,
        "mean": round(mean, 4),
        "std": round(float(t.std()), 4),
        "stderr": round(float(t.std()) / np.sqrt(runs), 4),
        "closed_form_mean": round(cf_mean, 4),
        "closed_form_std": round(cf_std, 4),
        "rel_err": round(abs(mean - cf_mean) / cf_mean, 4) if cf_mean else 0.0,
    }


def run(args: argparse.Namespace) -> dict[str, Any]:
    models = [m.strip() for m in args.model.split(",") if m.strip()]
    for m in models:
        make_model(m, 0.5, args.rho)  # fail early on a bad name
    rng = np.random.default_rng(args.seed)
    started = time.perf_counter()
    out: dict[str, Any] = {
        "bench": "broadcast",
        "conditions": conditions(**{
            "runs": args.runs,
            "models": models,
            "p": args.p,
            "team_sizes": args.team_sizes,
            "large_team_sizes": args.large_team_sizes,
            "rho": args.rho if "gilbert" in models else None,
            "seed": args.seed,
            "team": "N robots = 1 sender + N-1 receivers; one broadcast per period",
            "measure": "broadcasts until every receiver has heard at least one",
        }),
    }
    for key, sizes in (("results", args.team_sizes), ("large_results", args.large_team_sizes)):
        out[key] = [
            condition(m, p, n, args.runs, args.rho, rng)
            for m in models
            for p in args.p
            for n in sizes
        ]
    if args.check_runs:
        check = [
            condition("iid", p, n, args.check_runs, args.rho, rng)
            for p in args.p
            for n in sorted(set(args.team_sizes) | set(args.large_team_sizes))
        ]
        worst = max(check, key=lambda r: r["rel_err"])
        out["closed_form_check"] = {
            "model": "iid",
            "runs": args.check_runs,
            "conditions": len(check),
            "max_rel_err": worst["rel_err"],
            "worst": {k: worst[k] for k in ("p", "team_size", "mean", "closed_form_mean")},
            "within_2pct": worst["rel_err"] <= 0.02,
        }
    out["wall_seconds"] = round(time.perf_counter() - started, 3)
    return out


def plot(result: dict[str, Any], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ps = result["conditions"]["p"]
    models = result["conditions"]["models"]
    sets = [s for s in ("results", "large_results") if result.get(s)]
    fig, axes = plt.subplots(
        len(sets), len(ps), figsize=(4.2 * len(ps), 3.4 * len(sets)), squeeze=False
    )
    for row, key in enumerate(sets):
        label = "small" if key == "results" else "large"
        for col, p in enumerate(ps):
            ax = axes[row][col]
            for m in models:
                rows = [r for r in result[key] if r["p"] == p and r["model"] == m]
                n = [r["team_size"] for r in rows]
                ax.errorbar(
                    n,
                    [r["mean"] for r in rows],
                    yerr=[r["std"] for r in rows],
                    fmt="o" if m == "iid" else "s",
                    capsize=3,
                    label=f"{m}: mean ± std ({result['conditions']['runs']} runs)",
                )
                ax.plot(n, [r["closed_form_mean"] for r in rows], "--", label=f"{m}: closed form")
            fig_no = SEED_FIGURES.get((label, p))
            title = f"{label.capitalize()} robot teams, {p} message arrival probability"
            ax.set_title((f"Fig. {fig_no}: " if fig_no else "") + title, fontsize=9)
            ax.set_xlabel("team size")
            ax.set_ylabel("broadcasts until all informed")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(args: argparse.Namespace) -> int:
    result = run(args)
    if args.plot:
        plot(result, args.plot)
        result["plot"] = args.plot
    if args.json:
        print(json.dumps(result))
        return 0
    for key in ("results", "large_results"):
        print(f"{key}:")
        print(f"  {'model':8} {'p':>4} {'N':>4} {'mean':>8} {'std':>8} {'closed':>8} {'err':>6}")
        for r in result[key]:
            print(
                f"  {r['model']:8} {r['p']:4} {r['team_size']:4} {r['mean']:8.3f} "
                f"{r['std']:8.3f} {r['closed_form_mean']:8.3f} {100 * r['rel_err']:5.1f}%"
            )
    if "closed_form_check" in result:
        print("closed-form check:", json.dumps(result["closed_form_check"]))
    return 0
