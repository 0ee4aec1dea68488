"""What a campaign found, for people: success by task and world family with 95 % confidence
intervals (Wilson's), success and perception against the truth by realism (the campaign's
realism axis), time distributions against the seed's chapter-8 figures, and every failure
with the commands that rerun it; as JSON, PNG figures and one self-contained HTML page (the
figures inside it)."""

from __future__ import annotations

import base64
import html
import io
import math
import statistics
from collections import defaultdict
from pathlib import Path
from typing import Any

SEED_FIGURES: dict[str, dict[str, Any]] = {
    "find": {"first_sighting": 30.0, "converge_after_sighting": [20.0, 30.0]},
    "capture": {"first_sighting": [30.0, 40.0], "converge_or_trap": [60.0, 120.0]},
    "announce": {"total": 300.0, "success_rate": 9 / 12},
}
TASK_OF_VERB = {"find": "find", "sentry": "capture", "announce": "announce"}
TIMES = ("first_sighting", "converge_or_trap", "total")


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a success rate (sound at 0 %, 100 % and small n)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def _rate(runs: list[dict[str, Any]]) -> dict[str, Any]:
    ok = sum(bool(r.get("success")) for r in runs)
    lo, hi = wilson(ok, len(runs))
    return {"runs": len(runs), "successes": ok, "success_rate": round(ok / max(len(runs), 1), 3),
            "ci95": [round(lo, 3), round(hi, 3)]}


PERCEPTION_COUNTS = ("commits", "correct", "wrong_landmark", "false_positives", "passes",
                     "missed", "sightings", "false_sightings", "doubts", "doubts_of_errors",
                     "doubts_of_correct")


def perception_figures(results: list[dict[str, Any]]) -> dict[str, Any] | None:
    """Perception against the truth over some runs (``hil.run.truth``): the counts summed,
    and the rates over the metres driven, landmarks passed and robot-minutes of them all."""
    runs = [r["perception"] for r in results if r.get("perception")]
    if not runs:
        return None
    total = {k: sum(int(p.get(k, 0)) for p in runs) for k in PERCEPTION_COUNTS}
    driven = sum(float(p.get("driven_m", 0.0)) for p in runs)
    minutes = sum(float(p.get("robot_minutes", 0.0)) for p in runs)
    return {"runs": len(runs), **total, "driven_m": round(driven, 1),
            "robot_minutes": round(minutes, 2),
            "landmark_false_positives_per_100m":
                round(100 * total["false_positives"] / driven, 3) if driven > 0 else None,
            "landmark_miss_rate":
                round(total["missed"] / total["passes"], 4) if total["passes"] else None,
            "false_sightings_per_min":
                round(total["false_sightings"] / minutes, 3) if minutes > 0 else None}


