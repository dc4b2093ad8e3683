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

import argparse
import functools
import importlib
import subprocess
import sys
import time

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


def accuracy(frames: int, base: GpnavConfig) -> None:
    """GP vs binned mean vs nearest fill, 2-sigma coverage and stage times, beside the recipe,
    on scan sets of ridged and DEM-like terrains (several seeds, sensor 0.8 m, tilted poses), and
    on rough drivable ground (sensor 0.6 m, tilts up to 0.05 rad) what the unobserved cells'
    variance costs: the share of them within 4.5 m that sigma_crit masks. ``base``: the
    configuration (``--config``) the sensor height goes on top of."""
    from gpnav.evaluation.map_accuracy import binned_mean, frame_accuracy, scan_set
    from gpnav.simulation.rugged import dem_like_terrain, ridged_terrain, rough_drivable_terrain

    print(
        "\nterrain      RMSE observed: GP / binned / recipe   unobserved <=4.5 m: GP / nearest"
        " / recipe   2-sigma coverage obs / unobs (recipe)   masked unobs   ms: GP / recipe"
    )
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
        print(
            f"{terrain.name:<12} {m['gp_observed_m']:.3f} / {m['binned_observed_m']:.3f} / "
            f"{r['gp_observed_m']:.3f}        {m['gp_unobserved_m']:.3f} / "
            f"{m['nearest_unobserved_m']:.3f} / {r['gp_unobserved_m']:.3f}"
            f"   {m['coverage_observed']:.2f} / {m['coverage_unobserved']:.2f} "
            f"({r['coverage_observed']:.2f} / {r['coverage_unobserved']:.2f})"
            f"   {np.mean(masked):.2f}"
            f"   {np.median(totals[1:]) * 1e3:.0f} / {np.median(recipe_ms[1:]) * 1e3:.0f}"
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


def convergence(sets: list[tuple[str, SGPConfig, list]], baseline: str | None) -> None:
    """Each warm fit's bound against a fit of the same points run to convergence from a cold
    start (500 iterations, tolerances 1e-10 / 1e-14), and the warm fits' times; with
    ``baseline`` (a git revision) its SGP fit (``baseline_package``) fits the same points, with
    this configuration, in the same process, frame by frame in alternating order (3 passes), so
    both see the same machine."""
    models = {"this code": SGPElevationMap}
    if baseline:
        module = importlib.import_module(f"{baseline_package(baseline)}.mapping.sgp")
        models[baseline] = module.SGPElevationMap
    print("\nwarm fits against converged ones (bound per point, nats), one torch thread")
    print(f"{'frames':<22}{'code':<12}{'max gap %':>10}{'median gap %':>13}{'evals':>7}{'ms':>8}")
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
            print(
                f"{name:<22}{k:<12}{max(gaps[k]):>10.2f}{np.median(gaps[k]):>13.3f}"
                f"{np.median(evaluations[k]):>7.1f}{np.median(times[k]) * 1e3:>8.1f}"
            )
        print(
            "  learned / converged (length-scale m, output scale m^2, noise m^2), frames 2, 6, 10:"
        )
        for i in (1, 5, 9):
            if i < len(fitted):
                c = converged[i]
                row = [f"{c.lengthscale_m:.3f}, {c.outputscale_m2:.4f}, {c.noise_m2:.2e}"]
                for k in models:
                    h = learned[k][i]
                    row.append(
                        f"{k}: {h.lengthscale_m:.3f}, {h.outputscale_m2:.4f}, {h.noise_m2:.2e}"
                    )
                print(f"    frame {i + 1}: converged {row[0]} | " + " | ".join(row[1:]))


def gradient_timing(scans: list[Scan], cfg: GpnavConfig, repeats: int = 20) -> None:
    """Bound + gradient per evaluation: closed form against autograd, at the frames' fitted
    hyperparameters, for 100 and 300 inducing points."""
    from gpnav.mapping.sgp import torch_threads
    from gpnav.mapping.sgp.bound import _collapsed_bound, _FitData
    from gpnav.mapping.sgp.hyperparameters import _kernel_values

    print("\nbound + gradient, ms per evaluation (median): closed form / autograd")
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
        print(f"  {inducing} inducing, {len(x)} points: {c:.2f} / {a:.2f}  ({a / c:.2f}x)")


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


def step_beside(scans: list[Scan], rev: str, passes: int = 4) -> None:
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
    print(f"\nmap step beside {rev}, {passes} passes alternating frame by frame (median ms)")
    header = "".join(f"{s:>16}" for s in STAGES) + f"{'p95 total':>11}{'max':>7}{'evals':>7}"
    print(f"{'code':<12}" + header)
    for k in codes:
        row = "".join(f"{np.median(times[k][s]) * 1e3:>16.1f}" for s in STAGES)
        total_ms = np.array(times[k]["total"]) * 1e3
        p95, top = np.percentile(total_ms, 95), total_ms.max()
        print(f"{k:<12}{row}{p95:>11.1f}{top:>7.1f}{np.mean(evaluations[k]):>7.2f}")
    ratio = np.array(times[rev]["total"]) / np.array(times["this code"]["total"])
    print(f"per-frame total, {rev} over this code: median {np.median(ratio):.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    cfg = GpnavConfig()
    t = time.perf_counter()
    terrain, scans = make_scans(args.frames + 1)
    raw = [len(s.points) for s in scans]
    cast_s = time.perf_counter() - t
    print(f"{len(scans)} scans, {np.median(raw):.0f} points each (cast in {cast_s:.1f} s)")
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

    print(f"\nper frame over {len(recipe_t)} warm frames, {size} points after preprocessing")
    print(f"{'stage':<16}{'median ms':>10}{'p95 ms':>10}{'max ms':>10}")
    for s in STAGES:
        t_ms = np.array(times[s]) * 1e3
        print(f"{s:<16}{np.median(t_ms):>10.1f}{np.percentile(t_ms, 95):>10.1f}{t_ms.max():>10.1f}")
    ours = float(np.median(times["total"]))
    theirs = float(np.median(recipe_t))
    recipe_ms = np.array(recipe_t) * 1e3
    print(f"{'recipe total':<16}{theirs * 1e3:>10.1f}{np.percentile(recipe_ms, 95):>10.1f}", end="")
    print(f"{recipe_ms.max():>10.1f}")
    print(f"\nspeed-up (median total): {theirs / ours:.1f}x")
    print(f"RMSE over observed cells: gpnav {np.mean(rmse):.4f} m, ", end="")
    print(f"recipe {np.mean(recipe_rmse):.4f} m")

    if args.accuracy:
        accuracy(args.frames, load_config(args.config) if args.config else GpnavConfig())

    if args.gradient:
        gradient_timing(scans[1:], cfg)

    if args.baseline:
        step_beside(scans, args.baseline)

    if args.convergence:
        convergence(fit_sets(scans, 16), args.baseline)

    if args.sweep:
        print("\nsweep (warm frames): inducing, voxel -> median total ms, RMSE m")
        for m in (40, 60, 80, 120, 160):
            for voxel in (0.1, 0.15, 0.2):
                c = merge(
                    cfg, {"sgp": {"inducing_points": m}, "preprocess": {"voxel_size_m": voxel}}
                )
                t, r, n = run(c)
                total_ms = np.median(t["total"]) * 1e3
                print(f"  m={m:<4} voxel={voxel:<5} n={n:<5} {total_ms:7.1f} ms  {np.mean(r):.4f}")


if __name__ == "__main__":
    main()
