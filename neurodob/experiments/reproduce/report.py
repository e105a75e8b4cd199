"""The reproduction's ``report.md``: tables beside the paper's, and a discussion computed from the metrics."""
from __future__ import annotations

import math

import numpy as np
from neurodob.experiments.reproduce.baselines import LABELS, report_lines
from neurodob.experiments.reproduce.closed_loop import report_lines as closed_loop_lines
from neurodob.experiments.reproduce.config import CONTROLLERS, CONTROLLER_LABELS, PAPER, diagonal_best, stats


def _ms(values, digits=4) -> str:
    s = stats(values)
    return f"{s['mean']:.{digits}f} ± {s['std']:.{digits}f}" if len(values) > 1 else f"{s['mean']:.{digits}f}"


def _change(new, old) -> float:
    return 100.0 * (new - old) / old if old else math.nan


def render_report(m: dict) -> str:
    c = m["config"]
    n = len(m["seeds"])
    L = ["# NeuroDOB reproduction report", "",
         f"Plant `{c['plant']}` (MuJoCo car, Magic Formula tyres, steering actuator with delay/lag/rate limit), "
         f"surrogate driver `{c['driver']}`, {n} seed(s) {m['seeds']}, "
         f"{'QUICK MODE (short runs, few epochs: numbers are not comparable with the paper) ' if c['quick'] else ''}"
         f"wall time {m['wall_time_s']:.0f} s. Values are RMSE, mean ± standard deviation over seeds.", "",
         (f"Sensing: every closed-loop run read the car through the sensor profile `{c['sensors']}` "
          "(neurodob.sensing: camera, IMU, speed and steering sensors with noise, latency and dropouts, and its "
          "estimator); the drivers perceive the road themselves; every error is measured on the true state; the "
          "local-linear checks use the true state."
          if c.get("sensors") else
          "Sensing: none -- every controller reads the exact state (the paper's setting; `--sensors` runs it "
          "through a sensor profile)."), ""]
    # the paper's tables
    L += ["## Tables I–IV: LQR against LQR+NeuroDOB", "",
          "| case | train → test | state | LQR | NeuroDOB | change | paper LQR | paper NeuroDOB | paper change |",
          "|---|---|---|---|---|---|---|---|---|"]
    for case, cm in m["cases"].items():
        ct = cm["controllers"]
        for key, unit, idx in (("rmse_e_y_m", "e_y [m]", 0), ("rmse_e_psi_rad", "e_psi [rad]", 1)):
            lq, nd = np.mean(ct["lqr"][key]), np.mean(ct["neurodob"][key])
            p_l, p_n = PAPER[case]["lqr"][idx], PAPER[case]["neurodob"][idx]
            L.append(f"| {case} | {cm['train_road']} → {cm['test_road']} | {unit} | {_ms(ct['lqr'][key])} | "
                     f"{_ms(ct['neurodob'][key])} | {_change(nd, lq):+.1f} % | {p_l} | {p_n} | {_change(p_n, p_l):+.1f} % |")
    # all controllers
    L += ["", "## All controllers (the baselines the paper leaves out)", "",
          "| case | controller | e_y [m] | e_psi [rad] | max abs e_y [m] | steering vs driver [rad] |", "|---|---|---|---|---|---|"]
    for case, cm in m["cases"].items():
        for name in CONTROLLERS:
            r = cm["controllers"][name]
            L.append(f"| {case} | {CONTROLLER_LABELS[name]} | {_ms(r['rmse_e_y_m'])} | {_ms(r['rmse_e_psi_rad'])} | "
                     f"{_ms(r['max_abs_e_y_m'])} | {_ms(r['rmse_steer_vs_driver_rad'], 5)} |")
    st = m["steering_experiment"]
    L += ["", "## Table V: steering experiment (shipped highway log)", "",
          f"NeuroDOB trained on the first {st['train_fraction']:.0%} of the log "
          f"(mean speed {st['mean_speed_mps'] * 3.6:.0f} km/h), evaluated open loop on the rest "
          f"({st['n_rows']} samples).", "",
          "| | LQR | NeuroDOB | change |", "|---|---|---|---|",
          f"| steering RMSE against the logged driver [rad] | {st['rmse_steer_lqr_rad']:.5f} | "
          f"{st['rmse_steer_neurodob_rad']:.5f} | {st['change_percent']:+.1f} % |",
          f"| paper (Kia Niro, unit not stated) | {PAPER['steering'][0]} | {PAPER['steering'][1]} | "
          f"{_change(PAPER['steering'][1], PAPER['steering'][0]):+.1f} % |"]
    p = m["personalisation"]
    L += ["", "## Personalisation", "",
          f"One NeuroDOB per driver profile, trained on that driver's drive of {p['train_road']}. Every driver "
          f"also drives {p['test_road']} (never seen in training); each model replays each driver's "
          f"{p['test_road']} drive open loop. Steering RMSE [mrad] of LQR+NeuroDOB model i (row) against "
          "driver j (column) on driver j's own states; bold: the best model for that driver. "
          "The diagonal should be the smallest in each column.", ""]
    L += _matrix_table(p["drivers"], p["rmse_steer_rad"], p["rmse_steer_lqr_rad"], "the paper's five inputs")
    if p.get("rmse_steer_rad_ablation"):
        L += [""] + _matrix_table(p["drivers"], p["rmse_steer_rad_ablation"], p["rmse_steer_lqr_rad"],
                                  "the paper's inputs plus " + ", ".join(p["ablation_features"]) +
                                  " (curvature 1 s ahead; an ablation beyond the paper)")
    L += [""]
    L += report_lines(m)  # the baselines' sections (reproduce/baselines.py)
    L += sensing_lines(m)  # the same under the compared sensor profile, side by side
    L += closed_loop_lines(m)  # the closed-loop section (reproduce/closed_loop/)
    L += ["## Discussion", ""] + discussion(m)
    L += ["", "## Figures", ""] + [f"![{f}]({f})" for f in m["figures"]]
    if m.get("video"):
        v = m["video"]["file"]
        L += ["", f"Video: [{v}]({v}) — LQR (left) against LQR+NeuroDOB (right) on map1, chase camera, live e_y."]
    elif m.get("video_error"):
        L += ["", f"Video not rendered: {m['video_error']}"]
    L += ["", "Every number above is in `metrics.json`; the data and models are under `data/` and `models/`.", ""]
    return "\n".join(L)