def _median_or_none(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def summarise(results: list[dict[str, Any]]) -> dict[str, Any]:
    by_task: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in results:
        by_task[str(r.get("task"))].append(r)
    tasks = {}
    for task, runs in sorted(by_task.items()):
        families: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for r in runs:
            families[str(r.get("family"))].append(r)
        times = {k: _median_or_none([float(r[k]) for r in runs if r.get(k) is not None])
                 for k in TIMES}
        tasks[task] = {**_rate(runs), "median_s": times,
                       "seed_figures": SEED_FIGURES.get(TASK_OF_VERB.get(task.split()[0], "")),
                       "by_family": {f: _rate(rs) for f, rs in sorted(families.items())},
                       "by_realism": by_realism(runs)}
    failures = [{k: r.get(k) for k in ("task", "world", "family", "placement", "plan",
                                        "realism", "seed", "outcome", "error", "rerun")}
                for r in results if not r.get("success")]
    return {"runs": len(results), **_rate(results), "tasks": tasks,
            "by_realism": by_realism(results), "failures": failures}


def realism_of_result(result: dict[str, Any]) -> str:
    return str(result.get("realism") or "ideal")


def by_realism(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Success and perception against the truth for each realism the runs had, in the
    order the runs first had them."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        groups.setdefault(realism_of_result(r), []).append(r)
    return {name: {**_rate(runs), "perception": perception_figures(runs)}
            for name, runs in groups.items()}


def with_reruns(rows: list[tuple[str, dict[str, Any]]], folder: Path) -> list[dict[str, Any]]:
    """The results, each failed run with a fault plan given its rerun scenario in
    ``folder`` (with the world it ran on beside it) and a rerun command that names it."""
    from hil.campaign.cell import Cell, rerun_scenario

    out = []
    for cell_json, result in rows:
        name = result.get("rerun_scenario")
        if name and not result.get("success"):
            cell = Cell.from_json(cell_json)
            folder.mkdir(parents=True, exist_ok=True)
            world = Path(name).stem + "-world.toml"
            (folder / world).write_text(cell.world_text)
            (folder / name).write_text(rerun_scenario(cell, world))
            result = {**result, "rerun": [f"hil run {folder / name} --camera {cell.camera}"]}
        out.append(result)
    return out


def figures(results: list[dict[str, Any]], folder: Path) -> list[Path]:
    """success.png (rates with their intervals) and times.png (distributions and the seed's
    figures as lines)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    summary = summarise(results)
    paths = []
    labels, rates, errs = [], [], []
    several = len(summary["by_realism"]) > 1  # success drawn against realism
    for task, t in summary["tasks"].items():
        for family, f in (t["by_realism"] if several else t["by_family"]).items():
            labels.append(f"{task[:18]}\n{family[:18]}")
            rates.append(100 * f["success_rate"])
            lo, hi = f["ci95"]
            errs.append((100 * (f["success_rate"] - lo), 100 * (hi - f["success_rate"])))
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(labels)), 4.0))
    ax.bar(range(len(labels)), rates, color="#4c72b0",
           yerr=list(zip(*errs, strict=True)) if errs else None, capsize=4)
    ax.set_xticks(range(len(labels)), labels, fontsize=8)
    ax.set_ylim(0, 105)
    ax.set_ylabel("runs that succeeded (%), bars: 95 % interval")
    ax.set_title(f"Success by task and {'realism' if several else 'world family'} "
                 f"({len(results)} runs)")
    fig.tight_layout()
    paths.append(folder / "success.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(TIMES), figsize=(12.0, 3.6))
    for ax, key in zip(axes, TIMES, strict=True):
        _times_panel(ax, key, results)
    fig.tight_layout()
    paths.append(folder / "times.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def seed_lines(task: str, key: str) -> list[float]:
    """The seed's figures for ``key`` of ``task``, as times to draw (none, one or a range)."""
    seed = (SEED_FIGURES.get(TASK_OF_VERB.get(task.split()[0], "")) or {}).get(key)
    return [float(s) for s in seed] if isinstance(seed, list) else [float(seed)] if seed else []


def _times_panel(ax: Any, key: str, results: list[dict[str, Any]]) -> None:
    """One time's distribution by task; the seed's figures dashed, said only where drawn."""
    dashed = False
    for task, runs in _by_task(results).items():
        values = [float(r[key]) for r in runs if r.get(key) is not None]
        if values:
            ax.hist(values, bins=15, alpha=0.6, label=f"{task[:20]} ({len(values)})")
        for s in seed_lines(task, key):
            ax.axvline(s, color="#c44e52", linestyle="--")
            dashed = True
    ax.set_title(key.replace("_", " ") + " (sim s)")
    ax.set_xlabel("seconds" + ("; dashed: the seed's robots (ch. 8)" if dashed else ""))
    ax.set_ylabel("runs")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    else:
        ax.text(0.5, 0.5, "no run got this far", ha="center", transform=ax.transAxes)


def seed_text(figures: dict[str, Any] | None) -> str:
    """The seed's figures in words: ``first sighting 30 s; converge after sighting 20-30 s``."""
    def value(key: str, v: Any) -> str:
        if key.endswith("_rate"):
            return f"{100 * float(v):.0f} %"
        return f"{v[0]:g}-{v[1]:g} s" if isinstance(v, list) else f"{v:g} s"

    return "; ".join(f"{k.replace('_', ' ')} {value(k, v)}" for k, v in (figures or {}).items())


def _by_task(results: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in results:
        out[str(r.get("task"))].append(r)
    return out


def html_page(name: str, results: list[dict[str, Any]], pngs: list[Path]) -> str:
    s = summarise(results)
    esc = html.escape
    rows = []
    for task, t in s["tasks"].items():
        med = ", ".join(f"{k.replace('_', ' ')} {v:.1f} s" for k, v in t["median_s"].items()
                        if v is not None) or "--"
        rows.append(f"<tr><th>{esc(task)}</th><td>all</td><td>{t['successes']}/{t['runs']}</td>"
                    f"<td>{100 * t['success_rate']:.1f} %</td><td>{100 * t['ci95'][0]:.1f}-"
                    f"{100 * t['ci95'][1]:.1f} %</td><td>{esc(med)}</td>"
                    f"<td>{esc(seed_text(t['seed_figures']))}</td></tr>")
        for family, f in t["by_family"].items():
            rows.append(f"<tr><td></td><td>{esc(family)}</td><td>{f['successes']}/{f['runs']}"
                        f"</td><td>{100 * f['success_rate']:.1f} %</td><td>"
                        f"{100 * f['ci95'][0]:.1f}-{100 * f['ci95'][1]:.1f} %</td><td></td>"
                        "<td></td></tr>")
    realism_rows = "".join(_realism_row(name, r) for name, r in s["by_realism"].items())
    images = "".join(
        f'<p><img alt="{esc(p.stem)}" src="data:image/png;base64,'
        f'{base64.b64encode(p.read_bytes()).decode()}"></p>' for p in pngs)
    fails = "".join(
        f"<tr><td>{esc(str(f['task']))}</td><td>{esc(str(f['world']))}</td>"
        f"<td>{esc(str(f['placement']))}</td><td>{esc(str(f['plan']))}</td>"
        f"<td>{esc(str(f.get('realism') or 'ideal'))}</td>"
        f"<td>{f['seed']}</td><td>{esc(str(f['outcome']))}</td>"
        f"<td><code>{'<br>'.join(esc(c) for c in f.get('rerun') or [])}</code></td></tr>"
        for f in s["failures"])
    buffer = io.StringIO()
    buffer.write(f"""<!doctype html><html><head><meta charset="utf-8">
<title>Campaign {esc(name)}</title><style>
body {{ font-family: sans-serif; margin: 2em; max-width: 75em; }}
table {{ border-collapse: collapse; margin: 1em 0; }}
td, th {{ border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: left; vertical-align: top; }}
code {{ font-size: 0.85em; }}
</style></head><body>
<h1>Campaign {esc(name)}</h1>
<p>{s['runs']} runs, {s['successes']} succeeded ({100 * s['success_rate']:.1f} %, 95 %
interval {100 * s['ci95'][0]:.1f}-{100 * s['ci95'][1]:.1f} %, Wilson). Times are simulated
seconds from the start of a run; the seed's figures are those of its physical robots
(chapter 8). The propagation figures (2.4-2.9) come from <code>hil bench broadcast</code>;
this campaign holds no such runs.</p>
<h2>Success by task and world family</h2>
<table><tr><th>task</th><th>world family</th><th>succeeded</th><th>rate</th>
<th>95 % interval</th><th>medians</th><th>the seed</th></tr>{''.join(rows)}</table>
<h2>Success and perception by realism</h2>
<p>Perception against the truth (docs/realism.md): landmark commits where no landmark is, per
100 m driven; landmarks passed through the middle of without a commit; tracker sightings with
no target of that colour in view, per robot-minute.</p>
<table><tr><th>realism</th><th>succeeded</th><th>rate</th><th>95 % interval</th>
<th>false positives / 100 m</th><th>miss rate</th><th>false sightings / min</th></tr>
{realism_rows}</table>
{images}
<h2>Failures ({len(s['failures'])}), each with the commands that rerun it</h2>
<table><tr><th>task</th><th>world</th><th>placement</th><th>faults</th><th>realism</th><th>seed</th>
<th>outcome</th><th>rerun</th></tr>{fails}</table>
</body></html>
""")
    return buffer.getvalue()


def _realism_row(name: str, r: dict[str, Any]) -> str:
    p = r.get("perception") or {}

    def cell(key: str) -> str:
        value = p.get(key)
        return "--" if value is None else f"{value:g}"

    return (f"<tr><th>{html.escape(name)}</th><td>{r['successes']}/{r['runs']}</td>"
            f"<td>{100 * r['success_rate']:.1f} %</td><td>{100 * r['ci95'][0]:.1f}-"
            f"{100 * r['ci95'][1]:.1f} %</td><td>{cell('landmark_false_positives_per_100m')}"
            f"</td><td>{cell('landmark_miss_rate')}</td>"
            f"<td>{cell('false_sightings_per_min')}</td></tr>")
