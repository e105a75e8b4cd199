"""Summaries of a sweep: grouped statistics, Markdown, JSON and a bar chart."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Sequence
from neurodob.experiments.sweep.config import SUMMARY_METRICS



def summarise(records: Sequence[dict], group_by: Sequence[str] = ("controller", "road"),
              metrics: Sequence[str] = SUMMARY_METRICS) -> dict:
    """Mean and sample standard deviation (0 for one run) of ``metrics`` per group of ``group_by``
    spec fields; also the count and how many runs ended early (not ``time_limit``/``end_of_road``)."""
    import numpy as np

    groups: dict = {}
    for r in records:
        key = tuple(r["spec"][g] for g in group_by)
        groups.setdefault(key, []).append(r)
    rows = []
    for key in sorted(groups, key=lambda k: tuple(str(x) for x in k)):
        rs = groups[key]
        row = {g: v for g, v in zip(group_by, key)}
        row["n"] = len(rs)
        row["ended_early"] = sum(1 for r in rs if r["metrics"].get("termination") not in ("time_limit", "end_of_road"))
        for m in metrics:
            vals = [r["metrics"][m] for r in rs if r["metrics"].get(m) is not None]
            if not vals:
                continue
            a = np.asarray(vals, float)
            row[m] = {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if len(a) > 1 else 0.0}
        rows.append(row)
    present = [m for m in metrics if any(m in row for row in rows)]
    return {"group_by": list(group_by), "metrics": present, "rows": rows, "n_runs": len(records)}


def format_summary(summ: dict) -> str:
    """The summary as a Markdown table (mean ± std)."""
    cols = summ["group_by"] + ["n", "ended_early"] + summ["metrics"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for row in summ["rows"]:
        cells = []
        for c in cols:
            v = row.get(c)
            if isinstance(v, dict):
                cells.append(f"{v['mean']:.4g} ± {v['std']:.2g}")
            elif v is None:
                cells.append("none (true state)" if c == "sensors" else "")
            else:
                cells.append(str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_summary(summ: dict, out_dir: str | os.PathLike, title: str = "sweep") -> dict:
    """Write ``summary.md``, ``summary.json`` and ``summary_rmse_e_y.png``; returns their paths."""
    from neurodob.io import atomic_write

    out = Path(out_dir)
    md = f"# {title}: {summ['n_runs']} runs\n\n{format_summary(summ)}\n"
    paths = {"md": atomic_write(out / "summary.md", lambda fh: fh.write(md.encode())),
             "json": atomic_write(out / "summary.json",
                                  lambda fh: fh.write(json.dumps(summ, indent=2, sort_keys=True).encode()))}
    if summ["rows"] and "rmse_e_y_m" in summ["metrics"]:
        paths["png"] = _plot(summ, out / "summary_rmse_e_y.png", title)
    return paths


def _plot(summ: dict, path: Path, title: str) -> Path:
    """Bar chart of mean e_y RMSE (with std) per first group key, bars per second (if any)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from neurodob.io import atomic_write

    gb = summ["group_by"]
    bar_key = gb[0]
    x_key = gb[1] if len(gb) > 1 else None
    # the sensor profile is never pooled: it joins the bar's label (controller / sensors)
    split = "sensors" if "sensors" in gb[2:] else None

    def bar_of(r) -> str:
        b = str(r[bar_key])
        return b if split is None else f"{b} / {r[split] or 'true state'}"

    rows = [r for r in summ["rows"] if "rmse_e_y_m" in r]
    xs = sorted({str(r[x_key]) for r in rows}) if x_key else [""]
    bars = sorted({bar_of(r) for r in rows})
    width = 0.8 / max(len(bars), 1)
    fig, ax = plt.subplots(figsize=(max(5.0, 1.2 * len(xs) * max(len(bars), 1) * 0.6 + 2), 4))
    for j, b in enumerate(bars):
        means, stds = [], []
        for x in xs:
            # further group keys (but the sensors) are pooled by averaging their means
            sel = [r for r in rows if bar_of(r) == b and (x_key is None or str(r[x_key]) == x)]
            means.append(np.mean([r["rmse_e_y_m"]["mean"] for r in sel]) if sel else np.nan)
            stds.append(np.mean([r["rmse_e_y_m"]["std"] for r in sel]) if sel else 0.0)
        pos = np.arange(len(xs)) + (j - (len(bars) - 1) / 2) * width
        ax.bar(pos, means, width, yerr=stds, capsize=3, label=b)
    ax.set_xticks(np.arange(len(xs)))
    ax.set_xticklabels(xs)
    ax.set_xlabel(x_key or "")
    ax.set_ylabel("RMSE of e_y [m]")
    ax.set_title(f"{title}: lateral error per {bar_key}" + (f" and {x_key}" if x_key else ""))
    ax.legend(title=bar_key if split is None else f"{bar_key} / sensors", fontsize="small")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110))
    plt.close(fig)
    return path
