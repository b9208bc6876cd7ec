"""The work-precision figure and the settings table, from ``work_precision.json``.

Read by ``figures/work_precision.py`` (which measures); kept apart so that the
measuring script stays one idea long.  ``plot`` draws error against median wall
time and against right-hand-side calls; ``table`` picks, per observable and
target, the cheapest setting whose family meets the target at it and at every
more accurate setting.
"""

from __future__ import annotations

import statistics
from pathlib import Path

__all__ = ["plot", "table", "cheapest", "TARGETS"]


#: (study, panel key, error field, title)
PANELS = (
    ("a", "a", "err_growth_rate", "(a) growth rate Re s of one mode"),
    ("a", "a", "err_frequency", "(a) frequency Im s of one mode"),
    ("b", "time", "err_eps", "(b) ε at 10 T, temporal (fixed n)"),
    ("b", "space", "err_eps", "(b) ε at 10 T, spatial (n sweep)"),
    ("c", "c", "err_period", "(c) period, saturated (60 T)"),
    ("c", "c", "err_net_flux", "(c) net flux, saturated"),
    ("c", "c", "err_osc_flux", "(c) oscillating flux, saturated"),
    ("c", "c", "err_max_abs_eps", "(c) max|ε|, saturated"),
)
COLOURS = {"spectral": "C0", "fd-periodic": "C1", "fd-closed": "C2", "fd-flow": "C3"}
STYLES = {
    "dopri5 rtol": ("o", "-"),
    "bs32 rtol": ("s", "--"),
    "dopri5 dt": ("^", ":"),
    "bs32 dt": ("v", ":"),
    "n sweep": ("D", "-."),
}
#: errors at or below this are drawn on it (the log axes hold no zero)
FLOOR = 1e-13


def _records(data: dict, study: str, key: str) -> list[dict]:
    recs = (data.get(study) or {}).get("records", [])
    if key == "time":
        return [r for r in recs if r["family"] != "n sweep"]
    if key == "space":
        return [r for r in recs if r["family"] == "n sweep"]
    return recs


def plot(data: dict, out: Path) -> list[Path]:
    """Error against median wall time and against RHS calls, one pair of panels per error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    from stability.figure_io import save_png_and_pdf

    fig, axes = plt.subplots(4, 4, figsize=(19, 16), constrained_layout=True)
    for i, (study, key, field_, title) in enumerate(PANELS):
        recs = [r for r in _records(data, study, key) if r.get(field_) is not None]
        second = ("n", "grid points n") if key == "space" else ("nfev", "RHS calls")
        for j, (xkey, xlabel) in enumerate((("wall_s", "median wall [s]"), second)):
            ax = axes[i // 2, 2 * (i % 2) + j]
            groups: dict[tuple[str, str], list[dict]] = {}
            for r in recs:
                groups.setdefault((r["solver"], r["family"]), []).append(r)
            for (solver, family), rs in groups.items():
                rs = sorted(rs, key=lambda r: r[xkey])
                marker, ls = STYLES[family]
                ax.loglog(
                    [r[xkey] for r in rs],
                    [max(r[field_], FLOOR) for r in rs],
                    marker=marker,
                    ls=ls,
                    ms=4,
                    lw=1,
                    color=COLOURS[solver],
                    label=f"{solver}, {family}",
                )
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xlabel(xlabel)
            ax.set_ylabel("relative error")
            ax.set_title(title, fontsize=9)
            ax.grid(True, which="major", alpha=0.3)
            if not recs:
                ax.text(0.5, 0.5, "not run", ha="center", va="center", transform=ax.transAxes)
            elif i == 0 and j == 0 or (i == 2 and j == 0):
                ax.legend(fontsize=6, ncol=2)
    first = next((data[k] for k in "abc" if k in data), {})
    m = first.get("machine_start", {})
    fig.suptitle(
        f"Work-precision, commit {first.get('simulate_commit', {}).get('commit')} of simulate/, "
        f"{m.get('cpu')} ({m.get('nproc')} cores, load {m.get('loadavg')}), "
        f"{data['protocol']['repeat']} repeats; errors below {FLOOR:g} drawn at it",
        fontsize=10,
    )
    return save_png_and_pdf(fig, out.with_suffix(".png"), dpi=110)


TARGETS = (1e-2, 1e-3, 1e-4)
#: (study, key, error field, label) rows of the table
ROWS = (
    ("a", "a", "err_growth_rate", "growth rate"),
    ("a", "a", "err_frequency", "frequency"),
    ("b", "time", "err_eps", "ε(10 T), time only"),
    ("c", "c", "err_period", "period"),
    ("c", "c", "err_net_flux", "net flux"),
    ("c", "c", "err_osc_flux", "osc. flux"),
    ("c", "c", "err_max_abs_eps", "max|ε|"),
    ("c", "c", "err_wave_size", "wave size"),
)


def _describe(r: dict) -> str:
    step = f"dt=T/{round(98.83675 / r['dt'])}" if r.get("dt") else f"rtol={r['rtol']:.0e}"
    return f"{r['stepper']} n={r['n']} {step}: {r['wall_s']:.2g} s, {r['nfev']} RHS"


def _estimated_costs(recs: list[dict]) -> dict[int, float]:
    """Per record (by id): RHS calls x the median wall per call of its solver and n.

    The single wall times of a shared machine scatter by tens of percent; the per-call
    cost pooled over every run of a (solver, n) is steadier, so it ranks settings.
    """
    per_call: dict[tuple[str, int], list[float]] = {}
    for r in recs:
        if r.get("nfev"):
            per_call.setdefault((r["solver"], r["n"]), []).append(r["wall_s"] / r["nfev"])
    med = {k: statistics.median(v) for k, v in per_call.items()}
    return {id(r): r["nfev"] * med[(r["solver"], r["n"])] for r in recs if r.get("nfev")}


def _accuracy_rank(r: dict) -> float:
    """Larger is more accurate within a family: tighter rtol, smaller dt, more points."""
    if r["family"] == "n sweep":
        return r["n"]
    return 1 / r["dt"] if r.get("dt") else 1 / r["rtol"]


def cheapest(recs: list[dict], field_: str, target: float) -> dict | None:
    """The record of least estimated cost (:func:`_estimated_costs`) that meets ``target``
    robustly: it and
    every more accurate setting of its family (same solver) have an error at most
    ``target`` (an error that dips below the target by cancellation does not count)."""
    ok = []
    for r in recs:
        if r.get(field_) is None:
            continue
        family = [
            q
            for q in recs
            if q["solver"] == r["solver"]
            and q["family"] == r["family"]
            and _accuracy_rank(q) >= _accuracy_rank(r)
        ]
        if all(q.get(field_) is not None and q[field_] <= target for q in family):
            ok.append(r)
    cost = _estimated_costs(recs)
    return min(ok, key=lambda r: cost[id(r)]) if ok else None


def table(data: dict) -> str:
    """Markdown: the cheapest measured setting for each error target, per solver."""
    head = "| observable | solver | " + " | ".join(f"≤ {t:g}" for t in TARGETS) + " |"
    lines = [head, "|" + "---|" * (2 + len(TARGETS))]
    for study, key, field_, label in ROWS:
        recs = _records(data, study, key)
        for solver in COLOURS:
            rs = [r for r in recs if r["solver"] == solver]
            if not rs:
                continue
            cells = [cheapest(rs, field_, t) for t in TARGETS]
            text = [_describe(c) if c else "not reached" for c in cells]
            lines.append(f"| {label} | {solver} | " + " | ".join(text) + " |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- driver
