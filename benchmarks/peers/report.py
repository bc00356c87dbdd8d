"""The peer comparison's tables and figures, from the run files of the harnesses.

    target/peers/pmcts/venv/bin/python benchmarks/peers/report.py \\
        --results results/peers --timing results/peers/timing --out target/peers/report

Writes ``report.md`` (the tables of docs/peers.md: final scores with 95% intervals over the
seeds, paired differences against Pareto MCTS, planning time per decision and per mission from the
separate timing pass in ``--timing``, protocol amendment 5),
``final.csv``, ``curves.csv`` and the figures ``rmse_samples.png`` and ``rmse_distance.png``
(RMSE against samples and against distance driven, one panel per map) and ``paths_seed0.png``
(every method's path on seed 0 over each map). Only runs of the common
protocol enter the tables; SGP-Tools' published runs (its own protocol) get their own table.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any, Dict, List, Tuple

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import common  # noqa: E402

# Student t quantiles t_{0.975, df} for the 95% intervals (df 1..30; beyond, the normal's).
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042]
REFERENCE = "pmcts/pareto_mcts"
AK = "pypolo/myopic-ak"


def shown(path: Path) -> str:
    """``path`` relative to the project root when it lies inside it (the report's text)."""
    try:
        return str(path.resolve().relative_to(common.ROOT))
    except ValueError:
        return str(path)


def interval(values: List[float]) -> Tuple[float, float, int]:
    """Mean and half-width of the 95% t interval."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    n = len(v)
    if n == 0:
        return float("nan"), float("nan"), 0
    if n == 1:
        return float(v[0]), float("nan"), 1
    t = T975[n - 2] if n - 1 <= len(T975) else 1.96
    return float(v.mean()), float(t * v.std(ddof=1) / math.sqrt(n)), n


def load(results: Path, protocol: str) -> Dict[Tuple[str, str], Dict[int, Dict[str, Any]]]:
    """``{(map, "peer/method"): {seed: run}}`` of one protocol."""
    runs: Dict[Tuple[str, str], Dict[int, Dict[str, Any]]] = defaultdict(dict)
    for path in sorted(results.glob(f"*/{protocol}/*/*.json")):
        with open(path) as f:
            run = json.load(f)
        runs[(run["map"], f"{run['peer']}/{run['method']}")][run["seed"]] = run
    return runs


def method_order(runs) -> List[str]:
    """The methods of ``load``'s runs, pmcts's first, then by name."""
    return sorted({k[1] for k in runs}, key=lambda s: (not s.startswith("pmcts"), s))


def row_at(run: Dict[str, Any], samples: int) -> Dict[str, Any] | None:
    for row in run["curve"]:
        if row["samples"] == samples:
            return row
    return None


def fmt(mean: float, half: float, digits: int = 2) -> str:
    if not math.isfinite(mean):
        return "-"
    if not math.isfinite(half):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {half:.{digits}f}"


def final_table(runs, maps, methods, samples: int) -> Tuple[List[str], List[List[Any]]]:
    lines = ["| map | method | seeds | RMSE | SMSE | NLPD | MSLL | distance | planning a mission "
             "(s; scoring runs, two at a time) |", "|---|---|---|---|---|---|---|---|---|"]
    rows = []
    for m in maps:
        for method in methods:
            by_seed = runs.get((m, method), {})
            finals = [row_at(r, samples) for r in by_seed.values()]
            finals = [f for f in finals if f is not None]
            if not finals:
                continue
            cells = [interval([f.get(k) for f in finals]) for k in ("rmse", "smse", "nlpd", "msll")]
            dist = interval([f.get("distance") for f in finals])
            plan = float(np.mean([planning_seconds(r) for r in by_seed.values()]))
            lines.append(f"| {m} | {method} | {len(finals)} | " + " | ".join(
                fmt(mu, h, 3 if k == 1 else 2) for k, (mu, h, _) in enumerate(cells))
                + f" | {fmt(dist[0], dist[1], 0)} | {plan:.1f} |")
            rows.append([m, method, len(finals)] + [c[0] for c in cells] + [c[1] for c in cells]
                        + [dist[0]])
    return lines, rows


def at_distance(run: Dict[str, Any], distance: float, key: str = "rmse") -> float | None:
    """The curve's ``key`` at ``distance`` driven, linear between its rows (None if the run
    does not get that far)."""
    rows = [r for r in run["curve"] if r.get("distance") is not None]
    for a, b in zip(rows, rows[1:]):
        if a["distance"] <= distance <= b["distance"]:
            if b["distance"] == a["distance"]:
                return float(b[key])
            t = (distance - a["distance"]) / (b["distance"] - a["distance"])
            return float(a[key] + t * (b[key] - a[key]))
    return None


def common_distances(runs, maps, methods, step: float = 50.0) -> Dict[str, float]:
    """Per map, the largest multiple of ``step`` that every run of every method in ``methods``
    reaches: the distance at which the report compares them (fixed by the runs' lengths, not by
    their scores)."""
    out = {}
    for m in maps:
        ends = [max((r["distance"] for r in run["curve"] if r.get("distance") is not None),
                    default=0.0)
                for method in methods for run in runs.get((m, method), {}).values()]
        if ends and math.floor(min(ends) / step) * step > 0:
            out[m] = math.floor(min(ends) / step) * step
    return out


def distance_table(runs, maps, methods, distances: Dict[str, float]) -> List[str]:
    """RMSE at the same distance driven, ``distances[map]`` (``common_distances``)."""
    lines = ["| map | distance | method | seeds | RMSE | samples then (mean) |",
             "|---|---|---|---|---|---|"]
    for m in maps:
        if m not in distances:
            continue
        d = distances[m]
        for method in methods:
            by_seed = runs.get((m, method), {})
            reached = [(at_distance(r, d), at_distance(r, d, "samples")) for r in by_seed.values()]
            reached = [pair for pair in reached if pair[0] is not None]
            if not reached:
                continue
            mu, h, n = interval([rmse for rmse, _ in reached])
            counts = [count for _, count in reached]
            lines.append(f"| {m} | {d:.0f} | {method} | {n} | {fmt(mu, h)} | {np.mean(counts):.0f} |")
    return lines


def variant_of(method: str) -> str | None:
    """The base planner of an isolation run (protocol amendment 8: ``pmcts/<planner>-<variant>``),
    or None for a method of the comparison itself."""
    peer, name = method.split("/", 1)
    if peer != "pmcts" or "-" not in name:
        return None
    return f"pmcts/{name.split('-', 1)[0]}"


def paired_table(runs, maps, methods, samples: int, reference=None) -> List[str]:
    """Differences of final RMSE, method minus the reference's (Pareto MCTS, or for each
    isolation run its base planner when ``reference`` is ``variant_of``), paired by seed."""
    lines = ["| map | method | pairs | RMSE − the reference's | method better in |",
             "|---|---|---|---|---|"]
    for m in maps:
        for method in methods:
            ref_name = REFERENCE if reference is None else reference(method)
            if method == ref_name or ref_name is None:
                continue
            ref = runs.get((m, ref_name), {})
            other = runs.get((m, method), {})
            diffs = []
            for seed in sorted(set(ref) & set(other)):
                a, b = row_at(ref[seed], samples), row_at(other[seed], samples)
                if a is not None and b is not None:
                    diffs.append(b["rmse"] - a["rmse"])
            if not diffs:
                continue
            mu, h, n = interval(diffs)
            wins = sum(d < 0 for d in diffs)
            lines.append(f"| {m} | {method} | {n} | {fmt(mu, h)} | {wins} of {n} |")
    return lines


def planning_seconds(run: Dict[str, Any]) -> float:
    """A mission's time without the scoring on the evaluation grid: pmcts's harness leaves the
    scoring out of ``mission_seconds``; PyPolo's main.py evaluates inside its loop, so its
    harness records the loop without it in the notes; SGP-Tools' common mode plans once, and its
    ``mission_seconds`` adds the map fits that score it."""
    notes = run.get("notes", {})
    if "mission_seconds_without_eval" in notes:
        return float(notes["mission_seconds_without_eval"])
    if run["peer"] == "sgptools":
        return float(sum(run["decision_seconds"]))
    return float(run["mission_seconds"])


def timing_table(runs, methods) -> List[str]:
    lines = ["| method | missions | decisions a mission | per decision, median (s) | "
             "per decision, mean (s) | per mission, without the scoring (s) | "
             "per mission, as recorded (s) |", "|---|---|---|---|---|---|---|"]
    for method in methods:
        per_decision: List[float] = []
        missions: List[float] = []
        planning: List[float] = []
        counts: List[int] = []
        for (m, meth), by_seed in runs.items():
            if meth != method:
                continue
            for r in by_seed.values():
                per_decision.extend(r["decision_seconds"])
                missions.append(r["mission_seconds"])
                planning.append(planning_seconds(r))
                counts.append(len(r["decision_seconds"]))
        if not missions:
            continue
        mu, h, _ = interval(missions)
        pu, ph, _ = interval(planning)
        lines.append(f"| {method} | {len(missions)} | {np.mean(counts):.0f} | "
                     f"{np.median(per_decision):.4g} | {np.mean(per_decision):.4g} | "
                     f"{fmt(pu, ph, 1)} | {fmt(mu, h, 1)} |")
    return lines


def timing_section(timing: Path) -> List[str]:
    """The timing table of the separate timing pass (protocol amendment 5), with its CPU."""
    runs = load(timing, "common")
    if not runs:
        return [f"(no timing pass in `{shown(timing)}`)"]
    methods = method_order(runs)
    cpus = sorted({r.get("cpu", "?") for by_seed in runs.values() for r in by_seed.values()})
    keys = sorted({(k[0], s) for k, by_seed in runs.items() for s in by_seed})
    return [f"From `{shown(timing)}`: {', '.join(cpus)}; missions {keys[0][0]} seeds "
            f"{', '.join(str(s) for s in sorted({k[1] for k in keys}))}.", "",
            *timing_table(runs, methods)]


def curves(runs, maps, methods, key: str) -> Dict[Tuple[str, str], Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Mean RMSE and its 95% half-width against samples (``key="samples"``) or against the
    distance (the mean distance at each sample count)."""
    out = {}
    for m in maps:
        for method in methods:
            by_seed = runs.get((m, method), {})
            per_k: Dict[int, List[Tuple[float, float]]] = defaultdict(list)
            for r in by_seed.values():
                for row in r["curve"]:
                    per_k[row["samples"]].append((row["rmse"], row.get("distance")))
            if not per_k:
                continue
            ks = sorted(per_k)
            x = np.array([k if key == "samples" else
                          np.mean([d for _, d in per_k[k] if d is not None] or [np.nan])
                          for k in ks], dtype=float)
            stats = [interval([e for e, _ in per_k[k]]) for k in ks]
            out[(m, method)] = (x, np.array([s[0] for s in stats]), np.array([s[1] for s in stats]))
    return out


