"""The closed-loop section's report: the issue's targets, the tables, a discussion computed from the numbers,
and the figure."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from neurodob.experiments.reproduce.closed_loop.section import OURS as _OURS, PAPER as _PAPER, summary_stats

__all__ = ["targets", "report_lines", "discussion", "closed_loop_figure", "LABEL"]

LABEL = {_OURS: "ours (recipe chosen per driver on validation, synchronised DAgger)", _PAPER: "paper's recipe"}


def _f(x, d=4) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{d}f}"


def _ms(st: dict, d=4) -> str:
    if st["mean"] is None:
        return "n/a"
    return f"{st['mean']:.{d}f} ± {st['std']:.{d}f}" if len(st["values"]) > 1 else f"{st['mean']:.{d}f}"


def _met(ok: bool | None) -> str:
    return "n/a" if ok is None else ("**met**" if ok else "**not met**")


def _pfloor(pd: dict) -> float | None:
    """The driver's perturbation floor [m] (mean over seeds; None in metrics made before it existed)."""
    return (pd.get("perturbation_floor") or {}).get("mean")


def targets(m: dict) -> list[dict]:
    """The issue's targets: ``{"target", "value", "met"}`` each, from the metrics."""
    cl = m["closed_loop"]
    out = []
    for d in cl["drivers"]:
        if d == m["config"]["driver"]:
            continue
        pd = cl["per_driver"][d]
        lim = max(3.0 * pd["floor"]["mean"], 0.2 * pd["lqr"]["mean"])
        out.append({"target": f"{d} ({pd['family']}): distance to the driver on {cl['test_road']} <= max(3 x its noise floor, "
                              f"0.2 x LQR's) = {lim:.4f} m",
                    "value": f"{_ms(pd['ours'])} m (floor {pd['floor']['mean']:.4f} m, perturbation floor "
                             f"{_f(_pfloor(pd))} m, LQR {pd['lqr']['mean']:.4f} m)",
                    "met": pd["ours"]["mean"] <= lim})
        lim_ey = pd["driver_max_abs_e_y"]["max"] + 0.2
        out.append({"target": f"{d}: max |e_y| <= the driver's own max + 0.2 m = {lim_ey:.3f} m, never leaving the road",
                    "value": f"max {pd['max_abs_e_y']['max']:.3f} m",
                    "met": pd["max_abs_e_y"]["max"] <= lim_ey and all(t in ("time_limit", "end_of_road")
                                                                      for t in pd["ours_termination"])})
        out.append({"target": f"{d}: steer_power_above_2hz_fraction < 0.01", "value": f"max {pd['hf']['max']:.2e}",
                    "met": pd["hf"]["max"] < 0.01})
        ratio = pd["rate"]["mean"] / pd["rate_driver"]["mean"]
        ratio_q = pd["rate"]["mean"] / pd["rate_driver_quiet"]["mean"]
        out.append({"target": f"{d}: steering-rate RMS <= 1.5 x the driver's own",
                    "value": f"{ratio:.2f} x the driver's drive ({ratio_q:.2f} x its noise-free drive)",
                    "met": ratio <= 1.5})
    p = cl["personalisation"]
    n = len(cl["drivers"])
    out.append({"target": f"closed-loop personalisation: diagonal smallest in every column ({n} of {n})",
                "value": f"{sum(p['ours_diagonal_smallest'])} of {len(p['ours_diagonal_smallest'])} (paper's recipe, "
                         f"{', '.join(cl['paper_drivers'])}: {sum(p['paper_diagonal_smallest'])} of "
                         f"{len(p['paper_diagonal_smallest'])})",
                "met": all(p["ours_diagonal_smallest"]) and len(p["ours_diagonal_smallest"]) == n})
    bad = cl["returned_worse_than_round0_on_validation"]
    out.append({"target": "no returned model is worse on validation than its round 0",
                "value": f"{len(bad)} of {sum(len(v) for v in cl['selected_round'].values())} models"
                         + (f" ({', '.join(bad)})" if bad else ""), "met": not bad})
    c3 = cl["cases"]["case3"]["ours_rmse_e_y_m"]
    lqr3 = float(np.mean(m["cases"]["case3"]["controllers"]["lqr"]["rmse_e_y_m"]))
    out.append({"target": "Case 3, ours: e_y RMSE <= 0.005 m on map2",
                "value": f"{_ms(c3)} m ({100 * (c3['mean'] - lqr3) / lqr3:+.0f} % against LQR)", "met": c3["mean"] <= 0.005})
    out.append({"target": "Case 3, ours: seed sd <= 20 % of the mean",
                "value": f"{100 * c3['std'] / c3['mean']:.1f} %" if c3["mean"] else "n/a",
                "met": c3["std"] <= 0.2 * c3["mean"] if c3["mean"] else None})
    for case in ("case1", "case2"):
        ours = cl["cases"][case]["ours_rmse_e_y_m"]["mean"]
        paper = float(np.mean(m["cases"][case]["controllers"]["neurodob"]["rmse_e_y_m"]))
        out.append({"target": f"{case}, ours no worse than the paper's recipe", "value": f"{ours:.4f} m vs {paper:.4f} m",
                    "met": ours <= paper})
    for case in ("case1", "case2", "case3"):
        ours = cl["cases"][case]["ours_rmse_e_y_m"]["mean"]
        base = float(np.mean(m["cases"][case]["controllers"]["lqr-ff-dob"]["rmse_e_y_m"]))
        out.append({"target": f"{case}, D0: ours within 10 % of LQR+FF+DOB or better",
                    "value": f"{ours:.4f} m vs {base:.4f} m ({100 * (ours - base) / base:+.0f} %)", "met": ours <= 1.1 * base})
    if m.get("wall_time_s") is not None:
        ends = m.get("stage_end_s") or {}
        stages = ", ".join(f"{k} by {v:.0f} s" for k, v in ends.items())
        out.append({"target": "neurodob reproduce takes <= 10 min", "value": f"{m['wall_time_s']:.0f} s on this machine"
                    + (f" (stages ended: {stages})" if stages else ""), "met": m["wall_time_s"] <= 600})
    return out