_ENDED_OK = ("time_limit", "end_of_road")


def sensing_lines(m: dict) -> list[str]:
    """The paper's cases, the many-roads statistics and the trade-off under the main setting and under the
    compared sensor profile, side by side, with sentences computed from both."""
    sc = m.get("sensing_comparison")
    if not sc:
        return []
    main = m["config"].get("sensors") or "ideal"
    name = sc["name"]
    L = [f"## Sensing: {main} and {name}, side by side", "",
         f"The paper's cases, the many-roads statistics and the trade-off, run again with every controller reading "
         f"the car through the sensor profile `{name}` (camera, IMU, speed and steering sensors with noise, latency and "
         f"dropouts, and its estimator); the paper's recipe is trained on the driver's drive as the car logs it "
         f"through them (measurements and estimates, never the truth); the driver perceives the road itself; every "
         f"error is measured on the true state. Our closed-loop learner runs under {main} only.", "",
         "### Cases 1-3: e_y RMSE [m] (mean over seeds; *n ended early*: runs that left the road)", "",
         f"| case | controller | {main} | {name} | change |", "|---|---|---|---|---|"]
    for case, cm in m["cases"].items():
        for ctrl, r in cm["controllers"].items():
            q = sc["cases"][case]["controllers"][ctrl]
            a, b = np.mean(r["rmse_e_y_m"]), np.mean(q["rmse_e_y_m"])
            early = sum(t not in _ENDED_OK for t in q["termination"])
            L.append(f"| {case} | {CONTROLLER_LABELS[ctrl]} | {a:.4f} | {b:.4f}"
                     + (f" (*{early} ended early*)" if early else "") + f" | {_change(b, a):+.0f} % |")
    mr, mr2 = m.get("many_roads"), sc.get("many_roads")
    if mr and mr2:
        fa, fb = mr["families"]["all"], mr2["families"]["all"]
        L += ["", f"### Many roads, all families ({fa['n_roads']} roads): e_y RMSE [mm], mean over roads", "",
              f"| controller | {main} | {name} | runs ended early ({main} / {name}) |", "|---|---|---|---|"]
        for g, row in fb["controllers"].items():
            a = fa["controllers"].get(g)
            L.append(f"| {LABELS.get(g, g)} | {a['mean_rmse_e_y_m'] * 1e3:.2f} | " if a else f"| {LABELS.get(g, g)} | — | ")
            L[-1] += (f"{row['mean_rmse_e_y_m'] * 1e3:.2f} | {a['ended_early'] if a else '—'} / {row['ended_early']} |")
    t, t2 = m.get("tradeoff"), sc.get("tradeoff")
    if t and t2:
        L += ["", f"### The trade-off on {t['road']}: e_y RMSE [mm] / steering-rate RMS [rad/s] along each LQR-weight curve", "",
              f"| controller | e_y,max [m] | {main} | {name} |", "|---|---|---|---|"]
        cell = lambda r: "*off road*" if r["termination"] not in _ENDED_OK else \
            f"{r['rmse_e_y_m'] * 1e3:.2f} / {r['rms_steer_rate_radps']:.3f}"  # noqa: E731
        for ra, rb in zip([r for r in t["rows"] if r["curve"]], [r for r in t2["rows"] if r["curve"]]):
            L.append(f"| {ra['label']} | {ra['e_y_max_m']:g} | {cell(ra)} | {cell(rb)} |")
    L += ["", f"### Discussion ({main} and {name})", ""] + sensing_discussion(m) + [""]
    return L


