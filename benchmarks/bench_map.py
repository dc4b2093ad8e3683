"""Per-frame time of each map stage against a plain GPyTorch SGPR recipe, with the RMSE of both.

A VLP-16-like LiDAR (16 beams x 1875 azimuths) drives over a rough bowl-shaped terrain, so almost
every ray hits (~28,000 points before down-sampling). Every frame is mapped twice from the same
preprocessed points:

- gpnav: ``map_scan`` with one persistent ``SGPElevationMap`` (warm starts, closed-form posterior);
- recipe: GPyTorch's SGPR example -- a fresh model every frame, inducing points = the first 500
  training points (learned), 50 Adam steps at lr 0.1, float32, prediction with ``model.eval()``.

RMSE is over the cells that hold a point. Run:  python benchmarks/bench_map.py [--frames N]
(``--gradient``: the collapsed bound's closed-form gradient against autograd; ``--convergence``:
each warm fit's bound against a converged fit's, on these frames and on an env B drive;
``--baseline REV``: REV's map step beside this one on the same frames, alternating frame by
frame in one process, and with ``--convergence`` REV's SGP fit beside this one).
"""

from __future__ import annotations

import functools
import importlib
import subprocess
import sys
import time

import common
import gpytorch
import numpy as np
import torch

from gpnav.config import GpnavConfig, LidarConfig, SGPConfig, load_config, merge
from gpnav.evaluation.accuracy import elevation_rmse, observed_cells
from gpnav.grid import GridGeometry
from gpnav.ingest.preprocess import preprocess
from gpnav.ingest.scan import Scan
from gpnav.mapping.local_map import LocalMap
from gpnav.mapping.pipeline import STAGES, grid_geometry, map_scan
from gpnav.mapping.sgp import SGPElevationMap
from gpnav.simulation.lidar import Lidar
from gpnav.simulation.terrain import Terrain


def rough_bowl(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Rough hills (0.1-1 m features) in a bowl that rises ~0.3 m per metre at 60 m."""
    r2 = x * x + y * y
    return (
        0.5 * np.sin(0.4 * x) * np.cos(0.3 * y)
        + 0.15 * np.sin(1.3 * x + 0.7 * y)
        + 0.08 * np.cos(2.1 * x - 1.7 * y)
        + 0.0035 * r2
    )


def make_scans(count: int) -> tuple[Terrain, list[Scan]]:
    terrain = Terrain.from_function(rough_bowl, GridGeometry.centred(200.0, 200.0, 0.25), "bowl")
    lidar = Lidar(LidarConfig(max_range_m=100.0))  # the VLP-16's full range
    scans = []
    for i in range(count):
        x, y, yaw = -2.0 + 0.35 * i, 1.0 + 0.1 * i, 0.3 + 0.04 * i
        roll, pitch = 0.04 * np.sin(i), -0.05 + 0.03 * np.cos(i)
        scans.append(lidar.scan_at(terrain, x, y, 0.6, roll, pitch, yaw, index=i, stamp_ns=i))
    return terrain, scans


class RecipeSGPR(gpytorch.models.ExactGP):
    """GPyTorch's SGPR example model."""

    def __init__(self, x: torch.Tensor, y: torch.Tensor, likelihood) -> None:
        super().__init__(x, y, likelihood)
        self.mean_module = gpytorch.means.ConstantMean()
        self.base_covar_module = gpytorch.kernels.ScaleKernel(gpytorch.kernels.RBFKernel())
        self.covar_module = gpytorch.kernels.InducingPointKernel(
            self.base_covar_module, inducing_points=x[:500, :].clone(), likelihood=likelihood
        )

    def forward(self, x: torch.Tensor):
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))


def recipe_map(points: np.ndarray, geometry: GridGeometry) -> tuple[np.ndarray, np.ndarray]:
    x = torch.tensor(points[:, :2], dtype=torch.float32)
    y = torch.tensor(points[:, 2], dtype=torch.float32)
    likelihood = gpytorch.likelihoods.GaussianLikelihood()
    model = RecipeSGPR(x, y, likelihood)
    model.train()
    likelihood.train()
    optimizer = torch.optim.Adam(model.parameters(), lr=0.1)
    mll = gpytorch.mlls.ExactMarginalLogLikelihood(likelihood, model)
    for _ in range(50):
        optimizer.zero_grad()
        loss = -mll(model(x), y)
        loss.backward()
        optimizer.step()
    model.eval()
    likelihood.eval()
    xs, ys = geometry.cell_centres()
    query = torch.tensor(np.stack([xs.ravel(), ys.ravel()], 1), dtype=torch.float32)
    with torch.no_grad():
        latent = model(query)
    return latent.mean.numpy().reshape(geometry.shape), latent.variance.numpy().reshape(
        geometry.shape
    )


