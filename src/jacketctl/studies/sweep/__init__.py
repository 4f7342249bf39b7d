"""Sweeps at scale: grids and Monte Carlo over delay, controller, sea state and model uncertainty.

``jacketctl sweep CONFIG.toml [--backend local|dask] [--scheduler ADDRESS] [--out DIR]``
runs every case of a configuration (below) and writes a tidy table (one row per case, every
input and metric a column) and figures. The same code runs on all local cores (joblib,
processes) or on a Dask distributed cluster; the results are identical whichever backend ran
them (every case is deterministic given its inputs: the Monte Carlo draws are made once, in
the driver, from the configuration's seed, and designs are computed once per design key and
cached on disk).

Configuration (TOML; SI units; every key optional unless said otherwise)
------------------------------------------------------------------------
::

    name = "example"               # default: the file's stem
    preset = "paper-calibrated"    # platform, wave force, duration and window; or a preset
                                   # file FILE.toml (relative to this config file)
    duration_s = 300.0             # default: the preset's
    window_s = [200.0, 300.0]      # measuring window, s; default: the preset's window
                                   # scaled with duration_s (else the whole run)
    dt = 0.0025                    # step bound, s (default: simulate.DEFAULT_DT)
    batch_size = 25                # simulations per task (one task carries many)
    method = "simulate"            # or "spectral": the spectral sea-state analysis per
                                   # case (an irregular sea; no duration_s, window_s, dt)

    [grid]                         # the Cartesian product of these
    controller = ["paper-sfc", "sfc", "ddsfc", "passive"]   # or a gain file / 6 numbers
    tau_s = [0.0, 0.02, 0.04]
    mu = [0.8]                     # bound of eq. (5): enters the designs only
    # delays_s = [[0.0, 0.02]]     # several actuators: a delay per channel, in place of tau_s

    [wave]
    kind = "regular"               # "regular" | "jonswap" | "pm" | "none"
    height_m = [12.19]             # regular: H, m (default: the preset's)
    frequency_rad_s = [1.6, 1.8]   # regular: w, rad/s (default: the preset's)
    wavenumber = "preset"          # "preset": keep the preset's wavelength; "dispersion"
    # jonswap / pm: hs_m = [8.0], tp_s = [3.5], gamma = [3.3], seed = [1, 2], components = 64

    [monte_carlo]
    samples = 20                   # perturbed platforms (0: none)
    seed = 1                       # of the draws (numpy PCG64)
    distribution = "uniform"       # "uniform": factor in [1 - r, 1 + r]; "normal": 1 + r N(0, 1)
    include_nominal = true         # sample 0 is the unperturbed platform
    tmd_consistent = false         # true: wT, xiT follow the drawn mT, KT, CT
    [monte_carlo.perturb]          # relative size r per platform parameter
    w1 = 0.10
    mT = 0.10
    [monte_carlo.ranges]           # a grid axis drawn uniformly per sample instead
    # tau_s = [0.0, 0.1]           # (tau_s, height_m, frequency_rad_s, hs_m, tp_s, gamma)

    [design]
    redesign = []                  # any of "mu", "platform", "tau": redesign per point
    mu = 0.8                       # design mu when "mu" is not redesigned (default: preset)
    ddsfc_tau_s = 0.08             # DDSFC design delay when "tau" is not redesigned
    solver = "CLARABEL"
    cache_dir = ".cache"           # design cache (default: the shared jacketctl cache)

    [spectral]                     # method = "spectral" only
    storm_duration_s = 10800.0     # storm duration of the expected maxima, s
    max_iter = 100                 # fixed-point iterations; tol = 1e-6, relax = 1.0

A case's inputs: sample (Monte Carlo index, -1 without), controller, tau_s, mu, the wave
point, the platform scale factors. Designs (``sfc``: LMI (8); ``ddsfc``: Propositions 2-3)
are computed per *design key* (kind, design platform, design mu, design delay, solver):
held at the nominal platform / mu / ``ddsfc_tau_s`` unless ``redesign`` names the input.

Metrics per case (columns)
--------------------------
floor<j>_pp_m, floor<j>_rms_m (``metrics.measure``: exact extremes and RMS of the Hermite
interpolant), floor<j>_sig_pp_m (significant peak-to-peak, mean of the highest third of the
zero-up-crossing cycles) and floor<j>_max_m (max |y|) (``seas.response_statistics``);
control_range_n, control_rms_n, stroke_range_m, stroke_rms_m; diverged, diverged_at_s;
delay_margin_s and stable (exact, :func:`jacketctl.analysis.margin.loop_stability` of the case's
linear loop at its delay: the robustness criterion, which no run length can fake);
floor<j>_accel_peak_m_s2, _accel_peak_g, _accel_rms_m_s2, _accel_rms_g (absolute floor
acceleration from the state derivative, ``metrics.measure``); gain_1..n;
steps, warnings (the case's warnings, "; "-joined: a worker does not print them; the CLI
prints each distinct one once), wall_s, error (empty when the case succeeded).

With ``method = "spectral"`` (:func:`jacketctl.studies.spectral.spectral_analysis` per case)
a row has the same names where a quantity means the same (floor<j>_rms_m, floor<j>_sig_pp_m,
control_rms_n, stroke_rms_m, floor<j>_accel_rms_m_s2 / _g, delay_margin_s, stable; the floors
are the platform's) and new ones otherwise (_mean_, _std_, _expected_max_ columns,
floor<j>_zero_crossing_hz, power_mean_w, iterations, converged, spectral_status,
spectral_reason, method); a case without a stationary response is a row with its
spectral_status, not a failure (docs/sweep.md).

Several actuators (a preset with m TMDs; docs/sweep.md)
-------------------------------------------------------
Gains are m x n (gain files; ``passive`` the zero matrix; ``sfc``, ``ddsfc`` designed for
the m inputs), stored as ``gain_<r>_<c>`` columns; per actuator j ``act<j>_control_range_n``,
``act<j>_control_rms_n``, ``act<j>_stroke_range_m``, ``act<j>_stroke_rms_m``, and the
one-actuator names hold the largest actuator's value. ``grid.tau_s`` is the common delay;
``grid.delays_s = [[tau_1, ..., tau_m], ...]`` a delay per channel (columns ``tau<j>_s``,
``tau_s`` the largest, ``rightmost_root_re_1_s``). TMD j >= 2's flat names carry ``@j``
(``"mT@2"`` in ``[monte_carlo.perturb]``). ``method = "spectral"`` takes one actuator so far.

Output (DIR, default ``sweep-<name>``)
--------------------------------------
``results.parquet`` and ``results.csv`` (the tidy table), ``figures/*.png`` (amplitude and
force-range maps tau vs wave frequency or Tp per controller, stability region, robustness
curve), ``summary.json``, ``config.toml`` (a copy), ``parts/`` (one Parquet file per
finished task: what a resumed sweep reads), ``designs/`` is not used (designs go to the
design cache).

Resuming: cases are identified by a hash of their inputs and the run settings (not their
position), so re-running a configuration (even an extended one) skips every case already in
``parts/``; a failed case is recorded with its error and skipped too (``retry_failed`` runs
it again).

Running on a cluster
--------------------
The driver (the machine running ``jacketctl sweep``) builds the case list, writes the table
and needs the output directory; the workers need only ``jacketctl`` installed (the same
version) and, for designs, the design cache is local to wherever a design ran (so point
``design.cache_dir`` at a shared file system to reuse designs across workers).

* An existing Dask scheduler::

      dask scheduler                       # on the head node (port 8786)
      dask worker tcp://HEAD:8786 --nthreads 1 --nworkers 4     # on each node
      jacketctl sweep sweep.toml --backend dask --scheduler tcp://HEAD:8786 --out results/

  One thread per worker process: the kernel releases the GIL, but the per-case numpy work
  does not, and processes scale cleanly.

* Slurm through dask-jobqueue (``pip install dask-jobqueue``), from Python::

      from dask_jobqueue import SLURMCluster
      from distributed import Client
      from jacketctl.studies.sweep import load_config, run_sweep

      cluster = SLURMCluster(cores=8, processes=8, memory="16GB", walltime="02:00:00",
                             job_extra_directives=["--partition=compute"])
      cluster.scale(jobs=10)              # 10 Slurm jobs x 8 single-threaded workers
      with Client(cluster) as client:
          run_sweep(load_config("sweep.toml"), "results/", backend="dask", client=client)

  (or start the scheduler in one Slurm job and ``dask worker`` in others, then use
  ``--scheduler``). ``batch_size`` trades scheduling overhead (a few ms per task) against
  load balance: about 10-100 simulations per task; a 200 s regular-wave case takes ~0.2-0.4 s.

Without ``--scheduler``, ``--backend dask`` starts a ``LocalCluster`` (one single-threaded
worker process per core, or ``--jobs N``).

Modules
-------
This package holds :func:`run_sweep` (the driver) and re-exports the public names of its
modules, so ``from jacketctl.studies.sweep import ...`` reaches all of them:

* :mod:`.config`: :class:`SweepConfig` and its parts, :func:`load_config`,
  :func:`config_from_dict`, validation (:class:`SweepConfigError`);
* :mod:`.cases`: :class:`Case`, :func:`build_cases` (grid and Monte Carlo expansion), case
  hashes, the perturbed platform of a sample, design keys;
* :mod:`.worker`: what a backend runs: one design, one batch of simulations;
* :mod:`.backends`: joblib and Dask execution, batching, the progress bar;
* :mod:`.storage`: the table (Parquet, CSV), ``parts/`` for resuming, the copied config.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Sequence
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...io.tables import frame
from ...model.presets import get_preset
from .backends import batches, make_backend, progress_bar
from .cases import (  # noqa: F401
    MAX_CASES,
    Case,
    actuator_identity,
    build_cases,
    design_key,
    fixed_gains,
    run_settings,
)
from .config import (  # noqa: F401 - the package's names, re-exported
    DESIGNED,
    METHODS,
    RANGE_AXES,
    REDESIGN,
    WAVE_KINDS,
    DesignSettings,
    MonteCarlo,
    SpectralSettings,
    SweepConfig,
    SweepConfigError,
    WaveAxes,
    config_from_dict,
    load_config,
    resolve_preset_path,
)
from .storage import (  # noqa: F401
    TableRows,
    arrow_table,
    assemble_table,
    column_order,
    copy_config,
    finished_cases,
    read_parts,
    read_results,
    write_outputs,
    write_part,
)
from .worker import run_batch, run_design
from .worker import stability as _stability  # noqa: F401 - the name tests reach

__all__ = [
    "SweepConfigError",
    "WaveAxes",
    "MonteCarlo",
    "DesignSettings",
    "SpectralSettings",
    "SweepConfig",
    "Case",
    "SweepResult",
    "load_config",
    "config_from_dict",
    "build_cases",
    "run_sweep",
    "read_results",
]


# ------------------------------------------------------------------ driver
@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    out : output directory; n_cases : cases in the configuration; n_run : simulated now;
    n_reused : taken from ``parts/``; n_failed : rows with an error; n_designs : design keys;
    files : written paths by role; wall_s : s; backend : "local" or "dask"; warnings : each
    distinct warning of the cases (the ``warnings`` column) -> the number of rows recording
    it (a warning issued once per worker process, e.g. of a cached wave, is in one row);
    rows : the table, one dict per case in case order (a :class:`~.storage.TableRows`
    view of ``table`` from :func:`run_sweep`: rows are built on access); table : the same as
    a ``pyarrow.Table`` (the columns of ``results.parquet``)
    """

    out: Path
    n_cases: int
    n_run: int
    n_reused: int
    n_failed: int
    n_designs: int
    files: dict[str, str]
    wall_s: float
    backend: str
    rows: Sequence[dict[str, Any]] = field(repr=False)
    warnings: dict[str, int] = field(default_factory=dict)

    @property
    def table(self):
        """The tidy table as a ``pyarrow.Table`` (case order)."""
        if isinstance(self.rows, TableRows):
            return self.rows.table
        return arrow_table(list(self.rows))

    def to_dataframe(self):
        """The sweep's tidy table (one row per case, case order) as a ``pandas.DataFrame``,
        with the columns of ``results.parquet`` in its order (units in the names:
        ``tau_s``, ``floor1_pp_m``, ...). Raises
        :class:`jacketctl.io.tables.PandasMissingError` (an ``ImportError``) without pandas.
        """
        return frame(self.rows, column_order(list(self.rows)) if not isinstance(
            self.rows, TableRows) else self.rows.table.column_names)


