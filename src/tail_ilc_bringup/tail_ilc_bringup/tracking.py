"""The tracking benchmark of the study: per evaluation set and policy, the median and
90th percentile of the peak error in the scanning window, against the ILC re-learned on
each trajectory and against mass feedforward, and whether the default policy meets the
targets (median within ``to_ilc`` x the re-learned ILC's and below ``to_mass`` x mass
feedforward's). ROS-free: it works on the peaks an evaluation measured."""
from __future__ import annotations

import numpy as np

SETS = {  # key: (title, what it is)
    "test": ("(a) test set", "the class's unseen test trajectories, x"),
    "random": ("(b) off the grid", "drawn at random inside the class bounds, x"),
    "durations": ("(c) other durations", "drawn inside the bounds, other trial lengths, x"),
    "test-y": ("(d) y axis", "the test trajectories on the y axis"),
}
TARGETS = {"to_ilc": 1.5, "to_mass": 0.01}


def set_stats(peaks: dict[str, dict[str, float]], default: str) -> dict:
    """{policy: {median_m, p90_m, n, to_ilc, to_mass}}, each policy over the trajectories
    it served (a whole-signal student serves only up to its trained length) and its
    ratios against the ILC's and mass feedforward's median over the same ones; the
    default's verdict."""
    def median(policy: str, ids: list[str]) -> float | None:
        if policy not in peaks or not all(i in peaks[policy] for i in ids):
            return None
        return float(np.median([peaks[policy][i] for i in ids]))

    rows = {}
    for policy, by_id in peaks.items():
        ids = sorted(by_id)
        values = np.array([by_id[i] for i in ids])
        ilc, mass = median("ilc", ids), median("mass", ids)
        m = float(np.median(values))
        rows[policy] = {"median_m": m, "p90_m": float(np.percentile(values, 90)),
                        "n": len(ids), "to_ilc": m / ilc if ilc else None,
                        "to_mass": m / mass if mass else None}
    verdict = None
    if default in rows and rows[default]["to_ilc"] is not None:
        d = rows[default]
        verdict = {"policy": default, "to_ilc": d["to_ilc"], "to_mass": d["to_mass"],
                   "met": bool(d["to_ilc"] <= TARGETS["to_ilc"]
                               and d["to_mass"] < TARGETS["to_mass"])}
    return {"policies": rows, "default": verdict}


def markdown(stats_by_set: dict[str, dict]) -> str:
    """One table per set, policies by median; the default marked."""
    lines = []
    for key, stats in stats_by_set.items():
        title, what = SETS.get(key, (key, ""))
        verdict = stats["default"]
        n = max((r["n"] for r in stats["policies"].values()), default=0)
        lines += [f"**{title}**: {what}, {n} trajectories." + (
            f" Default `{verdict['policy']}`: {verdict['to_ilc']:.2f}x the re-learned ILC, "
            f"{verdict['to_mass']:.4f}x mass feedforward: target "
            f"{'met' if verdict['met'] else 'MISSED'} (<= {TARGETS['to_ilc']}x ILC, "
            f"< {TARGETS['to_mass']}x mass)" if verdict else ""), "",
            "| policy | median [nm] | p90 [nm] | / re-learned ILC | / mass feedforward | n |",
            "|---|---|---|---|---|---|"]
        rows = sorted(stats["policies"].items(), key=lambda kv: kv[1]["median_m"])
        for policy, r in rows:
            label = f"{policy} (default)" if verdict and policy == verdict["policy"] else policy
            label = "ilc (re-learned)" if policy == "ilc" else label
            lines.append(f"| {label} | {r['median_m'] * 1e9:.3g} | {r['p90_m'] * 1e9:.3g} | "
                         f"{_ratio(r['to_ilc'])} | {_ratio(r['to_mass'])} | {r['n']} |")
        lines.append("")
    return "\n".join(lines)


def _ratio(x: float | None) -> str:
    return f"{x:.3g}" if x is not None else ""
