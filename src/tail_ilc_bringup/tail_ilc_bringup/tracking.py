"""The tracking benchmark of the study: per evaluation set and policy, the median and
90th percentile of the peak error over the scanning windows of every axis of a task,
against the ILC re-learned on each task and against mass feedforward, whether the
default policy meets the targets (median within ``to_ilc`` x the re-learned ILC's and
below ``to_mass`` x mass feedforward's; the medians of its MA and MSD within
``litho_to_ilc`` x the ILC's), and the lithographer's view beside it: the medians of the
true position error (no sensor noise) and of its moving average (MA) and moving standard
deviation (MSD) over the exposure (slit / scan speed), of x and y, and of focus (z; rx,
ry) and the overlay's rotation rz. ROS-free: it works on what an evaluation measured."""
from __future__ import annotations

import numpy as np

TARGETS = {"to_ilc": 1.5, "to_mass": 0.01, "litho_to_ilc": 2.0}
LITHO = (("true", "true error [nm]"), ("ma", "MA [nm]"), ("msd", "MSD [nm]"),
         ("ma_z", "MA z [nm]"), ("msd_z", "MSD z [nm]"), ("ma_rxy", "MA rx, ry [nrad]"),
         ("msd_rxy", "MSD rx, ry [nrad]"), ("ma_rz", "MA rz [nrad]"),
         ("msd_rz", "MSD rz [nrad]"))


def set_stats(evaluation, default: str) -> dict:
    """{policies: {policy: {median_m, p90_m, n, to_ilc, to_mass, true_median_m, ...}},
    default: verdict}; each policy over the tasks it served (a whole-signal student
    serves only up to its trained length) and its ratios against the ILC's and mass
    feedforward's median over the same ones."""
    peaks = evaluation.peaks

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
        for key, _ in LITHO:
            table = evaluation.measure(key).get(policy, {})
            if table:
                rows[policy][f"{key}_median_m"] = float(np.median(list(table.values())))
    verdict = None
    if default in rows and rows[default]["to_ilc"] is not None:
        d, ilc = rows[default], rows.get("ilc", {})
        litho = {k: d[f"{k}_median_m"] / ilc[f"{k}_median_m"] for k in ("ma", "msd")
                 if ilc.get(f"{k}_median_m") and d.get(f"{k}_median_m") is not None}
        verdict = {"policy": default, "to_ilc": d["to_ilc"], "to_mass": d["to_mass"],
                   **{f"{k}_to_ilc": v for k, v in litho.items()},
                   "met": bool(d["to_ilc"] <= TARGETS["to_ilc"]
                               and d["to_mass"] is not None
                               and d["to_mass"] < TARGETS["to_mass"]
                               and all(v <= TARGETS["litho_to_ilc"] for v in litho.values()))}
    return {"policies": rows, "default": verdict}


def markdown(stats_by_set: dict[str, dict], titles: dict[str, str]) -> str:
    """One table per set, policies by median; the default marked."""
    lines = []
    for key, stats in stats_by_set.items():
        title = titles.get(key, key)
        verdict = stats["default"]
        n = max((r["n"] for r in stats["policies"].values()), default=0)
        litho = ", ".join(f"{k.upper()} {verdict[f'{k}_to_ilc']:.2f}x" for k in ("ma", "msd")
                          if verdict and f"{k}_to_ilc" in verdict)
        lines += [f"**{title}**, {n} tasks." + (
            f" Default `{verdict['policy']}`: {verdict['to_ilc']:.2f}x the re-learned ILC, "
            f"{verdict['to_mass']:.4f}x mass feedforward" + (f", {litho} the ILC's" if litho
                                                               else "") + ": target "
            f"{'met' if verdict['met'] else 'MISSED'} (<= {TARGETS['to_ilc']}x ILC, "
            f"< {TARGETS['to_mass']}x mass, MA and MSD <= {TARGETS['litho_to_ilc']}x ILC)"
            if verdict else ""), "",
            "| policy | median [nm] | p90 [nm] | / re-learned ILC | / mass feedforward | "
            + " | ".join(label for _, label in LITHO) + " | n |",
            "|---|---|---|---|---|" + "---|" * len(LITHO) + "---|"]
        rows = sorted(stats["policies"].items(), key=lambda kv: kv[1]["median_m"])
        for policy, r in rows:
            label = f"{policy} (default)" if verdict and policy == verdict["policy"] else policy
            label = "ilc (re-learned)" if policy == "ilc" else label
            litho = " | ".join(_nm(r.get(f"{k}_median_m")) for k, _ in LITHO)
            lines.append(f"| {label} | {r['median_m'] * 1e9:.3g} | {r['p90_m'] * 1e9:.3g} | "
                         f"{_ratio(r['to_ilc'])} | {_ratio(r['to_mass'])} | {litho} | "
                         f"{r['n']} |")
        lines.append("")
    return "\n".join(lines)


