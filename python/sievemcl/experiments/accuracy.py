"""The accuracy suite: sievemcl on real logs against their reference trajectories, one command
(``sievemcl accuracy SUITE.yaml``).

A suite file (YAML) lists the logs, each with its map, its reference and, where it has one, the
benchmark's relations file; the seeds; the configurations (named sets of ``--set``-style
overrides; ``default`` is no override); and the initialisation, global or from the known start
(the first valid reference pose, with ``sievemcl localize --pose``'s default spread)::

    name: real
    data_root: ../shared/data        # optional: relative to this file (see `data_root` below)
    seeds: [1, 2, 3]
    init: [global]                   # global and/or known
    configs:
      default: {}
      cell_centre: [likelihood_field_distance=cell_centre]   # or a mapping {key: value}
    amcl_peer: true                  # nav2_amcl's row per log, where the [bench] extra is;
                                     # or a mapping over NAV2_AMCL: {z_hit: 0.8, ...}
    quick_first: 600                 # --quick: seed 1 only, the first 600 scans of each log
    logs:
      - name: mit-csail
        log: slam2d/mit-csail/mit-csail.sort.bag
        map: slam2d/mit-csail/map.yaml
        reference:
          tum: slam2d/mit-csail/reference.tum
          valid: slam2d/mit-csail/reference_valid.txt
        relations: slam2d/mit-csail/mit-csail.relations
      - name: wean-robotdata1
        log: cmu_wean_hall/robotdata1.log.gz
        map: cmu_wean_hall/wean.dat.gz
        reference: {wean: cmu_wean_hall/reference/robotdata1.txt}

A log may set its own ``seeds``, ``init``, ``configs`` (a list of the suite's configuration
names), ``first`` (scans) and ``params`` (an amcl / nav2 parameter file under the data root).
A log without ``reference`` is run and timed, and not scored.

Each run is what ``sievemcl localize LOG --map MAP --seed S [--set ...]`` does (the same reader,
configuration and :func:`sievemcl.experiments.run_log`), on one thread (results are
bit-identical at any ``threads``; the suite runs several runs at once instead). It is scored by
:mod:`sievemcl.experiments.scoring`. Runs go to the local process pool or to Dask
(:func:`sievemcl.experiments.executors.run_calls`, as ``sievemcl reproduce``'s).

The amcl peer (:mod:`sievemcl.bench.peer`: PyPI ``amcl``, nav2_amcl's C core, GPLv3, the
``[bench]`` extra, never imported by the library itself) runs once per log where it is
installed: the beam model with nav2's default parameters (:data:`NAV2_AMCL`), from the known
start, an update on every scan (:data:`PEER_UPDATE_MIN`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from sievemcl.errors import ConfigError
from sievemcl.experiments import scoring

__all__ = [
    "KNOWN_START_STD",
    "NAV2_AMCL",
    "ROS1_AMCL_MIXTURE",
    "Run",
    "Suite",
    "load_suite",
    "run_one",
    "run_suite",
    "write_outputs",
]

#: The spread of the known start [m, rad]: ``sievemcl localize --pose``'s default ``--pose-std``.
KNOWN_START_STD = (0.5, 0.3)

#: nav2_amcl's default parameters (nav2_bringup's ``nav2_params.yaml``) that the peer uses: the
#: beam model's mixture, 60 beams and a fixed 500 particles (nav2's ``min_particles``; the peer
#: does not resize its set). The odometry noise is :class:`sievemcl.bench.peer.AmclPeer`'s, nav2's
#: 0.2 for each alpha.
NAV2_AMCL: dict[str, float] = dict(
    z_hit=0.5, z_short=0.05, z_max=0.05, z_rand=0.5, sigma_hit=0.2, lambda_short=0.1,
    max_beams=60, particles=500,
)  # fmt: skip

#: The mixture of ROS 1 amcl's defaults (and of ``sievemcl bench``'s peer), a suite's
#: ``amcl_peer: {z_hit: 0.8, z_short: 0.1, z_max: 0.05, z_rand: 0.05}``: with it the peer scored
#: 0.86–0.89 within 0.3 m / 0.1 rad on mit-csail (median 0.066–0.070 m, relations
#: 0.050 ± 0.045 m), issue 24's figures; with nav2's, 0.79–0.82 (0.078–0.084 m, 0.055 m).
ROS1_AMCL_MIXTURE = dict(z_hit=0.8, z_short=0.1, z_max=0.05, z_rand=0.05)

#: The peer's update gates [m], [rad]: it updates on every scan, as issue 24's amcl figures were
#: measured. nav2's own gates (0.25 m, 0.2 rad), with the estimate carried along by the odometry
#: between updates, scored 0.46 within 0.3 m / 0.1 rad on mit-csail's first 600 scans, against
#: 0.87 with an update on every scan.
PEER_UPDATE_MIN = (0.0, 0.0)

#: The scans of each log a ``--quick`` run keeps, unless the suite says ``quick_first``.
QUICK_FIRST = 600

INITS = ("global", "known")
PEER_LABEL = "amcl (nav2, beam)"


@dataclass(frozen=True)
class Run:
    """One run of the suite: picklable, so that it travels to a pool process or Dask worker.

    ``kind`` is ``"sievemcl"`` or ``"amcl"`` (the peer; its ``overrides`` are over
    :data:`NAV2_AMCL`). Paths are absolute.
    """

    log_name: str
    log: str
    map: str
    config: str
    overrides: tuple[tuple[str, Any], ...]
    seed: int
    init: str
    kind: str = "sievemcl"
    reference: tuple[tuple[str, str], ...] = ()
    relations: str | None = None
    first: int | None = None
    params: str | None = None

    @property
    def name(self) -> str:
        """``log/config/init/seedN``, the run's name in messages and file names."""
        if self.kind == "amcl":
            return f"{self.log_name}/amcl/{self.init}"
        return f"{self.log_name}/{self.config}/{self.init}/seed{self.seed}"

    @property
    def file_stem(self) -> str:
        return self.name.replace("/", "_")