def accuracy(record: common.Record, frames: int, base: GpnavConfig) -> None:
    """GP vs binned mean vs nearest fill, 2-sigma coverage and stage times, beside the recipe,
    on scan sets of ridged and DEM-like terrains (several seeds, sensor 0.8 m, tilted poses), and
    on rough drivable ground (sensor 0.6 m, tilts up to 0.05 rad) what the unobserved cells'
    variance costs: the share of them within 4.5 m that sigma_crit masks. ``base``: the
    configuration (``--config``) the sensor height goes on top of."""
    from gpnav.evaluation.map_accuracy import binned_mean, frame_accuracy, scan_set
    from gpnav.simulation.rugged import dem_like_terrain, ridged_terrain, rough_drivable_terrain

    table = []
    sets = [
        (make, seed, 0.8, 0.12) for make in (ridged_terrain, dem_like_terrain) for seed in (0, 1)
    ]
    sets += [(rough_drivable_terrain, seed, 0.6, 0.05) for seed in (0, 1, 2, 3)]
    for make, seed, height_m, tilt_rad in sets:
        cfg = merge(base, {"robot": {"sensor_height_m": height_m}})
        geometry = grid_geometry(cfg)
        xs, ys = geometry.cell_centres()
        near = np.hypot(xs, ys) <= 4.5
        terrain = make(seed)
        model = SGPElevationMap(cfg.sgp)
        rows, totals, recipe_rows, recipe_ms, masked = [], [], [], [], []
        for scan in scan_set(terrain, frames, seed, height_m, tilt_rad=tilt_rad):
            local_map = map_scan(scan, cfg, model)
            points = preprocess(scan, cfg.preprocess, cfg.grid)
            rows.append(frame_accuracy(local_map, points, terrain))
            totals.append(local_map.timings_s["total"])
            unobserved = near & ~binned_mean(points, geometry)[1]
            masked.append(np.mean(local_map.sigma[unobserved] > cfg.robot.sigma_crit_m))
            t0 = time.perf_counter()
            mean, variance = recipe_map(points, geometry)
            recipe_ms.append(time.perf_counter() - t0)
            lm = LocalMap(geometry, {"elevation": mean, "variance": variance}, pose=scan.pose)
            recipe_rows.append(frame_accuracy(lm, points, terrain))
        m = {k: np.nanmean([getattr(r, k) for r in rows]) for k in vars(rows[0])}
        r = {k: np.nanmean([getattr(x, k) for x in recipe_rows]) for k in vars(rows[0])}
        table.append(
            [
                terrain.name,
                f"{m['gp_observed_m']:.3f} / {m['binned_observed_m']:.3f} / "
                f"{r['gp_observed_m']:.3f}",
                f"{m['gp_unobserved_m']:.3f} / {m['nearest_unobserved_m']:.3f} / "
                f"{r['gp_unobserved_m']:.3f}",
                f"{m['coverage_observed']:.2f} / {m['coverage_unobserved']:.2f} "
                f"({r['coverage_observed']:.2f} / {r['coverage_unobserved']:.2f})",
                round(float(np.mean(masked)), 2),
                f"{np.median(totals[1:]) * 1e3:.0f} / {np.median(recipe_ms[1:]) * 1e3:.0f}",
            ]
        )
    record.table(
        f"accuracy on rugged terrains ({frames} scans a set)",
        [
            "terrain",
            "RMSE observed m: GP / binned / recipe",
            "unobserved <= 4.5 m: GP / nearest / recipe",
            "2-sigma coverage obs / unobs (recipe)",
            "masked unobserved",
            "ms: GP / recipe",
        ],
        table,
    )


