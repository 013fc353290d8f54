"""The sweep report: a sorted table (Markdown, CSV), ``results.json``, and one static HTML
page with the table and every figure embedded as base64 PNG (no server, no external files).
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from seqlpd.ablation.cache import StageCache, atomic_write_text
from seqlpd.ablation.runner import SweepOutcome, stage_keys
from seqlpd.ablation.sweep import Sweep

logger = logging.getLogger(__name__)

METRICS = (("max_f1", "max F1"), ("recall_at_100_precision", "R@100%P"),
           ("average_precision", "AP"), ("recall_at_1", "Recall@1"),
           ("recall_at_1pct", "Recall@1%"), ("pose.pose_precision", "pose precision"),
           ("pose.pose_recall", "pose recall"))
TIMES = (("describe_ms_per_frame", "describe ms/frame"), ("cluster_s", "cluster s"),
         ("match_ms_per_query", "match ms/query"))


def table_rows(sweep: Sweep, outcome: SweepOutcome) -> tuple[list[str], list[list[Any]]]:
    """Header and rows: dataset, varied axes, metrics, stage times, status; sorted by dataset,
    then max F1 (best first), failed runs last."""
    header = ["run", "dataset", *sweep.axis_names, *(t for _, t in METRICS),
              *(t for _, t in TIMES), "run s", "status"]
    by_name = {r.name: r for r in sweep.runs}
    rows: list[list[Any]] = []
    for rec in outcome.records:
        spec = by_name[rec["name"]]
        m, t = rec.get("metrics", {}), rec.get("times", {})
        status = rec["status"] + (" (resumed)" if rec.get("resumed") else "")
        if rec["status"] != "ok":
            status += f": {rec.get('error', '')}"
        rows.append([spec.name, spec.dataset, *(spec.axes[a] for a in sweep.axis_names),
                     *(metric(m, k) for k, _ in METRICS), *(t.get(k) for k, _ in TIMES),
                     rec.get("seconds"), status])
    f1 = header.index("max F1")
    rows.sort(key=lambda r: (r[1], r[-1].startswith("failed"),
                             -(r[f1] if isinstance(r[f1], (int, float)) else -1.0)))
    return header, rows


def metric(metrics: dict[str, Any], key: str) -> Any:
    """``metrics[key]``, where a dotted key reads a nested block (``pose.pose_precision``);
    None when absent (a run without a verifier has no pose metrics)."""
    value: Any = metrics
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.3f}"
    return str(v)


def markdown_table(header: list[str], rows: list[list[Any]]) -> str:
    """A GitHub Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(v).replace("|", "/") for v in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _png(fig: Any) -> str:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: PR curves drawn in colour and named in the legend; the rest are drawn thin and grey.
PR_HIGHLIGHT = 6