@dataclass(frozen=True)
class Suite:
    """A parsed suite file: its name and runs (peer runs included where asked for)."""

    name: str
    source: str
    data_root: Path
    runs: tuple[Run, ...]
    quick: bool = False
    notes: tuple[str, ...] = field(default=())


def _repo_root(start: Path) -> Path:
    """The nearest folder at or above ``start`` that holds ``pyproject.toml`` (else ``start``)."""
    for d in (start, *start.parents):
        if (d / "pyproject.toml").is_file():
            return d
    return start


def _data_root(doc: Mapping[str, Any], suite_dir: Path, data: str | None) -> Path:
    """``--data``, else ``$SIEVEMCL_DATA``, else the suite's ``data_root`` (relative to the
    suite file), else ``../shared/data`` from the repository holding the suite file."""
    if data is not None:
        return Path(data).resolve()
    env = os.environ.get("SIEVEMCL_DATA")
    if env:
        return Path(env).resolve()
    if doc.get("data_root") is not None:
        return (suite_dir / str(doc["data_root"])).resolve()
    return (_repo_root(suite_dir) / ".." / "shared" / "data").resolve()


def _overrides(value: Any, where: str) -> tuple[tuple[str, Any], ...]:
    from sievemcl.config import parse_overrides

    if value is None:
        return ()
    if isinstance(value, Mapping):
        return tuple((str(k), v) for k, v in value.items())
    if isinstance(value, list | tuple):
        return tuple(parse_overrides([str(v) for v in value], where).items())
    raise ConfigError(f"{where}: expected a mapping or a list of KEY=VALUE, got {value!r}")


def _list(value: Any, where: str) -> list[Any]:
    if value is None:
        return []
    return list(value) if isinstance(value, list | tuple) else [value]


def _seeds(value: Any, where: str) -> list[int]:
    seeds = _list(value, where)
    if not seeds or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
        raise ConfigError(f"{where}: expected a list of integer seeds, got {value!r}")
    return seeds