def fit_sets(bowl_scans: list[Scan], drive_frames: int) -> list[tuple[str, SGPConfig, list]]:
    """The point sets ``map_scan`` fits (standing start included, with the scan memory) on the
    bowl frames (the default 100 inducing points) and on a drive along T3's line with env B's
    preset (300)."""
    from gpnav.evaluation.map_accuracy import drive_scans, fitted_point_sets
    from gpnav.simulation.environments import ENV_PRESETS

    drive_cfg = merge(GpnavConfig(), ENV_PRESETS["B"])
    return [
        ("bowl, 100 inducing", GpnavConfig().sgp, fitted_point_sets(bowl_scans, GpnavConfig())),
        (
            "env B, 300 inducing",
            drive_cfg.sgp,
            fitted_point_sets(drive_scans("T3", drive_frames), drive_cfg),
        ),
    ]


def convergence(
    record: common.Record, sets: list[tuple[str, SGPConfig, list]], baseline: str | None
) -> None:
    """Each warm fit's bound against a fit of the same points run to convergence from a cold
    start (500 iterations, tolerances 1e-10 / 1e-14), and the warm fits' times; with
    ``baseline`` (a git revision) its SGP fit (``baseline_package``) fits the same points, with
    this configuration, in the same process, frame by frame in alternating order (3 passes), so
    both see the same machine."""
    models = {"this code": SGPElevationMap}
    if baseline:
        module = importlib.import_module(f"{baseline_package(baseline)}.mapping.sgp")
        models[baseline] = module.SGPElevationMap
    gaps_table, learned_table = [], []
    for name, sgp, fitted in sets:
        tight = {"iterations": 500, "warm_iterations": 500}
        converged_cfg = merge(sgp, tight | {"tolerance_grad": 1e-10, "tolerance_change": 1e-14})
        best, converged = [], []
        for points in fitted:
            reference = SGPElevationMap(converged_cfg)
            converged.append(reference.fit(points))
            best.append(reference.bound())
        learned = {k: [None] * len(fitted) for k in models}
        gaps = {k: [0.0] * len(fitted) for k in models}
        evaluations = {k: [] for k in models}
        times = {k: [] for k in models}
        for rep in range(3):
            warm = {k: make(sgp) for k, make in models.items()}
            for i, points in enumerate(fitted):
                order = list(models) if (i + rep) % 2 == 0 else list(models)[::-1]
                for k in order:
                    t0 = time.perf_counter()
                    warm[k].fit(points)
                    elapsed = time.perf_counter() - t0
                    gaps[k][i] = max(best[i] - warm[k].bound(), 0.0) / abs(best[i]) * 100
                    learned[k][i] = warm[k].hyperparameters
                    if i > 0:
                        evaluations[k].append(warm[k].fit_info["evaluations"])
                        times[k].append(elapsed)
        for k in models:
            gaps_table.append(
                [
                    name,
                    k,
                    round(max(gaps[k]), 2),
                    round(float(np.median(gaps[k])), 3),
                    round(float(np.median(evaluations[k])), 1),
                    round(float(np.median(times[k])) * 1e3, 1),
                ]
            )
        for i in (1, 5, 9):
            if i < len(fitted):
                c = converged[i]
                row = [
                    name,
                    i + 1,
                    f"{c.lengthscale_m:.3f}, {c.outputscale_m2:.4f}, {c.noise_m2:.2e}",
                ]
                for k in models:
                    h = learned[k][i]
                    row.append(f"{h.lengthscale_m:.3f}, {h.outputscale_m2:.4f}, {h.noise_m2:.2e}")
                learned_table.append(row)
    record.table(
        "warm fits against converged ones (bound per point, nats), one torch thread",
        ["frames", "code", "max gap %", "median gap %", "evaluations", "ms"],
        gaps_table,
    )
    record.table(
        "learned / converged (length-scale m, output scale m^2, noise m^2)",
        ["frames", "frame", "converged", *models],
        learned_table,
    )