def sensing_discussion(m: dict) -> list[str]:
    """Sentences computed from both settings' numbers (nothing here is printed whatever they say)."""
    sc = m["sensing_comparison"]
    main, name = m["config"].get("sensors") or "ideal", sc["name"]
    out = []
    for case, cm in m["cases"].items():
        a = {k: np.mean(v["rmse_e_y_m"]) for k, v in cm["controllers"].items() if k != "driver"}
        b = {k: np.mean(v["rmse_e_y_m"]) for k, v in sc["cases"][case]["controllers"].items() if k != "driver"}
        ba, bb = min(a, key=a.get), min(b, key=b.get)
        nd = _change(b["neurodob"], b["lqr"])
        out.append(f"- {case}: the lowest e_y is {CONTROLLER_LABELS[ba]}'s under {main} ({a[ba]:.4f} m) and "
                   f"{CONTROLLER_LABELS[bb]}'s under {name} ({b[bb]:.4f} m); NeuroDOB against plain LQR: "
                   f"{_change(a['neurodob'], a['lqr']):+.0f} % under {main}, {nd:+.0f} % under {name}.")
    mr, mr2 = m.get("many_roads"), sc.get("many_roads")
    if mr and mr2:
        fa, fb = mr["families"]["all"]["controllers"], mr2["families"]["all"]["controllers"]
        common = [g for g in fb if g in fa]
        ra = sorted(common, key=lambda g: fa[g]["mean_rmse_e_y_m"])
        rb = sorted(common, key=lambda g: fb[g]["mean_rmse_e_y_m"])
        out.append(f"- Many roads: ranked by mean e_y, {main}: {', '.join(LABELS.get(g, g) for g in ra)}; {name}: "
                   f"{', '.join(LABELS.get(g, g) for g in rb)}"
                   + (" (the same order)." if ra == rb else " (the order changes)."))
        ended = [LABELS.get(g, g) for g in common if fb[g]["ended_early"] > fa[g]["ended_early"]]
        if ended:
            out.append(f"- Under {name} more runs end early (leave the road) for: {', '.join(ended)}.")
    return out


def _matrix_table(drivers, matrix, lqr_row, title) -> list[str]:
    M = np.asarray(matrix, float)
    L = [f"Inputs: {title}.", "", "| model \\ driver | " + " | ".join(drivers) + " |", "|---|" + "---|" * len(drivers)]
    for i, d in enumerate(drivers):
        cells = [f"**{M[i, j] * 1e3:.3f}**" if int(np.argmin(M[:, j])) == i else f"{M[i, j] * 1e3:.3f}"
                 for j in range(len(drivers))]
        L.append(f"| {d} | " + " | ".join(cells) + " |")
    L.append("| plain LQR | " + " | ".join(f"{v * 1e3:.3f}" for v in lqr_row) + " |")
    L += ["", f"Diagonal smallest in {sum(diagonal_best(M))} of {len(drivers)} columns."]
    return L