def load_suite(
    path: str | os.PathLike[str],
    *,
    data: str | None = None,
    quick: bool = False,
    peer: bool | None = None,
) -> Suite:
    """Reads a suite file (the module doc); ``data`` overrides its data root, ``quick`` keeps
    the first seed and the first ``quick_first`` scans of each log, ``peer`` (None: the suite's
    ``amcl_peer``, default true) adds the amcl peer's runs where it is installed. Raises
    :class:`sievemcl.ConfigError` on a malformed suite or a missing file."""
    src = Path(path)
    try:
        doc = yaml.safe_load(src.read_text())
    except OSError as exc:
        raise ConfigError(f"suite {src}: cannot read it: {exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"suite {src}: not valid YAML: {exc}") from None
    if not isinstance(doc, Mapping):
        raise ConfigError(f"suite {src}: expected a mapping at the top")
    known = {"name", "data_root", "seeds", "init", "configs", "logs", "amcl_peer", "quick_first"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ConfigError(f"suite {src}: unknown key(s) {unknown}; known: {sorted(known)}")
    root = _data_root(doc, src.resolve().parent, data)
    configs_doc = doc.get("configs") or {"default": {}}
    if not isinstance(configs_doc, Mapping):
        raise ConfigError(f"suite {src}: configs: expected a mapping of name: overrides")
    configs = {str(k): _overrides(v, f"suite {src}: configs: {k}") for k, v in configs_doc.items()}
    seeds = _seeds(doc.get("seeds", [1]), f"suite {src}: seeds")
    inits = _list(doc.get("init", "global"), f"suite {src}: init")
    quick_first = int(doc.get("quick_first", QUICK_FIRST))
    logs = doc.get("logs")
    if not isinstance(logs, list) or not logs:
        raise ConfigError(f"suite {src}: logs: expected a non-empty list")
    from sievemcl.bench import peer as amcl_peer

    peer_doc = doc.get("amcl_peer", True)
    peer_params: tuple[tuple[str, float], ...] = ()
    if isinstance(peer_doc, Mapping):
        bad_keys = sorted(set(peer_doc) - set(NAV2_AMCL))
        if bad_keys:
            raise ConfigError(
                f"suite {src}: amcl_peer: unknown key(s) {bad_keys}; known: {sorted(NAV2_AMCL)}"
            )
        try:
            peer_params = tuple((str(k), float(v)) for k, v in peer_doc.items())
        except (TypeError, ValueError):
            raise ConfigError(f"suite {src}: amcl_peer: values must be numbers") from None
    elif not isinstance(peer_doc, bool):
        raise ConfigError(f"suite {src}: amcl_peer: expected true, false or a mapping")
    wanted = bool(peer_doc) if peer is None else peer
    with_peer = wanted and amcl_peer.available()
    notes: list[str] = []
    if wanted and not amcl_peer.available():
        notes.append("no amcl peer rows: the [bench] extra (PyPI amcl) is not installed")
    runs: list[Run] = []
    names: set[str] = set()
    for k, entry in enumerate(logs):
        where = f"suite {src}: logs[{k}]"
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{where}: expected a mapping")
        allowed = {"name", "log", "map", "reference", "relations", "seeds", "init", "configs",
                   "first", "params"}  # fmt: skip
        bad = sorted(set(entry) - allowed)
        if bad:
            raise ConfigError(f"{where}: unknown key(s) {bad}; known: {sorted(allowed)}")
        for key in ("log", "map"):
            if not entry.get(key):
                raise ConfigError(f"{where}: `{key}` is required")
        name = str(entry.get("name") or Path(str(entry["log"])).name)
        if name in names:
            raise ConfigError(f"{where}: a second log named {name!r}")
        names.add(name)

        def under(p: Any) -> str:
            return str(root / str(p))

        ref_doc = entry.get("reference")
        reference: tuple[tuple[str, str], ...] = ()
        if ref_doc is not None:
            shapes = ({"tum"}, {"tum", "valid"}, {"wean"})
            if not isinstance(ref_doc, Mapping) or set(ref_doc) not in shapes:
                raise ConfigError(
                    f"{where}: reference: expected {{tum: FILE, valid: FILE}} or {{wean: FILE}}"
                )
            reference = tuple((str(a), under(b)) for a, b in ref_doc.items())
        log_inits = _list(entry.get("init", inits), f"{where}: init")
        for i in log_inits:
            if i not in INITS:
                raise ConfigError(f"{where}: init: expected global or known, got {i!r}")
            if i == "known" and not reference:
                raise ConfigError(f"{where}: init known needs a reference (its first pose)")
        log_configs = [str(c) for c in _list(entry.get("configs", list(configs)), where)]
        for c in log_configs:
            if c not in configs:
                raise ConfigError(f"{where}: configs: {c!r} is not one of {sorted(configs)}")
        log_seeds = _seeds(entry.get("seeds", seeds), f"{where}: seeds")
        first = entry.get("first")
        if first is not None and (not isinstance(first, int) or first < 1):
            raise ConfigError(f"{where}: first: expected a scan count >= 1, got {first!r}")
        if quick:
            log_seeds = log_seeds[:1]
            first = min(first or quick_first, quick_first)
        base = Run(
            log_name=name,
            log=under(entry["log"]),
            map=under(entry["map"]),
            config="default",
            overrides=(),
            seed=log_seeds[0],
            init="global",
            reference=reference,
            relations=under(entry["relations"]) if entry.get("relations") else None,
            first=first,
            params=under(entry["params"]) if entry.get("params") else None,
        )
        for c in log_configs:
            for i in log_inits:
                for s in log_seeds:
                    runs.append(
                        dataclasses.replace(base, config=c, overrides=configs[c], seed=s, init=i)
                    )
        if with_peer and reference:
            label = "nav2" + "".join(f", {k}={v:g}" for k, v in peer_params)
            runs.append(
                dataclasses.replace(
                    base, kind="amcl", init="known", config=label, overrides=peer_params
                )
            )
    return Suite(str(doc.get("name") or src.stem), str(src), root, tuple(runs), quick, tuple(notes))


# --- one run ---------------------------------------------------------------------------------


@lru_cache(maxsize=4)
def _log(path: str, first: int | None) -> Any:
    from sievemcl.io import read_log

    log = read_log(path)
    return log.subset(0, first) if first is not None else log


@lru_cache(maxsize=4)
def _map(path: str) -> Any:
    from sievemcl.io import read_map

    return read_map(path)


@lru_cache(maxsize=4)
def _reference(reference: tuple[tuple[str, str], ...]) -> scoring.Reference | None:
    return scoring.read_reference(**dict(reference)) if reference else None


@lru_cache(maxsize=4)
def _relations(path: str | None) -> npt.NDArray[np.float64] | None:
    return scoring.read_relations(path) if path else None


def _check_files(run: Run) -> None:
    files = [run.log, run.map, *(p for _, p in run.reference)]
    files += [p for p in (run.relations, run.params) if p]
    missing = [p for p in files if not Path(p).exists()]
    if missing:
        raise ConfigError(
            f"{run.name}: missing {', '.join(missing)} (the data root is set by --data, "
            "$SIEVEMCL_DATA or the suite's data_root)"
        )


def run_one(run: Run) -> dict[str, Any]:
    """Runs one run; returns its row (the scores of :func:`scoring.score`, CPU time, real-time
    factor, the settings) and its per-scan arrays (``times``, ``estimates``, ``converged``)."""
    _check_files(run)
    log = _log(run.log, run.first)
    grid = _map(run.map)
    ref = _reference(run.reference)
    times = np.asarray(log.times, dtype=np.float64)
    c0, w0 = time.process_time(), time.perf_counter()
    if run.kind == "amcl":
        assert ref is not None
        estimates, converged = _run_amcl(log, grid, ref.first_valid_pose, run.overrides)
        extra: dict[str, Any] = {"updates": None}
    else:
        estimates, converged, extra = _run_sievemcl(run, log, grid, ref)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    span = float(times[-1] - times[0]) if len(times) > 1 else math.nan
    row: dict[str, Any] = {
        "run": run.name,
        "log": run.log_name,
        "localizer": PEER_LABEL if run.kind == "amcl" else "sievemcl",
        "config": run.config,
        "init": run.init,
        "seed": run.seed if run.kind != "amcl" else None,
        "scans": int(len(times)),
        "duration_s": span,
        "cpu_s": cpu,
        "wall_s": wall,
        # The log's duration over the run's CPU time (the build of its tables included).
        "x_real_time": span / cpu if cpu > 0 and math.isfinite(span) else math.nan,
        **extra,
    }
    if ref is None:  # not scored; how far the estimate jumps is known without a reference
        steps = np.hypot(*np.diff(estimates[:, :2], axis=0).T) if len(times) > 1 else [0.0]
        row["max_step"] = float(np.max(steps))
    else:
        row.update(
            scoring.score(
                times,
                estimates,
                ref,
                converged=None if run.kind == "amcl" else converged,
                relations=_relations(run.relations),
            )
        )
    row["times"] = times
    row["estimates"] = estimates
    row["converged"] = converged
    return row


def _run_sievemcl(
    run: Run, log: Any, grid: Any, ref: scoring.Reference | None
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_], dict[str, Any]]:
    from sievemcl.config import Config
    from sievemcl.experiments.runner import run_log

    base = Config.from_yaml(run.params).to_dict() if run.params else {}
    over = dict(run.overrides)
    over.setdefault("threads", 1)
    cfg = Config(**{**base, **over, "seed": run.seed})
    init: Any = "global"
    if run.init == "known":
        assert ref is not None
        sxy, syaw = KNOWN_START_STD
        init = (ref.first_valid_pose, np.diag([sxy * sxy, sxy * sxy, syaw * syaw]))
    res = run_log(
        log,
        cfg,
        init=init,
        grid=grid,
        on_start=lambda loc: loc.prepare(float(log.range_max)),
    )
    s = res.summary()
    extra = {
        "updates": s["updates"],
        "update_wall_s": res.wall_time,
        "converged_share": s["converged_share"],
        "median_fit": s["median_fit"],
        "time_to_converged_s": s["time_to_converged"],
        "alternative": res.alternative,  # per scan, for the picture (not a table column)
    }
    return res.estimates, np.asarray(res.converged, dtype=bool), extra


def _run_amcl(
    log: Any, grid: Any, start: tuple[float, float, float], params: Sequence[tuple[str, float]]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """The amcl peer over the log (the module doc), ``params`` over :data:`NAV2_AMCL`; no
    ``converged`` flag (all False)."""
    from sievemcl.bench.peer import AmclPeer
    from sievemcl.se2 import between, compose

    p = {**NAV2_AMCL, **dict(params)}
    z = (p["z_hit"], p["z_short"], p["z_max"], p["z_rand"], p["sigma_hit"], p["lambda_short"])
    peer = AmclPeer(
        np.asarray(grid.data), grid.resolution, tuple(grid.origin), int(p["particles"]),
        int(p["max_beams"]), tuple(log.base_from_laser), z,  # type: ignore[arg-type]
    )  # fmt: skip
    peer.init_pose(start, *KNOWN_START_STD)
    odom = np.asarray(log.odom_poses, dtype=np.float64)
    n = len(odom)
    est = np.empty((n, 3))
    pose = np.asarray(start, dtype=np.float64)
    at = odom[0]
    for i in range(n):
        d = between(at, odom[i])
        gate_d, gate_a = PEER_UPDATE_MIN
        if i == 0 or math.hypot(d[0], d[1]) >= gate_d or abs(d[2]) >= gate_a:
            scan = log.scan(i)
            r = np.array(scan.ranges, dtype=np.float32)
            # nav2_amcl reads a reading below range_min (and here NaN) as range_max.
            r[~(r >= scan.range_min)] = scan.range_max
            observed = peer.scan(r, scan.angles, scan.range_max)
            pose = np.asarray(peer.update(tuple(odom[i]), observed))
            at = odom[i]
            est[i] = pose
        else:
            est[i] = compose(pose, d)
    return est, np.zeros(n, dtype=bool)


# --- the suite ---------------------------------------------------------------------------


def run_suite(
    suite: Suite,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> tuple[list[dict[str, Any]], str]:
    """Every run of ``suite`` (:func:`run_one`) on the local pool or Dask; the rows in run order
    and where they ran."""
    from sievemcl.experiments.executors import run_calls

    for run in suite.runs:
        _check_files(run)  # a missing file costs no run
    return run_calls(
        run_one,
        [(r,) for r in suite.runs],
        [r.name for r in suite.runs],
        workers=workers,
        progress=progress,
        scheduler=scheduler,
    )


#: The columns of the CSV and JSON rows, in order (the per-scan arrays are written apart).
COLUMNS = (
    "run", "log", "localizer", "config", "init", "seed", "scans", "scored", "within",
    "median_err", "p95_err", "rot_median", "max_step", "max_step_last2_3", "rel_n",
    "rel_trans_mean", "rel_trans_std", "rel_rot_mean_deg", "rel_rot_std_deg", "confident_wrong",
    "converged_share", "median_fit", "time_to_converged_s", "updates", "duration_s", "cpu_s",
    "wall_s", "update_wall_s", "x_real_time",
)  # fmt: skip


def _fmt(v: Any, spec: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return format(v, spec)


def _relations_cell(r: Mapping[str, Any]) -> str:
    if not r.get("rel_n"):
        return "—"
    return f"{r['rel_trans_mean']:.3f} ± {r['rel_trans_std']:.3f}"


def markdown_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """One line per run: the figures the issue asks for."""
    head = (
        "| log | localizer | config | init | seed | within 0.3 m / 0.1 rad | median / p95 [m] | "
        "median heading [rad] | largest step after 1/3 [m] | relations [m] | converged > 1 m "
        "off | CPU [s] | × real time |"
    )
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        lines.append(
            f"| {r['log']} | {r['localizer']} | {r['config']} | {r['init']} | "
            f"{_fmt(r['seed'], 'd')} | {_fmt(r.get('within'), '.3f')} | "
            f"{_fmt(r.get('median_err'), '.3f')} / {_fmt(r.get('p95_err'), '.3f')} | "
            f"{_fmt(r.get('rot_median'), '.3f')} | {_fmt(r.get('max_step_last2_3'), '.2f')} | "
            f"{_relations_cell(r)} | {_fmt(r.get('confident_wrong'), '.3f')} | "
            f"{_fmt(r['cpu_s'], '.1f')} | {_fmt(r['x_real_time'], '.0f')} |"
        )
    return "\n".join(lines) + "\n"


def write_outputs(
    suite: Suite, rows: Sequence[dict[str, Any]], out: Path, *, where: str, pictures: bool = True
) -> dict[str, Path]:
    """Writes ``results.md`` (the table), ``results.csv`` and ``results.json`` (one row per run,
    :data:`COLUMNS`), and per run its trajectory (``runs/NAME.tum``) and, with ``pictures``,
    ``runs/NAME.png`` (the estimate against the reference over the map); returns the paths of
    the three tables."""
    import csv

    from sievemcl.files import write_text
    from sievemcl.io import write_tum

    out.mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(exist_ok=True)
    table = [{k: r.get(k) for k in COLUMNS} for r in rows]
    files: dict[str, Path] = {}
    head = (
        f"# Accuracy suite `{suite.name}`{' (--quick)' if suite.quick else ''}\n\n"
        f"{len(rows)} runs {where}, from `{suite.source}`, data under `{suite.data_root}`.\n"
        + "".join(f"\nNote: {n}\n" for n in suite.notes)
        + "\n"
    )
    files["markdown"] = write_text(out / "results.md", head + markdown_table(table))
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in table:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    files["csv"] = write_text(out / "results.csv", buf.getvalue())

    def clean(v: Any) -> Any:
        return None if isinstance(v, float) and not math.isfinite(v) else v

    doc = {"suite": suite.name, "source": suite.source, "quick": suite.quick, "where": where,
           "runs": [{k: clean(v) for k, v in r.items()} for r in table]}  # fmt: skip
    files["json"] = write_text(out / "results.json", json.dumps(doc, indent=1) + "\n")
    for r, run in zip(rows, suite.runs, strict=True):
        write_tum(out / "runs" / f"{run.file_stem}.tum", r["times"], r["estimates"])
        if pictures:
            _picture(out / "runs" / f"{run.file_stem}.png", run, r)
    return files


def _picture(path: Path, run: Run, row: Mapping[str, Any]) -> Path:
    """The estimate (coloured by ``converged``; the peer's in one colour) and the reference
    (dashed) over the map."""
    from sievemcl.evaluation import associate
    from sievemcl.viz.plots import plot_run

    times = np.asarray(row["times"])
    truth = np.full((len(times), 3), np.nan)
    ref = _reference(run.reference)
    if ref is not None:
        i, j = associate(times, ref.times, scoring.MATCH_TOL)
        truth[i] = ref.poses[j]
    within = row.get("within")
    score = "" if within is None or not math.isfinite(within) else f", within {within:.3f}"
    return plot_run(
        path,
        _map(run.map),
        row["estimates"],
        converged=None if run.kind == "amcl" else row["converged"],
        truth=truth,
        truth_label="reference",
        alternative=row.get("alternative"),
        title=f"{run.name}{score}",
    )