def _ratio(x: float | None) -> str:
    return f"{x:.3g}" if x is not None else ""


def _nm(x: float | None) -> str:
    return f"{x * 1e9:.3g}" if x is not None else ""


NAMES = {"ilc": "ILC re-learned on each", "mass": "mass feedforward",
         "mass+nn_ilc": "mass+nn_ilc (paper's NN-ILC)",
         "mass+tail_ilc": "mass+tail_ilc (paper's TAIL-ILC)"}


def policy_table(sets: dict[str, dict]) -> str:
    """The README's table of a study (``sets``: numbers.json's ``tracking``): every policy
    (rows, by median) on every set (columns), median / p90 of the peak error [nm], the
    default's ratios to the ILC and to mass feedforward, its MA and MSD to the ILC's; and
    below it one line of what that makes of the targets."""
    first = next(iter(sets.values()))
    policies = sorted({p for s in sets.values() for p in s["policies"]},
                      key=lambda p: first["policies"].get(p, {"median_m": 1.0})["median_m"])
    default = first["default"]["policy"]
    sizes = {k: max(r["n"] for r in s["policies"].values()) for k, s in sets.items()}
    head = "| policy | " + " | ".join(f"({chr(97 + i)}) {k} ({sizes[k]})"
                                     for i, k in enumerate(sets)) + " |"
    lines = [head, "|---|" + "---|" * len(sets)]
    for policy in ["ilc", *[p for p in policies if p != "ilc"]]:
        label = {**NAMES, default: f"**{default} (the default)**"}.get(policy, policy)
        cells = []
        for s in sets.values():
            r = s["policies"].get(policy)
            cell = f"{r['median_m'] * 1e9:.3g} / {r['p90_m'] * 1e9:.3g}" if r else ""
            cells.append(f"**{cell}**" if policy == default and cell else cell)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    verdicts = [s["default"] for s in sets.values()]
    lines.append("| default / ILC, default / mass | " + " | ".join(
        f"{v['to_ilc']:.2f}, {v['to_mass']:.4f}" for v in verdicts) + " |")
    lines.append("| default's MA / ILC's, MSD / ILC's | " + " | ".join(
        f"{v.get('ma_to_ilc', float('nan')):.2f}, {v.get('msd_to_ilc', float('nan')):.2f}"
        for v in verdicts) + " |")
    return "\n".join(lines) + "\n\n" + _verdict_line(verdicts) + "\n"


def _verdict_line(verdicts: list[dict]) -> str:
    """The default against the targets over every set, as ranges."""
    def span(key: str, digits: str) -> str:
        values = [v[key] for v in verdicts if v.get(key) is not None]
        lo, hi = min(values), max(values)
        return f"{lo:{digits}}" + (f"–{hi:{digits}}" if f"{hi:{digits}}" != f"{lo:{digits}}"
                                   else "")

    def met(key: str, limit: float, below: bool = False) -> str:
        ok = all((v[key] < limit) if below else (v[key] <= limit) for v in verdicts)
        return "met" if ok else "missed"
    litho = TARGETS["litho_to_ilc"]
    litho_met = all(v["ma_to_ilc"] <= litho and v["msd_to_ilc"] <= litho for v in verdicts)
    return (f"The default is {span('to_ilc', '.2g')}x the re-learned ILC (target "
            f"{TARGETS['to_ilc']}x: {met('to_ilc', TARGETS['to_ilc'])}) and "
            f"{span('to_mass', '.2g')}x mass feedforward (target below {TARGETS['to_mass']}x: "
            f"{met('to_mass', TARGETS['to_mass'], True)}); its MA is {span('ma_to_ilc', '.2g')}x "
            f"and its MSD {span('msd_to_ilc', '.2g')}x the ILC's (target {litho}x: "
            f"{'met' if litho_met else 'missed'}).")