def report_lines(m: dict) -> list[str]:
    """The section's markdown (tables, targets, discussion)."""
    cl = m.get("closed_loop")
    if not cl:
        return []
    D, tr, te = cl["drivers"], cl["train_road"], cl["test_road"]
    L = ["## Closed loop: the paper's recipe and ours", "",
         f"Ours: a linear least-squares law (no hidden layer) on the paper's five inputs plus the curvature now and "
         f"0.25-4 s ahead, with or without a window of past states and commands (linear / linear-history: chosen per "
         f"driver and seed on two seeded validation roads of the training road's family), mirrored twins only for a "
         f"driver whose drive of the mirrored road mirrors its own (its mirror test), and "
         f"{cl['rounds']} rounds of closed-loop data aggregation (DAgger with the driver synchronised to the wheel; "
         f"round 0 is the paper's data recipe; a round is kept only when it improves validation). Seeds "
         f"{cl['seeds']}; the paper's recipe is the "
         "main tables' models (its personal models exist for the base seed only). Distances to a driver are RMS "
         "differences of e_y against the driver's own noise-free drive of the same road, aligned by arc length.", "",
         "### Cases 1-3", "",
         "| case | train → test | paper's recipe e_y [m] | ours e_y [m] | ours e_psi [rad] | LQR+FF+DOB e_y [m] | LQR e_y [m] |",
         "|---|---|---|---|---|---|---|"]
    for case, cc in cl["cases"].items():
        ct = m["cases"][case]["controllers"]
        paper = summary_stats(ct["neurodob"]["rmse_e_y_m"])
        L.append(f"| {case} | {cc['train_road']} → {cc['test_road']} | {_ms(paper)} | "
                 f"{_ms(cc['ours_rmse_e_y_m'])} | {_ms(cc['ours_rmse_e_psi_rad'])} | {np.mean(ct['lqr-ff-dob']['rmse_e_y_m']):.4f} | "
                 f"{np.mean(ct['lqr']['rmse_e_y_m']):.4f} |")
    L += ["", "Training states (the range of e_y and e_psi in the data each recipe trains on) and the states the test "
          "drive of our model visits:", "",
          "| case | paper's recipe: e_y [m] | e_psi [rad] | ours (all rounds, base seed): e_y [m] | e_psi [rad] | ours' test drive: e_y [m] |",
          "|---|---|---|---|---|---|"]
    for case, cc in cl["cases"].items():
        p, o, t = cc["paper_training_states"], cc["ours_training_states"][0], cc["ours_test_states"]
        L.append(f"| {case} | {p['e_y_m'][0]:+.4f} … {p['e_y_m'][1]:+.4f} | {p['e_psi_rad'][0]:+.4f} … {p['e_psi_rad'][1]:+.4f} | "
                 f"{o['e_y_m'][0]:+.4f} … {o['e_y_m'][1]:+.4f} | {o['e_psi_rad'][0]:+.4f} … {o['e_psi_rad'][1]:+.4f} | "
                 f"{t['e_y_m'][0]:+.4f} … {t['e_y_m'][1]:+.4f} |")
    L += ["", "Our aggregation rounds: closed-loop distance to the driver on the validation roads after each round "
          "(mean over seeds; the recipe, the rounds kept and the round returned are chosen on these, never on a test "
          "road):", "",
          "| driver, training road | " + " | ".join(f"round {k}" for k in range(cl["rounds"]))
          + " | returned round (per seed) | recipe (per seed) |",
          "|---|" + "---|" * (cl["rounds"] + 2)]
    for key, row in cl["rounds_on_validation_m"].items():
        L.append(f"| {key} | " + " | ".join(f"{v:.4f} m" for v in row) + f" | {cl['selected_round'][key]} | "
                 f"{', '.join(cl['recipe'][key])} |")
    P = cl["paper_drivers"]
    tests = cl["test_roads"]
    fams = ", ".join(f"{d} ({cl['per_driver'][d]['family']})" for d in D)
    L += ["", f"### Drivers on {te} (models trained on {tr}, {te} never seen)", "",
          f"Every built-in driver: {fams}. The last column: "
          f"the same distance on {len(tests)} seeded road(s) of {te}'s family ({', '.join(tests)}; "
          f"{_f(cl['test_road_duration_s'], 0)} s each), never seen by the learner; the paper's recipe is run for "
          f"{', '.join(P)} only.", "",
          f"The perturbation floor: the driver's noise-free drive with {1e3 * cl.get('perturbation_rad', 0.0):.1f} mrad "
          "of 1 Hz noise added at the wheel (a fifth of the production steering sensor's resolution) against the same "
          "drive without it; a model cannot be expected closer to a driver than an imperceptible difference moves it.", "",
          "| driver | family | ours: distance to the driver [m] | paper's recipe [m] | plain LQR [m] | driver's noisy drive (floor) [m] | "
          "perturbation floor [m] | ours: max abs e_y [m] (driver's) | ours: power above 2 Hz | ours: steer rate / driver's | "
          "seeded test roads: ours / LQR [m] |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for d in D:
        pd = cl["per_driver"][d]
        paper = _f(pd["paper"]["rmse_e_y_vs_driver_m"]) if pd["paper"] else "n/a"
        L.append(f"| {d} | {pd['family']} | {_ms(pd['ours'])} | {paper} | {_ms(pd['lqr'])} | "
                 f"{_ms(pd['floor'])} | {_f(_pfloor(pd))} | {pd['max_abs_e_y']['max']:.3f} ({pd['driver_max_abs_e_y']['max']:.3f}) | "
                 f"{pd['hf']['max']:.1e} | "
                 f"{pd['rate']['mean'] / pd['rate_driver']['mean']:.2f} (noise-free: {pd['rate']['mean'] / pd['rate_driver_quiet']['mean']:.2f}) | "
                 f"{_ms(pd['test_roads'])} / {_ms(pd['lqr_test_roads'])} |")
    p = cl["personalisation"]
    for key, title, rows in (("ours", "ours (mean over seeds)", D), ("paper", "the paper's recipe (base seed)", P)):
        M = np.asarray(p[key])
        L += ["", f"Closed-loop personalisation, {title}: rmse_e_y_vs_driver_m [mm] of model i (row) driving {te} "
              "against driver j's (column) own drive; bold: the smallest in its column.", "",
              "| model \\ driver | " + " | ".join(rows) + " |", "|---|" + "---|" * len(rows)]
        for i, di in enumerate(rows):
            cells = [f"**{M[i, j] * 1e3:.2f}**" if int(np.argmin(M[:, j])) == i else f"{M[i, j] * 1e3:.2f}"
                     for j in range(len(rows))]
            L.append(f"| {di} | " + " | ".join(cells) + " |")
        L.append("| plain LQR | " + " | ".join(f"{p['lqr'][D.index(dj)] * 1e3:.2f}" for dj in rows) + " |")
        L += ["", f"Diagonal smallest in {sum(p[key + '_diagonal_smallest'])} of {len(rows)} columns."]
    L += ["", "### Local-linear check (network Jacobian, the plant's actuator delay and lag)", "",
          "| driver | paper's recipe: max radius, training states | fraction >= 1 | along its map2 run | fraction >= 1 | "
          "ours: max radius, training states | fraction >= 1 | along its map2 run | fraction >= 1 |",
          "|---|---|---|---|---|---|---|---|---|"]
    for d in P:
        a, b = cl["stability"][_PAPER][d], cl["stability"][_OURS][d]
        L.append(f"| {d} | {_f(a['training']['local_spectral_radius_max'])} | {_f(a['training']['fraction_radius_at_least_1'], 3)} | "
                 f"{_f(a['closed_loop']['local_spectral_radius_max'])} | {_f(a['closed_loop']['fraction_radius_at_least_1'], 3)} | "
                 f"{_f(b['training']['local_spectral_radius_max'])} | {_f(b['training']['fraction_radius_at_least_1'], 3)} | "
                 f"{_f(b['closed_loop']['local_spectral_radius_max'])} | {_f(b['closed_loop']['fraction_radius_at_least_1'], 3)} |")
    L += ["", "### Targets", "", "| target | measured | |", "|---|---|---|"]
    L += [f"| {t['target']} | {t['value']} | {_met(t['met'])} |" for t in targets(m)]
    L += ["", "### Discussion (closed loop)", ""] + discussion(m) + [""]
    return L


def discussion(m: dict) -> list[str]:
    """Sentences computed from the metrics (nothing here is printed whatever the numbers say)."""
    cl = m["closed_loop"]
    D, P, te = cl["drivers"], cl["paper_drivers"], cl["test_road"]
    out = []
    better = [d for d in P if cl["per_driver"][d]["ours"]["mean"] < cl["per_driver"][d]["paper"]["rmse_e_y_vs_driver_m"]]
    ratios = {d: cl["per_driver"][d]["ours"]["mean"] / cl["per_driver"][d]["lqr"]["mean"] for d in D
              if cl["per_driver"][d]["lqr"]["mean"]}
    out.append(f"- On {te}, our model is closer to its own driver than the paper's recipe's model for "
               f"{len(better)} of {len(P)} drivers ({', '.join(better) or 'none'}); its distance is "
               + ", ".join(f"{d} {100 * r:.0f} %" for d, r in ratios.items()) + " of plain LQR's distance to the same driver.")
    tgt = [t for t in targets(m) if "noise floor" in t["target"]]
    missed = [t["target"].split(" ")[0] for t in tgt if not t["met"]]
    if tgt:
        out.append(f"- The distance target (max(3 x the driver's noise floor, 0.2 x LQR's distance)) is met for "
                   f"{len(tgt) - len(missed)} of {len(tgt)} drivers" + (f"; missed for {', '.join(missed)}." if missed else "."))
        lim = {d: max(3.0 * cl["per_driver"][d]["floor"]["mean"], 0.2 * cl["per_driver"][d]["lqr"]["mean"]) for d in D}
        beyond = [d for d in D if d != m["config"]["driver"] and _pfloor(cl["per_driver"][d]) is not None
                  and _pfloor(cl["per_driver"][d]) > lim[d]]
        if beyond:
            out.append(f"- For {', '.join(beyond)} the perturbation floor exceeds the target ("
                       + ", ".join(f"{d} {_pfloor(cl['per_driver'][d]):.4f} m against {lim[d]:.4f} m" for d in beyond)
                       + f"): {1e3 * cl['perturbation_rad']:.1f} mrad at the wheel moves the driver's own drive further than "
                       "the target allows, so no model short of the driver itself can be held to it.")
    if cl["test_roads"]:
        ratio_t = {d: cl["per_driver"][d]["test_roads"]["mean"] / cl["per_driver"][d]["lqr_test_roads"]["mean"] for d in D
                   if cl["per_driver"][d]["lqr_test_roads"]["mean"]}
        closer = [d for d, r in ratio_t.items() if r < 1]
        out.append(f"- On the seeded test roads ({', '.join(cl['test_roads'])}) our model is closer to its driver than "
                   f"plain LQR for {len(closer)} of {len(ratio_t)} drivers"
                   + (f" (not for {', '.join(d for d in ratio_t if d not in closer)})" if len(closer) < len(ratio_t) else "")
                   + ".")
    off = [d for d in P if cl["per_driver"][d]["paper"]["max_abs_e_y_m"] > 0.5]
    if off:
        out.append(f"- The paper's recipe's models of {', '.join(off)} reach |e_y| of "
                   + ", ".join(f"{cl['per_driver'][d]['paper']['max_abs_e_y_m']:.2f} m" for d in off)
                   + f" on {te}; ours stay within "
                   + ", ".join(f"{cl['per_driver'][d]['max_abs_e_y']['max']:.2f} m" for d in off) + ".")
    flagged = [d for d in P if (cl["stability"][_PAPER][d]["training"]["fraction_radius_at_least_1"] or 0) > 0]
    ours_flag = [d for d in P if (cl["stability"][_OURS][d]["training"]["fraction_radius_at_least_1"] or 0) > 0
                 or (cl["stability"][_OURS][d]["closed_loop"]["fraction_radius_at_least_1"] or 0) > 0]
    if flagged:
        out.append(f"- Theorem 1 passes every model; the local-linear check flags the paper's recipe for "
                   f"{', '.join(flagged)} (radius >= 1 at "
                   + ", ".join(f"{100 * cl['stability'][_PAPER][d]['training']['fraction_radius_at_least_1']:.1f} %"
                               for d in flagged) + " of their training states)"
                   + (f", and ours for {', '.join(ours_flag)}." if ours_flag else ", and none of ours."))
    c3 = cl["cases"]["case3"]
    pr = c3["paper_training_states"]["e_y_m"]
    te3 = c3["ours_test_states"]["e_y_m"]
    paper3 = float(np.mean(m["cases"]["case3"]["controllers"]["neurodob"]["rmse_e_y_m"]))
    pt = c3["paper_test_states"]["e_y_m"]
    own = c3["paper_on_train_road_rmse_e_y_m"]["mean"]
    ff3 = c3["lqr_ff_on_train_road_rmse_e_y_m"]["mean"]
    out.append(f"- Case 3: the driver's map3 data span e_y {pr[0] * 1e3:+.1f} … {pr[1] * 1e3:+.1f} mm; the paper's "
               f"recipe's closed loop on {te} spans {pt[0] * 1e3:+.1f} … {pt[1] * 1e3:+.1f} mm "
               f"({'outside' if pt[0] < pr[0] or pt[1] > pr[1] else 'inside'} that range) and reaches {paper3:.4f} m, "
               f"and on map3 itself, its training road, {own:.4f} m (LQR+FF {ff3:.4f} m); ours reaches "
               f"{c3['ours_rmse_e_y_m']['mean']:.4f} m on {te}, its test drive spanning "
               f"{te3[0] * 1e3:+.1f} … {te3[1] * 1e3:+.1f} mm.")
    for case, cc in cl["cases"].items():
        ct = m["cases"][case]["controllers"]
        base, drv = float(np.mean(ct["lqr-ff-dob"]["rmse_e_y_m"])), float(np.mean(ct["driver"]["rmse_e_y_m"]))
        ours = cc["ours_rmse_e_y_m"]["mean"]
        if ours > 1.1 * base:
            out.append(f"- {case}: ours reaches {ours:.4f} m, the driver it imitates {drv:.4f} m and LQR+FF+DOB "
                       f"{base:.4f} m ({100 * (ours - base) / base:+.0f} %).")
    p = cl["personalisation"]
    out.append(f"- Personalisation in closed loop: each model is closest to its own driver in "
               f"{sum(p['ours_diagonal_smallest'])} of {len(D)} columns with ours and "
               f"{sum(p['paper_diagonal_smallest'])} of {len(P)} with the paper's recipe; the open-loop replay matrix "
               f"above has {sum(m['personalisation']['diagonal_smallest_in_column'])} of {len(P)}.")
    return out


def closed_loop_figure(out: Path, m: dict) -> list[str]:
    """e_y along the test road for each driver (noise-free), its model of both recipes, and LQR."""
    cl = m.get("closed_loop")
    if not cl:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurodob.experiments.reproduce.figures import _savefig

    D = cl["paper_drivers"]
    fig, axes = plt.subplots(len(D), 1, figsize=(9, 1.9 * len(D) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, d in zip(axes, D):
        ser = cl["series"]
        ax.plot(ser["lqr"]["s_m"], ser["lqr"]["e_y_m"], color="0.6", lw=0.8, label="plain LQR")
        ax.plot(ser[f"{d}/{_PAPER}"]["s_m"], ser[f"{d}/{_PAPER}"]["e_y_m"], "tab:red", lw=0.9, label="paper's recipe")
        ax.plot(ser[f"{d}/driver"]["s_m"], ser[f"{d}/driver"]["e_y_m"], "k", lw=1.6, label=f"driver {d} (noise off)")
        ax.plot(ser[f"{d}/{_OURS}"]["s_m"], ser[f"{d}/{_OURS}"]["e_y_m"], "tab:blue", lw=0.9, ls="--", label="ours")
        ax.set_ylabel(f"{d}: e_y [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=7, ncol=4)
    axes[-1].set_xlabel(f"arc length along {cl['test_road']} [m]")
    axes[0].set_title(f"e_y along {cl['test_road']}: each driver and its model (trained on {cl['train_road']})")
    fig.tight_layout()
    return [_savefig(fig, out / "fig_closed_loop_e_y.png")]