def figure(data, maps, methods, key: str, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(maps), figsize=(4.2 * len(maps), 3.8), squeeze=False)
    for ax, m in zip(axes[0], maps):
        for method in methods:
            if (m, method) not in data:
                continue
            x, mu, h = data[(m, method)]
            ok = np.isfinite(x)
            if not ok.any():
                continue
            ax.plot(x[ok], mu[ok], label=method, lw=1.2)
            ax.fill_between(x[ok], (mu - np.nan_to_num(h))[ok], (mu + np.nan_to_num(h))[ok], alpha=0.2)
        ax.set_title(m)
        ax.set_xlabel("samples" if key == "samples" else "distance driven after the pilot")
        ax.set_ylabel("RMSE (grey levels)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def paths_figure(runs, protocol: Dict[str, Any], maps, methods, seed: int, path: Path) -> None:
    """Every method's driven path on seed ``seed`` over each map's truth (rows: methods)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [meth for meth in methods if any((m, meth) in runs and seed in runs[(m, meth)]
                                            for m in maps)]
    if not rows:
        return
    pilot = common.bezier_pilot(protocol["common"]["task_extent"],
                                protocol["common"]["pilot_samples"])
    fig, axes = plt.subplots(len(rows), len(maps), figsize=(2.6 * len(maps), 2.6 * len(rows)),
                             squeeze=False)
    for j, m in enumerate(maps):
        terrain = common.Terrain.load(protocol, m)
        for i, meth in enumerate(rows):
            ax = axes[i][j]
            # Every third cell: the figure is for the paths, and stays small in the docs.
            ax.imshow(terrain.matrix[::3, ::3], origin="lower", extent=terrain.extent,
                      cmap="gray")
            run = runs.get((m, meth), {}).get(seed)
            if run is not None and run["path"]:
                pts = np.asarray(run["path"], dtype=float).reshape(-1, 2)
                pts = pts[: protocol["common"]["samples"] - len(pilot)]
                ax.plot(pts[:, 0], pts[:, 1], ".-", ms=1.5, lw=0.5, color="tab:orange")
            ax.plot(pilot[:, 0], pilot[:, 1], ".", ms=1.5, color="tab:cyan")
            ax.set_xlim(terrain.extent[0], terrain.extent[1])
            ax.set_ylim(terrain.extent[2], terrain.extent[3])
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(m, fontsize=9)
            if j == 0:
                ax.set_ylabel(meth, fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    # 28 terrain panels in true colour come to about 2 MB; 64 colours keep it readable at 0.6 MB.
    from PIL import Image  # matplotlib's own dependency

    Image.open(path).convert("RGB").quantize(colors=64).save(path, optimize=True)


def published_sgptools(results: Path) -> List[str]:
    """SGP-Tools under its own protocol: RMSE (grey levels) and planning time per waypoint count."""
    runs = load(results, "published")
    lines = ["| map | method | waypoints | repeats | RMSE (grey levels) | planning time (s) |",
             "|---|---|---|---|---|---|"]
    for (m, method), by_seed in sorted(runs.items()):
        per_n: Dict[int, List[Dict[str, Any]]] = defaultdict(list)
        for r in by_seed.values():
            for row in r["curve"]:
                per_n[row.get("waypoints", row["samples"])].append(row)
        for n in sorted(per_n):
            rm = interval([row["rmse"] for row in per_n[n]])
            tm = interval([row.get("ipp_seconds") for row in per_n[n]])
            lines.append(f"| {m} | {method} | {n} | {rm[2]} | {fmt(rm[0], rm[1])} | {fmt(tm[0], tm[1], 1)} |")
    return lines


def crossfit_paired(results: Path, runs, maps: List[str], samples: int) -> List[str]:
    """PyPolo's AK model on another method's samples minus PyPolo's AK robot's own final RMSE,
    paired by seed: the part of AK's lead that where its samples are explains."""
    lines = ["| map | AK model on the samples of | pairs | RMSE − the AK robot's own | "
             "lower in |", "|---|---|---|---|---|"]
    for m in maps:
        own = runs.get((m, AK), {})
        per_source: Dict[str, List[float]] = defaultdict(list)
        for path in sorted(results.glob(f"crossfit/pypolo-ak/{m}/*.json")):
            with open(path) as f:
                d = json.load(f)
            row = row_at(own[d["seed"]], samples) if d["seed"] in own else None
            if row is not None:
                per_source[d["source"]].append(d["rmse"] - row["rmse"])
        for source, diffs in sorted(per_source.items()):
            mu, h, n = interval(diffs)
            lines.append(f"| {m} | {source} | {n} | {fmt(mu, h)} | {sum(x < 0 for x in diffs)} of {n} |")
    return lines


def published_compact(results: Path, counts=(10, 20, 50, 100)) -> List[str]:
    """SGP-Tools' two required methods side by side at GreedySGP's waypoint counts."""
    runs = load(results, "published")
    cell: Dict[Tuple[str, str, int], List[Dict[str, Any]]] = defaultdict(list)
    for (m, method), by_seed in runs.items():
        for r in by_seed.values():
            for row in r["curve"]:
                cell[(m, method, row.get("waypoints", row["samples"]))].append(row)
    maps = sorted({k[0] for k in cell})
    lines = ["| map | waypoints | ContinuousSGP RMSE | its planning (s) | GreedySGP RMSE | "
             "its planning (s) |", "|---|---|---|---|---|---|"]
    for m in maps:
        for n in counts:
            row = [m, str(n)]
            for method in ("sgptools/ContinuousSGP", "sgptools/GreedySGP"):
                rows = cell.get((m, method, n), [])
                rm = interval([r["rmse"] for r in rows])
                tm = interval([r.get("ipp_seconds") for r in rows])
                row += [f"{fmt(rm[0], rm[1])} ({rm[2]})" if rows else "-",
                        fmt(tm[0], tm[1], 1) if rows else "-"]
            lines.append("| " + " | ".join(row) + " |")
    return lines


def crossfit_table(results: Path, maps: List[str]) -> List[str]:
    """Final RMSE of each method's samples under each model (crossfit.py), mean ± 95% interval."""
    cells: Dict[Tuple[str, str, str], List[float]] = defaultdict(list)
    own: Dict[Tuple[str, str], List[float]] = defaultdict(list)
    hyper: Dict[Tuple[str, str], List[Dict[str, Any]]] = defaultdict(list)
    for path in sorted(results.glob("crossfit/*/*/*.json")):
        with open(path) as f:
            d = json.load(f)
        cells[(d["map"], d["source"], d["model"])].append(d["rmse"])
        if d["model"] == "pmcts-rbf":
            own[(d["map"], d["source"])].append(d["source_rmse"])
            if d.get("hyperparameters"):
                hyper[(d["map"], d["source"])].append(d["hyperparameters"])
    models = sorted({k[2] for k in cells})
    if not models:
        return ["(no cross-fitted runs)"]
    import pmcts  # the noise variance's upper bound that crossfit.py keeps: the mission default's

    noise_upper = pmcts.Planner().mission["gp"]["noise_variance_bounds"][1]
    lines = ["| map | samples of | the mission's own map | " + " | ".join(models)
             + " | pmcts-rbf's length scale (median, range) | its refits at a bound: length "
             "scale at the lower, noise at the upper |",
             "|---|---|---|" + "---|" * len(models) + "---|---|"]
    for m in maps:
        for source in sorted({k[1] for k in cells if k[0] == m}):
            row = [fmt(*interval(own.get((m, source), []))[:2])]
            for model in models:
                mu, h, n = interval(cells.get((m, source, model), []))
                row.append(f"{fmt(mu, h)} ({n})" if n else "-")
            hs = hyper.get((m, source), [])
            ls = [h["length_scale"] for h in hs]
            row.append(f"{np.median(ls):.2f} ({min(ls):.2f}-{max(ls):.2f})" if ls else "-")
            low = sum(h["length_scale"] <= h["length_scale_bounds"][0] * (1 + 1e-3) for h in hs)
            high = sum(h["noise_variance"] >= noise_upper * (1 - 1e-3) for h in hs)
            row.append(f"{low} / {high} of {len(hs)}" if hs else "-")
            lines.append(f"| {m} | {source} | " + " | ".join(row) + " |")
    return lines


def main(argv: List[str] | None = None) -> int:
    protocol = common.load_protocol()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--results", type=Path, default=common.ROOT / "results/peers")
    ap.add_argument("--timing", type=Path, default=common.ROOT / "results/peers/timing",
                    help="run files of the timing pass (one at a time, one core, quiet machine)")
    ap.add_argument("--out", type=Path, default=common.ROOT / "target/peers/report")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    runs = load(args.results, "common")
    maps = [m for m in protocol["common"]["maps"] if any(k[0] == m for k in runs)]
    every = method_order(runs)
    methods = [meth for meth in every if variant_of(meth) is None]
    variants = [meth for meth in every if variant_of(meth) is not None]
    bases = sorted({variant_of(v) for v in variants})
    samples = protocol["common"]["samples"]
    distances = common_distances(runs, maps, every)
    final_lines, final_rows = final_table(runs, maps, methods, samples)
    with open(args.out / "final.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["map", "method", "seeds"] + [f"{k}_mean" for k in ("rmse", "smse", "nlpd", "msll")]
                   + [f"{k}_ci95" for k in ("rmse", "smse", "nlpd", "msll")] + ["distance_mean"])
        w.writerows(final_rows)
    by_samples = curves(runs, maps, methods, "samples")
    by_distance = curves(runs, maps, methods, "distance")
    with open(args.out / "curves.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["map", "method", "samples", "distance_mean", "rmse_mean", "rmse_ci95"])
        for key, (x, mu, h) in by_samples.items():
            dist = by_distance[key][0]
            for i in range(len(x)):
                w.writerow([key[0], key[1], int(x[i]), dist[i], mu[i], h[i]])
    figure(by_samples, maps, methods, "samples", args.out / "rmse_samples.png")
    figure(by_distance, maps, methods, "distance", args.out / "rmse_distance.png")
    paths_figure(runs, protocol, maps, methods, 0, args.out / "paths_seed0.png")
    cpus = sorted({r.get("cpu", "?") for by_seed in runs.values() for r in by_seed.values()})
    report = ["# Peer comparison: tables", "",
              f"Runs of the common protocol from `{shown(args.results)}`; CPU: {', '.join(cpus)}.", "",
              f"## Final scores at {samples} samples (mean ± 95% interval over seeds)", "",
              *final_lines, "", "## Paired by seed: final RMSE against Pareto MCTS's", "",
              *paired_table(runs, maps, methods, samples), "",
              "## At the same distance driven (RMSE, mean ± 95% interval)", "",
              "Per map, the largest multiple of 50 units that every run of every method",
              "(the isolation runs' included) reaches.", "",
              *distance_table(runs, maps, methods, distances), "",
              "## Isolation runs in pmcts's loop (protocol amendment 8)", "",
              "Final scores:", "", *final_table(runs, maps, bases + variants, samples)[0], "",
              "Paired by seed against the same planner with the defaults:", "",
              *paired_table(runs, maps, variants, samples, variant_of), "",
              "Against PyPolo's AK robot, paired by seed:", "",
              *paired_table(runs, maps, variants, samples, lambda _: AK), "",
              "At the same distance driven (as above):", "",
              *distance_table(runs, maps, bases + variants + [AK], distances), "",
              "## Planning time (the timing pass)", "", *timing_section(args.timing), "",
              "## Cross-fitting: each method's samples under each model (RMSE, seeds in brackets)", "",
              *crossfit_table(args.results, maps), "",
              "PyPolo's AK model on other methods' samples against PyPolo's AK robot, paired by seed:",
              "", *crossfit_paired(args.results, runs, maps, samples), "", "## SGP-Tools under its own protocol", "",
              "At GreedySGP's waypoint counts (RMSE in grey levels, repeats in brackets):", "",
              *published_compact(args.results), "", "Every waypoint count:", "",
              *published_sgptools(args.results), ""]
    (args.out / "report.md").write_text("\n".join(report))
    print(f"wrote {args.out}/report.md, final.csv, curves.csv, rmse_samples.png, rmse_distance.png, "
          "paths_seed0.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