def pr_axes(dataset: str, recs: list[dict[str, Any]]) -> tuple[Any, Any] | None:
    """The PR figure of one dataset: the best ``PR_HIGHLIGHT`` runs by max F1 in colour,
    the rest grey, and the legend beside the axes (never on the curves)."""
    curves = []
    for rec in recs:
        folder = rec.get("folder")
        p = Path(folder) / "pr_curve.csv" if folder else None
        if p is not None and p.is_file():
            a = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
            if a.size:
                curves.append((float(rec["metrics"].get("max_f1", 0.0)), rec["label"], a))
    if not curves:
        return None
    curves.sort(key=lambda c: -c[0])
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9.0, 4.5))
    for _, _, a in curves[PR_HIGHLIGHT:]:
        ax.plot(a[:, 2], a[:, 1], lw=0.7, color="0.75", zorder=1)
    if len(curves) > PR_HIGHLIGHT:
        ax.plot([], [], lw=0.7, color="0.75", label=f"{len(curves) - PR_HIGHLIGHT} more runs")
    for f1, label, a in curves[:PR_HIGHLIGHT]:
        ax.plot(a[:, 2], a[:, 1], lw=1.6, zorder=2, label=f"{label} (F1 {f1:.2f})")
    ax.set(xlabel="recall", ylabel="precision", xlim=(0, 1.02), ylim=(0, 1.02),
           title=f"precision-recall: {dataset}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return fig, ax


def pr_figure(dataset: str, recs: list[dict[str, Any]]) -> str | None:
    """Every run's PR curve on one dataset, as an embedded PNG."""
    made = pr_axes(dataset, recs)
    return None if made is None else _png(made[0])


def difference_figure(dataset: str, items: list[tuple[str, np.ndarray]], max_size: int = 600
                      ) -> str:
    """The L2 difference matrix of each descriptor on one dataset, side by side."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(items), figsize=(4.2 * len(items), 4.0), squeeze=False)
    for ax, (label, d) in zip(axes[0], items, strict=True):
        step = max(1, int(np.ceil(len(d) / max_size)))
        x = d[::step].astype(np.float64)
        sq = (x * x).sum(1)
        dist = np.sqrt(np.maximum(sq[:, None] + sq[None] - 2 * x @ x.T, 0))
        im = ax.imshow(dist, cmap="viridis")
        ax.set_title(f"{label}", fontsize=9)
        ax.set_xlabel(f"frame (/{step})")
        fig.colorbar(im, ax=ax, fraction=0.046)
    fig.suptitle(f"difference matrices: {dataset}")
    fig.tight_layout()
    return _png(fig)


def cluster_figures(dataset: str, items: list[tuple[str, np.ndarray, Any, np.ndarray | None]],
                    max_points: int = 600) -> tuple[str, str | None]:
    """t-SNE of the descriptors coloured by cluster with super keyframes starred, and the
    trajectory coloured by cluster, one panel per (descriptor, clusterer)."""
    from sklearn.manifold import TSNE

    plt = _plt()
    n = len(items)
    f1, a1 = plt.subplots(1, n, figsize=(4.5 * n, 4.2), squeeze=False)
    has_xy = any(xy is not None for *_, xy in items)
    f2, a2 = plt.subplots(1, n, figsize=(4.5 * n, 4.2), squeeze=False) if has_xy else (None, None)
    for j, (label, d, clusters, xy) in enumerate(items):
        rng = np.random.default_rng(0)
        sk = np.asarray(clusters.super_keyframes, np.int64)
        rest = np.setdiff1d(np.arange(len(d)), sk)
        take = rest if len(rest) + len(sk) <= max_points else \
            np.sort(rng.choice(rest, max(max_points - len(sk), 1), replace=False))
        idx = np.concatenate([take, sk])
        # exact gradients: at a few hundred points they beat Barnes-Hut, whose OpenMP threads
        # stall on a shared machine
        emb = TSNE(n_components=2, init="pca", random_state=0, method="exact", max_iter=500,
                   perplexity=float(min(30, max(5, (len(idx) - 1) // 4)))).fit_transform(
            d[idx].astype(np.float64))
        lab = clusters.labels[idx]
        ax = a1[0, j]
        ax.scatter(emb[:, 0], emb[:, 1], c=lab, cmap="tab20", s=6)
        ax.scatter(emb[-len(sk):, 0], emb[-len(sk):, 1], c=clusters.labels[sk], cmap="tab20",
                   marker="*", s=140, edgecolors="black", linewidths=0.8,
                   label="super keyframes")
        ax.set_title(f"{label}: K={clusters.n_clusters}", fontsize=9)
        ax.legend(fontsize=7, loc="best")
        if a2 is not None and xy is not None:
            bx = a2[0, j]
            bx.scatter(xy[:, 0], xy[:, 1], c=clusters.labels, cmap="tab20", s=4)
            bx.scatter(xy[sk, 0], xy[sk, 1], c=clusters.labels[sk], cmap="tab20", marker="*",
                       s=120, edgecolors="black", linewidths=0.8)
            bx.set_aspect("equal")
            bx.set_title(f"{label}: trajectory by cluster", fontsize=9)
    f1.suptitle(f"t-SNE of descriptors, coloured by cluster: {dataset}")
    f1.tight_layout()
    out2 = None
    if f2 is not None:
        f2.suptitle(f"trajectory coloured by cluster: {dataset}")
        f2.tight_layout()
        out2 = _png(f2)
    return _png(f1), out2


def write_report(sweep: Sweep, outcome: SweepOutcome, out: Path, engine: str) -> dict[str, Path]:
    """Write table.md, table.csv, results.json and report.html under ``out``."""
    out = Path(out)
    header, rows = table_rows(sweep, outcome)
    md = markdown_table(header, rows)
    atomic_write_text(out / "table.md", md)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(["" if v is None else v for v in r] for r in rows)
    atomic_write_text(out / "table.csv", buf.getvalue())
    untrained = _untrained(sweep, outcome)
    results = {"sweep": sweep.name, "file": sweep.file, "engine": engine,
               "counters": outcome.counters, "seconds": outcome.seconds,
               "axes": sweep.axis_names, "datasets": sweep.datasets,
               "untrained_descriptors": untrained,
               "runs": [{k: v for k, v in rec.items() if k != "traceback"}
                        for rec in outcome.records]}
    atomic_write_text(out / "results.json", json.dumps(results, indent=2, default=float) + "\n")
    figures = _figures(sweep, outcome, StageCache(out / "cache"))
    page = _html(sweep, outcome, header, rows, figures, untrained, engine)
    atomic_write_text(out / "report.html", page)
    return {"html": out / "report.html", "markdown": out / "table.md", "csv": out / "table.csv",
            "json": out / "results.json"}


def _untrained(sweep: Sweep, outcome: SweepOutcome) -> list[str]:
    """Descriptors of this sweep that ran with an untrained network."""
    by_name = {r.name: r for r in sweep.runs}
    names = set()
    for rec in outcome.records:
        if rec.get("weights", {}).get("trained") is False:
            spec = by_name[rec["name"]]
            names.add(spec.axes.get("descriptor", spec.config["descriptor"]["type"]))
    return sorted(names)


def _figures(sweep: Sweep, outcome: SweepOutcome, cache: StageCache) -> list[tuple[str, str]]:
    figs: list[tuple[str, str]] = []
    recs = {r["name"]: r for r in outcome.records}
    for ds in sweep.datasets:
        runs = [r for r in sweep.runs if r.dataset == ds]
        ok = [dict(recs[r.name], label=r.name.split("__", 1)[-1]) for r in runs
              if recs[r.name]["status"] == "ok"]
        try:
            png = pr_figure(ds, ok)
            if png:
                figs.append((f"PR curves: {ds}", png))
            descs: dict[str, tuple[str, np.ndarray, np.ndarray | None]] = {}
            clus: dict[str, tuple[str, np.ndarray, Any, np.ndarray | None]] = {}
            for r in runs:
                dk, ck = stage_keys(r)
                got = cache.get("descriptors", dk)
                if got is None:
                    continue
                label = r.axes.get("descriptor", r.config["descriptor"]["type"])
                xy = got[0].get("xy")
                descs.setdefault(dk, (label, got[0]["descriptors"], xy))
                if ck and ck not in clus:
                    cg = cache.get_clusters(ck)
                    if cg is not None:
                        cname = r.axes.get("clusterer", r.config["clusterer"]["type"])
                        clabel = f"{label} / {cname}"
                        clus[ck] = (clabel, got[0]["descriptors"], cg[0], xy)
            if descs:
                figs.append((f"difference matrices: {ds}",
                             difference_figure(ds, [(lab, d) for lab, d, _ in descs.values()])))
            if clus:
                tsne, traj = cluster_figures(ds, list(clus.values()))
                figs.append((f"descriptor clusters (t-SNE): {ds}", tsne))
                if traj:
                    figs.append((f"trajectory by cluster: {ds}", traj))
        except Exception as exc:  # noqa: BLE001 - a figure must not lose the table
            logger.error("figures for %s failed: %s", ds, exc)
    return figs


_CSS = """body{font-family:system-ui,sans-serif;margin:2em;color:#222}
.scroll{overflow-x:auto;max-width:100%}
table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;padding:3px 6px}
th{background:#f0f0f0}tr.failed td{background:#fde8e8}.warn{background:#fff4d6;padding:.6em;
border:1px solid #e0b000}img{max-width:100%;border:1px solid #ddd;margin:.5em 0}"""

# Counts decoded images on load: a headless browser (and a person) can check the page is whole.
_CHECK = """<script>window.addEventListener('load',function(){var im=document.images,ok=0;
for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)ok++;}
document.body.setAttribute('data-images-total',im.length);
document.body.setAttribute('data-images-loaded',ok);
var d=document.documentElement;document.body.setAttribute('data-page-overflow',
Math.max(0,d.scrollWidth-d.clientWidth));});</script>"""


def _html(sweep: Sweep, outcome: SweepOutcome, header: list[str], rows: list[list[Any]],
          figures: list[tuple[str, str]], untrained: list[str], engine: str) -> str:
    e = html.escape
    c = outcome.counters
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(sweep.name)}</title>"
             f"<style>{_CSS}</style>{_CHECK}</head><body>",
             f"<h1>Ablation: {e(sweep.name)}</h1><p>{e(sweep.description)}</p>",
             f"<p>{c['runs']} runs ({c['runs_skipped']} resumed, {c['runs_executed']} executed) "
             f"on engine <b>{e(engine)}</b> in {outcome.seconds:.1f} s. Descriptor "
             f"extractions: <b>{c['descriptor_extractions']}</b> for "
             f"{c['descriptor_pairs']} (dataset, descriptor) pairs; clusterings: "
             f"{c['clusterings']} for {c['clustering_pairs']} pairs.</p>"]
    if untrained:
        parts.append(f"<p class='warn'>Untrained networks (no trained weights were found; their "
                     f"figures measure a random network): {e(', '.join(untrained))}</p>")
    parts.append("<div class='scroll'><table><tr>" + "".join(f"<th>{e(h)}</th>" for h in header)
                 + "</tr>")
    for r in rows:
        cls = " class='failed'" if str(r[-1]).startswith("failed") else ""
        parts.append(f"<tr{cls}>" + "".join(f"<td>{e(_fmt(v))}</td>" for v in r) + "</tr>")
    parts.append("</table></div>")
    for title, png in figures:
        parts.append(f"<h2>{e(title)}</h2><img alt='{e(title)}' "
                     f"src='data:image/png;base64,{png}'>")
    parts.append("</body></html>\n")
    return "\n".join(parts)
