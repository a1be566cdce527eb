"""The node's health on ``/diagnostics``: what a nav2 stack reads to know whether the
localizer is sure.

Pure Python, no ROS import: :func:`health` turns the filter's state into levels, a message and
key/value pairs; the node wraps them in a ``diagnostic_msgs/DiagnosticStatus`` (level values
are diagnostic_msgs's: OK 0, WARN 1, ERROR 2, STALE 3).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["AMBIGUOUS_LEAD", "ERROR", "OK", "STALE", "WARN", "Health", "health", "is_ambiguous"]

OK, WARN, ERROR, STALE = 0, 1, 2, 3

#: The least share of the weight the leading hypothesis holds for the estimate not to be
#: ambiguous: below it, some other place holds a fifth of the belief or more.
AMBIGUOUS_LEAD = 0.8

#: Scans arriving but none used for this long [s], while active with a pose: an error.
STUCK_AFTER = 5.0


def is_ambiguous(est: Any) -> bool:
    """Whether the estimate has several hypotheses, none leading: at least two distinct
    hypotheses (``est.hypotheses``: places more than 1 m apart) each hold ``1 -``
    :data:`AMBIGUOUS_LEAD` of the weight or more. Clusters side by side are one hypothesis. An
    estimate without the list (a stand-in) is read by its clusters: several, the heaviest
    holding less than :data:`AMBIGUOUS_LEAD`.
    """
    hypotheses = getattr(est, "hypotheses", None)
    if hypotheses is not None:
        return sum(float(h.weight) >= 1.0 - AMBIGUOUS_LEAD for h in hypotheses) > 1
    return int(est.n_clusters) > 1 and float(est.cluster_weight) < AMBIGUOUS_LEAD


@dataclass
class Health:
    """One diagnostic status: ``level`` (:data:`OK` … :data:`STALE`), a one-line ``message``,
    and ``values`` (key → text) in a fixed order."""

    level: int
    message: str
    values: list[tuple[str, str]] = field(default_factory=list)


def health(
    *,
    active: bool,
    has_map: bool,
    pose_known: bool,
    est: Any | None,
    update_ms: list[float],
    scans_received: int,
    scans_used: int,
    since_used: float | None,
    fit_threshold: float,
    lasers: dict[str, int] | None = None,
    clouds_sent: int = 0,
    building: float | None = None,
) -> Health:
    """The node's health.

    ``est``: the last estimate (``None`` before the first after a pose was set or reset:
    then at most a warning, nothing has confirmed the pose yet); ``update_ms``: recent filter
    update times [ms]; ``scans_received``, ``scans_used``: counts since activation;
    ``since_used``: seconds since a scan was last used (``None``: never); ``fit_threshold``:
    the filter's ``recovery_fit_threshold`` (a fit below it is a warning; 0: never);
    ``lasers``: the filter updates each laser (scan frame) made since activation;
    ``clouds_sent``: the ``particle_cloud`` messages sent since then (only while subscribed);
    ``building``: seconds since the filter for a new map (or new parameters) began to be built,
    ``None`` when no build runs. While one runs, scans wait: a warning that says so, not the
    error of scans arriving unused.
    """
    values: list[tuple[str, str]] = []
    converged = bool(est.converged) if est is not None else False
    ambiguous = is_ambiguous(est) if est is not None else False
    fit = float(est.fit) if est is not None else float("nan")
    values.append(("converged", str(converged).lower()))
    values.append(("ambiguous", str(ambiguous).lower()))
    values.append(("fit", f"{fit:.3f}"))
    values.append(("particles", str(int(est.n_particles)) if est is not None else "0"))
    values.append(("clusters", str(int(est.n_clusters)) if est is not None else "0"))
    ms = sorted(update_ms)
    median = ms[len(ms) // 2] if ms else float("nan")
    values.append(("update time [ms]", f"{median:.2f}"))
    values.append(("update time max [ms]", f"{ms[-1]:.2f}" if ms else "nan"))
    values.append(("scans received", str(scans_received)))
    values.append(("scans used", str(scans_used)))
    values.append(
        ("since last scan used [s]", f"{since_used:.1f}" if since_used is not None else "never")
    )
    values.append(("lasers", ", ".join(f"{k}: {n}" for k, n in sorted((lasers or {}).items()))))
    values.append(("particle clouds sent", str(clouds_sent)))
    values.append(("building [s]", f"{building:.1f}" if building is not None else "no"))
    if not active:
        return Health(STALE, "inactive", values)
    if building is not None:
        return Health(WARN, f"building the filter's tables for the map ({building:.1f} s)", values)
    if not has_map:
        return Health(ERROR, "no map received", values)
    if not pose_known:
        return Health(WARN, "no pose: waiting for an initial pose or global localization", values)
    if scans_received and (since_used is None or since_used > STUCK_AFTER):
        what = "never" if since_used is None else f"for {since_used:.0f} s"
        return Health(ERROR, f"scans arrive but none was used {what}", values)
    if est is None:  # a pose was set (or reset), and no scan has weighed it yet
        return Health(WARN, "pose set, no scan used since", values)
    problems = []
    if not converged:
        problems.append("not converged")
    if ambiguous:
        problems.append("ambiguous: several hypotheses")
    if fit_threshold > 0 and fit < fit_threshold:
        problems.append(f"poor fit ({fit:.2f} < {fit_threshold:g})")
    if problems:
        return Health(WARN, "; ".join(problems), values)
    return Health(OK, "localized", values)