def run_sweep(
    cfg: SweepConfig,
    out: str | Path,
    *,
    backend: str = "local",
    scheduler: str | None = None,
    client=None,
    n_jobs: int = -1,
    progress: bool | None = None,
    retry_failed: bool = False,
    figures: bool = True,
    log: Callable[[str], None] | None = None,
) -> SweepResult:
    """Run (or resume) the sweep ``cfg`` into directory ``out``.

    Parameters
    ----------
    backend : ``"local"`` (joblib processes, ``n_jobs`` cores, -1 all) or ``"dask"``
        (``client``, or a client of ``scheduler``, or a LocalCluster of ``n_jobs`` workers)
    progress : progress bar with ETA on stderr (None: only when stderr is a terminal)
    retry_failed : run again the cases recorded with an error
    figures : write the PNG figures
    """
    log = log or (lambda msg: None)
    t_start = time.perf_counter()
    if backend not in ("local", "dask"):
        raise SweepConfigError(f"--backend: expected local or dask, got {backend!r}")
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs == 0:
        raise SweepConfigError(f"--jobs: expected a nonzero integer, got {n_jobs!r}")
    preset = get_preset(cfg.preset)
    if preset.added_mass == "legs" and cfg.monte_carlo.perturb:
        # the perturbations act on the model (wet) platform, whose wet modes come from the
        # dry one: perturbing them is not what the added mass would give
        raise SweepConfigError("monte_carlo.perturb: not available with the preset's "
                               "added_mass = 'legs' (the perturbed platform has no dry modes "
                               "to take the added mass from); use added_mass = 'none'")
    m = preset.platform.n_actuators
    if m > 1 and cfg.method == "spectral":
        raise SweepConfigError(f"method = \"spectral\": the preset's platform has {m} "
                               "actuators (TMDs); the spectral sweep takes one actuator so "
                               "far (method = \"simulate\" takes several)")
    cases = build_cases(cfg)
    settings = run_settings(cfg, preset)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    parts = out / "parts"
    done = finished_cases(parts)  # case id -> failed; the rows stay on disk
    pending = [c for c in cases if c.case_id not in done or (retry_failed and done[c.case_id])]
    log(f"sweep {cfg.name}: {len(cases)} cases, {len(cases) - len(pending)} on disk, "
        f"{len(pending)} to run")

    # passive, named gains, gain files, numbers ((m, n) files only for m > 1): user errors
    fixed: dict[str, np.ndarray] = fixed_gains(cfg, preset)
    eng = None
    try:
        keys = sorted({k for c in pending if (k := design_key(cfg, preset, c.inputs))},
                      key=repr)
        designs: dict[tuple, dict[str, Any]] = {}
        if keys:
            eng = make_backend(backend, scheduler, client, n_jobs)
            log(f"designs: {len(keys)} ({', '.join(sorted({k[0] for k in keys}))})")
            items = [(k, cfg.design.cache_dir) for k in keys]
            for i, d in eng.map(run_design, items):
                designs[keys[i]] = d
        def task(c: Case) -> dict[str, Any]:
            if cfg.method == "spectral":
                t: dict[str, Any] = {
                    "case_id": c.case_id, "inputs": c.inputs, "preset": cfg.preset,
                    "method": "spectral", "spectral": dataclasses.asdict(cfg.spectral),
                    "tmd_consistent": cfg.monte_carlo.tmd_consistent}
            else:
                t = {"case_id": c.case_id, "inputs": c.inputs, "preset": cfg.preset,
                     "duration_s": settings["duration_s"], "dt": cfg.dt,
                     "window_s": settings["window_s"], "wavenumber": cfg.wave.wavenumber,
                     "tmd_consistent": cfg.monte_carlo.tmd_consistent}
            key = design_key(cfg, preset, c.inputs)
            if key is None:
                t["gain"] = fixed[c.inputs["controller"]].tolist()
            else:
                d = designs[key]
                t["gain"], t["design_error"] = d["gain"], d["error"]
                t["design_mu"], t["design_tau_s"] = key[2], key[3]
            return t

        # tasks are built as the backend asks for them and rows go to disk as tasks
        # finish: the driver holds a bounded number of batches, whatever the case count
        chunks = ([task(c) for c in b] for b in batches(pending, cfg.batch_size))
        bar = progress_bar(len(pending), progress, f"sweep {cfg.name}")
        if pending:
            if eng is None:
                eng = make_backend(backend, scheduler, client, n_jobs)
            # closing(): an interrupted loop stops the backend's map now (Dask cancels the
            # tasks left), not when the traceback holding the generator is freed
            try:
                with closing(eng.map(run_batch, chunks)) as results:
                    for _, rows in results:
                        write_part(parts, rows)
                        if bar is not None:
                            bar.update(len(rows))
            finally:
                if bar is not None:
                    bar.close()
    finally:
        if eng is not None:
            eng.close()

    table = assemble_table(parts, {c.case_id: c.index for c in cases})
    if table.num_rows != len(cases):  # a part vanished while the sweep ran
        missing = len(cases) - table.num_rows
        raise RuntimeError(f"sweep {cfg.name}: {missing} finished cases are missing from "
                           f"{parts}; run the sweep again to compute them")
    files = write_outputs(cfg, out, table, figures)
    n_failed = sum(1 for e in table.column("error").to_pylist() if e)
    case_warnings: dict[str, int] = {}
    for w in table.column("warnings").to_pylist():
        for msg in (w.split("; ") if w else ()):
            case_warnings[msg] = case_warnings.get(msg, 0) + 1
    wall = time.perf_counter() - t_start
    summary = {"name": cfg.name, "method": cfg.method, "cases": len(cases), "run": len(pending),
               "reused": len(cases) - len(pending), "failed": n_failed,
               "designs": len({design_key(cfg, preset, c.inputs) for c in cases} - {None}),
               "backend": backend, "wall_s": wall, "settings": settings, "files": files,
               "warnings": case_warnings}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str),
                                      encoding="utf-8")
    files["summary"] = str(out / "summary.json")
    return SweepResult(out=out, n_cases=len(cases), n_run=len(pending),
                       n_reused=len(cases) - len(pending), n_failed=n_failed,
                       n_designs=summary["designs"], files=files, wall_s=wall,
                       backend=backend, rows=TableRows(table),
                       warnings=case_warnings)
