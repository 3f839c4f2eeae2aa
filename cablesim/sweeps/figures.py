"""The sweep's summary figures: each metric against each varied key, the median over the seeds
(and over the other keys' values) with the spread from the smallest to the largest."""

from __future__ import annotations

from pathlib import Path

import numpy as np

MAX_METRICS = 6


def summary_figures(rows: list[dict], varied: list[str], metrics: list[str], out: Path) -> list[Path]:
    from cablesim.figures import plt, save

    ok = [r for r in rows if r["status"] == "ok"]
    metrics = [m for m in metrics if any(isinstance(r.get(m), int | float) for r in ok)][:MAX_METRICS]
    paths = []
    for key in varied:
        values = sorted({_number(r[key]) for r in rows if _number(r.get(key)) is not None})
        if not values or not metrics:
            continue
        fig, axes = plt.subplots(1, len(metrics), figsize=(4.0 * len(metrics), 3.6), constrained_layout=True)
        for ax, metric in zip(np.atleast_1d(axes), metrics, strict=True):
            med, low, high = [], [], []
            for v in values:
                ys = [
                    r[metric]
                    for r in ok
                    if _number(r.get(key)) == v and isinstance(r.get(metric), int | float)
                ]
                ys = [y for y in ys if y is not None and np.isfinite(y)]
                med.append(np.median(ys) if ys else np.nan)
                low.append(min(ys) if ys else np.nan)
                high.append(max(ys) if ys else np.nan)
            ax.fill_between(values, low, high, alpha=0.25, label="min..max")
            ax.plot(values, med, "o-", lw=1.5, label="median")
            failed = [v for v in values if not any(_number(r.get(key)) == v for r in ok)]
            if failed:
                ax.plot(
                    failed,
                    [np.nanmin(med) if np.isfinite(med).any() else 0] * len(failed),
                    "rx",
                    label="all failed",
                )
            ax.set_xlabel(key)
            ax.set_ylabel(metric)
            ax.grid(alpha=0.3)
        np.atleast_1d(axes)[0].legend(loc="best")
        fig.suptitle(f"sweep over {key}: {len(rows)} runs, {len(rows) - len(ok)} failed")
        paths.append(save(fig, out / f"summary_{key.replace('.', '_')}.png"))
    return paths


def _number(value):
    try:
        return float(value)
    except (TypeError, ValueError):
        return None