def discussion(m: dict) -> list[str]:
    """Short, number-driven comparison with the paper (what holds and what does not)."""
    out = []
    for case, cm in m["cases"].items():
        ct = cm["controllers"]
        lq = np.mean(ct["lqr"]["rmse_e_y_m"])
        nd = np.mean(ct["neurodob"]["rmse_e_y_m"])
        ff = np.mean(ct["lqr-ff"]["rmse_e_y_m"])
        dr = np.mean(ct["driver"]["rmse_e_y_m"])
        ep_l, ep_n = np.mean(ct["lqr"]["rmse_e_psi_rad"]), np.mean(ct["neurodob"]["rmse_e_psi_rad"])
        p = PAPER[case]
        out.append(
            f"- **{case}** ({cm['train_road']} → {cm['test_road']}): NeuroDOB changes e_y RMSE by "
            f"{_change(nd, lq):+.0f} % against plain LQR (paper {_change(p['neurodob'][0], p['lqr'][0]):+.0f} %) "
            f"and e_psi by {_change(ep_n, ep_l):+.0f} % (paper 0 %). Plain LQR with curvature feed-forward, "
            f"no learning at all, reaches e_y {ff:.4f} m ({_change(ff, lq):+.0f} %) against NeuroDOB's {nd:.4f} m; "
            f"the driver it imitates reaches {dr:.4f} m.")
    c1, c2, c3 = (np.mean(m["cases"][k]["controllers"]["neurodob"]["rmse_e_y_m"]) /
                  np.mean(m["cases"][k]["controllers"]["lqr"]["rmse_e_y_m"]) for k in ("case1", "case2", "case3"))
    f1, f2, f3 = (np.mean(m["cases"][k]["controllers"]["lqr-ff"]["rmse_e_y_m"]) /
                  np.mean(m["cases"][k]["controllers"]["lqr"]["rmse_e_y_m"]) for k in ("case1", "case2", "case3"))
    out.append(
        f"- Generalisation: the paper finds the gain largest on the training road (Case 1), smallest on the unseen "
        f"map2 (Case 2) and in between when trained on the similar map3 (Case 3). Here the NeuroDOB/LQR e_y ratios are "
        f"{c1:.2f}, {c2:.2f} and {c3:.2f}: " +
        ("the same ordering." if c1 <= c3 <= c2 else "not the paper's ordering.") +
        f" LQR+FF, with no learning, has ratios {f1:.2f}, {f2:.2f} and {f3:.2f}"
        + (", below NeuroDOB's in every case." if f1 < c1 and f2 < c2 and f3 < c3 else "."))
    spans = []
    for case, cm in m["cases"].items():
        v = [np.mean(r["rmse_e_psi_rad"]) for r in cm["controllers"].values()]
        spans.append(f"{case} {min(v):.4f}–{max(v):.4f} rad")
    e_ff = [np.mean(m["cases"][k]["controllers"]["lqr-ff"]["rmse_e_psi_rad"]) /
            np.mean(m["cases"][k]["controllers"]["lqr"]["rmse_e_psi_rad"]) for k in m["cases"]]
    n_ctrl = len(next(iter(m["cases"].values()))["controllers"])
    out.append(
        "- e_psi: in steady cornering the heading error equals the vehicle's sideslip "
        "(−l_r κ + l_f m V² κ/(2 C_αr L)), which no steering removes; across all "
        f"{n_ctrl} controllers its RMSE spans {', '.join(spans)} (the paper reports exactly 0 % change); "
        "LQR+FF's e_psi RMSE is " + ", ".join(f"{100 * r:.0f} %" for r in e_ff) + " of plain LQR's in the three cases.")
    st = m["steering_experiment"]
    out.append(
        f"- Steering experiment: {st['change_percent']:+.0f} % steering RMSE against the logged driver "
        f"(paper −68 %). Our log is synthetic (driver D1 in the simulator with sensor noise), so it shows the method "
        "working on a log with production-car sensor rates, not on a real car.")
    p = m["personalisation"]
    M = np.array(p["rmse_steer_rad"])
    text = (f"- Personalisation (which the paper claims but does not test across drivers): with the paper's "
            f"inputs the model trained on a driver is the best model for that driver in "
            f"{sum(p['diagonal_smallest_in_column'])} of {len(p['drivers'])} columns on a road none of them was "
            "trained on")
    if p.get("rmse_steer_rad_ablation"):
        text += (f"; adding {', '.join(p['ablation_features'])} makes it "
                 f"{sum(p['diagonal_smallest_in_column_ablation'])} of {len(p['drivers'])}")
    lqr_row = p["rmse_steer_lqr_rad"]
    worse = [d for i, d in enumerate(p["drivers"]) if any(M[i, j] > lqr_row[j] for j in range(len(p["drivers"])))]
    text += (f". Rows worse than plain LQR in some column: {', '.join(worse) or 'none'}"
             + (f" (row {p['drivers'][0]} reaches {M[0].max() * 1e3:.0f} mrad)" if p["drivers"][0] in worse else "")
             + ". This matrix replays each driver's own states; the closed-loop matrix of the section above lets "
               "each model drive.")
    out.append(text)
    return out