def gradient_timing(
    record: common.Record, scans: list[Scan], cfg: GpnavConfig, repeats: int = 20
) -> None:
    """Bound + gradient per evaluation: closed form against autograd, at the frames' fitted
    hyperparameters, for 100 and 300 inducing points."""
    from gpnav.mapping.sgp import torch_threads
    from gpnav.mapping.sgp.bound import _collapsed_bound, _FitData
    from gpnav.mapping.sgp.hyperparameters import _kernel_values

    rows = []
    for inducing in (100, 300):
        sgp = merge(cfg.sgp, {"inducing_points": inducing})
        model = SGPElevationMap(sgp)
        closed, auto = [], []
        for scan in scans:
            model.fit(preprocess(scan, cfg.preprocess, cfg.grid))
            gp = model.gpytorch_model()  # its hyperparameters are the fit's
            x, y, u = gp.train_inputs[0], gp.train_targets, gp.covar_module.inducing_points
            data = _FitData.of(*model._data, sgp.mean)
            values = _kernel_values(model.hyperparameters)
            for _ in range(repeats):
                t0 = time.perf_counter()
                with torch_threads(sgp.torch_threads):  # as the fit runs it
                    _collapsed_bound(data, sgp.kernel, sgp.jitter, values)[2]()
                closed.append(time.perf_counter() - t0)
                gp.zero_grad()
                t0 = time.perf_counter()
                gp.autograd_bound(x, y, u).backward()
                auto.append(time.perf_counter() - t0)
        c, a = np.median(closed) * 1e3, np.median(auto) * 1e3
        rows.append([inducing, len(x), round(c, 2), round(a, 2), round(a / c, 2)])
    record.table(
        "bound + gradient, ms per evaluation (median)",
        ["inducing", "points", "closed form ms", "autograd ms", "autograd / closed form"],
        rows,
    )


@functools.cache
def baseline_package(rev: str) -> str:
    """REV's ``gpnav`` package, importable beside this one as ``gpnav_<rev>`` (a copy from
    ``git archive`` in a temporary folder, its own imports renamed); returns the name."""
    import atexit
    import re
    import shutil
    import tarfile
    import tempfile
    from io import BytesIO
    from pathlib import Path

    name = "gpnav_" + re.sub(r"\W", "_", rev)
    archive = subprocess.run(["git", "archive", rev, "gpnav"], capture_output=True, check=True)
    root = Path(tempfile.mkdtemp(prefix="gpnav-baseline-"))
    atexit.register(shutil.rmtree, root, True)
    with tarfile.open(fileobj=BytesIO(archive.stdout)) as tar:
        tar.extractall(root, filter="data")
    (root / "gpnav").rename(root / name)
    for path in (root / name).rglob("*.py"):
        text = path.read_text()
        path.write_text(re.sub(r"\b(from|import) gpnav\b", rf"\1 {name}", text))
    sys.path.insert(0, str(root))
    importlib.import_module(name)
    return name


