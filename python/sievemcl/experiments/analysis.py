"""The sweep's numbers: seed means normalised by d = 0 (:func:`summarize`), the paper's
Table 1 (:func:`table1`) and its claims checked against them (:func:`claims`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sievemcl.experiments.spec import PaperSpec

__all__ = ["claims", "summarize", "table1"]


def _mean(rows: Sequence[dict[str, Any]], key: str) -> float:
    """Mean over rows, ignoring NaN (a run never localized has no tracked error)."""
    v = np.array([r[key] for r in rows], dtype=np.float64)
    v = v[~np.isnan(v)]
    return float(v.mean()) if v.size else float("nan")


def summarize(spec: PaperSpec, results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (group, path, variant): seed means and values normalised by d = 0 (Figs 5-10)."""
    out = []
    for group in spec.groups:
        for path in spec.paths:
            rows = [r for r in results if r["group"] == group and r["path"] == path]
            base = [r for r in rows if r["variant"] == "sieve" and r["d"] == 0.0]
            # Computation: ray casts; for a model that casts none (the likelihood field), its
            # beam·particle evaluations.
            comp = "rays_cast" if _mean(base, "rays_cast") > 0 else "beam_evaluations"
            b_te, b_re, b_rc, b_tt = (
                _mean(base, k)
                for k in ("trans_err_mean", "rot_err_mean", comp, "trans_err_tracked")
            )
            labels = [f"d={d:g}" for d in spec.d_values]
            if spec.distance_filter:
                labels.append("distance_filter")
            for label in labels:
                sel = [r for r in rows if r["label"] == label]
                te, re, rc = (_mean(sel, k) for k in ("trans_err_mean", "rot_err_mean", comp))
                out.append(
                    {
                        "group": group,
                        "path": path,
                        "label": label,
                        "variant": sel[0]["variant"],
                        "d": sel[0]["d"],
                        "seeds": len(sel),
                        "trans_err_mean": te,
                        "rot_err_mean": re,
                        "rays_cast": _mean(sel, "rays_cast"),
                        "beam_evaluations": _mean(sel, "beam_evaluations"),
                        "computation": comp,
                        "norm_trans_err": te / b_te,
                        "norm_rot_err": re / b_re,
                        "norm_computation": rc / b_rc,
                        "converged_frac": _mean(sel, "converged_frac"),
                        "lost_frac": _mean(sel, "lost_frac"),
                        "trans_err_tracked": _mean(sel, "trans_err_tracked"),
                        "rot_err_tracked": _mean(sel, "rot_err_tracked"),
                        "norm_trans_err_tracked": _mean(sel, "trans_err_tracked") / b_tt,
                    }
                )
    return out


def table1(spec: PaperSpec, summary: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Ray casts normalised to standard MCL, averaged over groups and paths (paper Table 1)."""
    prop = f"d={spec.proposed_d:g}"

    def norm(label: str) -> float:
        v = [s["norm_computation"] for s in summary if s["label"] == label]
        return float(np.mean(v)) if v else float("nan")

    return {"standard": 1.0, "distance_filter": norm("distance_filter"), "proposed": norm(prop)}


def claims(spec: PaperSpec, summary: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The paper's claims (NOTES.md §5), each checked against this sweep's numbers."""
    prop = f"d={spec.proposed_d:g}"
    cells = [(g, p) for g in spec.groups for p in spec.paths]

    def get(g: str, p: str, label: str, key: str) -> float:
        for s in summary:
            if s["group"] == g and s["path"] == p and s["label"] == label:
                return float(s[key])
        return float("nan")

    out = []
    below = [get(g, p, prop, "norm_trans_err") for g, p in cells]
    out.append(
        {
            "claim": f"translation error at d = {spec.proposed_d:g} is below standard MCL's",
            "holds": sum(v < 1.0 for v in below),
            "of": len(cells),
            "detail": ", ".join(
                f"{g}/{p}: {v:.2f}" for (g, p), v in zip(cells, below, strict=True)
            ),
        }
    )
    tracked = [get(g, p, prop, "norm_trans_err_tracked") for g, p in cells]
    out.append(
        {
            "claim": f"on localized scans only, the translation error at d = {spec.proposed_d:g} "
            "is below standard MCL's",
            "holds": sum(v < 1.0 for v in tracked),
            "of": len(cells),
            "detail": ", ".join(
                f"{g}/{p}: {v:.2f}" for (g, p), v in zip(cells, tracked, strict=True)
            ),
        }
    )
    positive = [d for d in spec.d_values if 0.0 < d <= 1.0]
    best = []
    for g, p in cells:
        errs = {d: get(g, p, f"d={d:g}", "norm_trans_err") for d in spec.d_values}
        best.append(min(errs, key=lambda d: errs[d]))
    out.append(
        {
            "claim": "the lowest translation error is reached at some 0 < d <= 1 m",
            "holds": sum(b in positive for b in best),
            "of": len(cells),
            "detail": ", ".join(
                f"{g}/{p}: best d = {b:g}" for (g, p), b in zip(cells, best, strict=True)
            ),
        }
    )
    comp = [get(g, p, prop, "norm_computation") for g, p in cells]
    out.append(
        {
            "claim": f"computation at d = {spec.proposed_d:g} is at most half of standard MCL's",
            "holds": sum(v <= 0.5 for v in comp),
            "of": len(cells),
            "detail": ", ".join(f"{g}/{p}: {v:.3f}" for (g, p), v in zip(cells, comp, strict=True)),
        }
    )
    if spec.distance_filter:
        wins, detail = 0, []
        for g in spec.groups:
            te = {
                lab: float(np.mean([get(g, p, lab, "trans_err_mean") for p in spec.paths]))
                for lab in ("d=0", "distance_filter", prop)
            }
            ok = te[prop] < te["d=0"] and te[prop] < te["distance_filter"]
            wins += ok
            detail.append(
                f"{g}: proposed {te[prop]:.3f} m, standard {te['d=0']:.3f} m, "
                f"distance filter {te['distance_filter']:.3f} m"
            )
        out.append(
            {
                "claim": "the proposed model has a lower trajectory error than standard MCL and "
                "the distance filter",
                "holds": wins,
                "of": len(spec.groups),
                "detail": "; ".join(detail),
            }
        )
    return out