def step_beside(record: common.Record, scans: list[Scan], rev: str, passes: int = 4) -> None:
    """The map step of REV's code and this code on the same frames, alternating frame by frame
    in one process (``passes`` times over the frames, a fresh model each pass): stage medians
    and the per-frame ratio of the totals, which the machine's swings do not move."""
    name = baseline_package(rev)
    base_pipeline = importlib.import_module(f"{name}.mapping.pipeline")
    base_cfg = importlib.import_module(f"{name}.config").GpnavConfig()
    base_sgp = importlib.import_module(f"{name}.mapping.sgp")
    base_scan = importlib.import_module(f"{name}.ingest.scan").Scan
    codes = {
        rev: (
            base_pipeline.map_scan,
            base_cfg,
            base_sgp.SGPElevationMap,
            [base_scan(**vars(s)) for s in scans],
        ),
        "this code": (map_scan, GpnavConfig(), SGPElevationMap, scans),
    }
    times = {k: {s: [] for s in STAGES} for k in codes}
    evaluations = {k: [] for k in codes}
    for rep in range(passes):
        models = {k: code[2](code[1].sgp) for k, code in codes.items()}
        for i in range(len(scans)):
            for k in list(codes) if (i + rep) % 2 else list(codes)[::-1]:
                run, cfg, _, frames = codes[k]
                local_map = run(frames[i], cfg, models[k])
                if i:  # the cold start is not a per-frame cost
                    evaluations[k].append(models[k].fit_info["evaluations"])
                    for stage in STAGES:
                        times[k][stage].append(local_map.timings_s[stage])
    rows = []
    for k in codes:
        total_ms = np.array(times[k]["total"]) * 1e3
        rows.append(
            [
                k,
                *(round(float(np.median(times[k][s])) * 1e3, 1) for s in STAGES),
                round(float(np.percentile(total_ms, 95)), 1),
                round(float(total_ms.max()), 1),
                round(float(np.mean(evaluations[k])), 2),
            ]
        )
    record.table(
        f"map step beside {rev}, {passes} passes alternating frame by frame (median ms)",
        ["code", *STAGES, "p95 total", "max", "evaluations"],
        rows,
    )
    ratio = np.array(times[rev]["total"]) / np.array(times["this code"]["total"])
    record.note(f"per-frame total, {rev} over this code: median {np.median(ratio):.2f}x")


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--threads", type=int, default=1, help="torch threads for the recipe")
    parser.add_argument("--sweep", action="store_true", help="also sweep inducing points / voxel")
    parser.add_argument(
        "--accuracy", action="store_true", help="also: accuracy and coverage on rugged terrains"
    )
    parser.add_argument(
        "--gradient", action="store_true", help="also: closed-form vs autograd bound gradient"
    )
    parser.add_argument(
        "--convergence", action="store_true", help="also: warm fits against converged ones"
    )
    parser.add_argument("--config", default="", help="YAML or TOML configuration for --accuracy")
    parser.add_argument(
        "--baseline",
        default=None,
        help="git revision whose map step (and SGP fit, with --convergence) runs beside this one",
    )
    args, record = common.start(__file__, __doc__, parser)
    torch.set_num_threads(args.threads)

    cfg = GpnavConfig()
    with common.Stopwatch() as cast:
        terrain, scans = make_scans(args.frames + 1)
    raw = [len(s.points) for s in scans]
    record.note(f"{len(scans)} scans, {np.median(raw):.0f} points each (cast in {cast.s:.1f} s)")
    geometry = grid_geometry(cfg)

    def run(cfg: GpnavConfig) -> tuple[dict[str, list[float]], list[float], int]:
        model = SGPElevationMap(cfg.sgp)
        times: dict[str, list[float]] = {s: [] for s in STAGES}
        rmse, sizes = [], []
        for i, scan in enumerate(scans):
            local_map = map_scan(scan, cfg, model)
            points = preprocess(scan, cfg.preprocess, cfg.grid)
            if i == 0:
                continue  # the cold start (and library imports) is not a per-frame cost
            sizes.append(len(points))
            for s in STAGES:
                times[s].append(local_map.timings_s[s])
            rmse.append(elevation_rmse(local_map, terrain, observed_cells(points, geometry)))
        return times, rmse, int(np.median(sizes))

    times, rmse, size = run(cfg)
    recipe_t, recipe_rmse = [], []
    for scan in scans[1:]:
        t0 = time.perf_counter()
        points = preprocess(scan, cfg.preprocess, cfg.grid)
        mean, variance = recipe_map(points, geometry)
        recipe_t.append(time.perf_counter() - t0)
        lm = LocalMap(geometry, {"elevation": mean, "variance": variance}, pose=scan.pose)
        recipe_rmse.append(elevation_rmse(lm, terrain, observed_cells(points, geometry)))

    def stats_ms(values: list[float]) -> list[float]:
        t_ms = np.array(values) * 1e3
        return [round(float(v), 1) for v in (np.median(t_ms), np.percentile(t_ms, 95), t_ms.max())]

    record.table(
        f"per frame over {len(recipe_t)} warm frames, {size} points after preprocessing",
        ["stage", "median ms", "p95 ms", "max ms"],
        [[s, *stats_ms(times[s])] for s in STAGES] + [["recipe total", *stats_ms(recipe_t)]],
    )
    ours = float(np.median(times["total"]))
    theirs = float(np.median(recipe_t))
    record.note(f"speed-up (median total): {theirs / ours:.1f}x")
    gp_rmse, recipe = np.mean(rmse), np.mean(recipe_rmse)
    record.note(f"RMSE over observed cells: gpnav {gp_rmse:.4f} m, recipe {recipe:.4f} m")

    if args.accuracy:
        accuracy(record, args.frames, load_config(args.config) if args.config else GpnavConfig())

    if args.gradient:
        gradient_timing(record, scans[1:], cfg)

    if args.baseline:
        step_beside(record, scans, args.baseline)

    if args.convergence:
        convergence(record, fit_sets(scans, 16), args.baseline)

    if args.sweep:
        rows = []
        for m in (40, 60, 80, 120, 160):
            for voxel in (0.1, 0.15, 0.2):
                c = merge(
                    cfg, {"sgp": {"inducing_points": m}, "preprocess": {"voxel_size_m": voxel}}
                )
                t, r, n = run(c)
                rows.append(
                    [
                        m,
                        voxel,
                        n,
                        round(float(np.median(t["total"])) * 1e3, 1),
                        round(float(np.mean(r)), 4),
                    ]
                )
        record.table(
            "sweep (warm frames): inducing points and voxel size",
            ["inducing", "voxel m", "points", "median total ms", "RMSE m"],
            rows,
        )
    record.write()


if __name__ == "__main__":
    main()
