"""Unobserved cells across terrain and scan seeds: the map against a nearest-cell fill.

The test (``tests/mapping/test_map_trust.py``) checks one ridged and one DEM-like terrain (seed 5,
three scans of scan seed 11, sensor 0.8 m); this runs the same protocol over other seeds, so a
change to how the map fills unobserved cells is judged on terrains it was not made on. Printed
per set: RMSE of the map and of the nearest fill over the unobserved cells within 4.5 m (pooled
over the set's scans as the test pools them: the mean of the per-scan RMSEs), their ratio (the
target: at most 0.7), the map's mean error there (bias, m) and its 2-sigma coverage, and the
same split into the blind disc (r < 3 m) and beyond it (the shadows of crests).

    python benchmarks/bench_unobserved.py [--terrain-seeds 0 1 2 5] [--scan-seeds 11 3]
        [--config FILE]   (e.g. sgp: {truncation_spreads: 0} for the cells only lowered)
"""

from __future__ import annotations

import common
import numpy as np

from gpnav.config import GpnavConfig, load_config, merge
from gpnav.evaluation.accuracy import true_elevation
from gpnav.evaluation.map_accuracy import binned_mean, frame_accuracy, scan_set
from gpnav.ingest.preprocess import preprocess
from gpnav.mapping.pipeline import map_scan
from gpnav.mapping.sgp import SGPElevationMap
from gpnav.simulation.rugged import dem_like_terrain, ridged_terrain
from gpnav.traversability.features import nearest_fill

BLIND_DISC_M = 3.0  # 0.8 m / tan(15 deg): the VLP-16's lowest beam reaches the ground here


def region_errors(local_map, points, terrain) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per region (blind disc, beyond): the map's and the nearest fill's errors (m) on the
    unobserved cells within 4.5 m."""
    g = local_map.geometry
    truth = true_elevation(local_map, terrain)
    binned, observed = binned_mean(points, g)
    xs, ys = g.cell_centres()
    r = np.hypot(xs, ys)
    unobserved = (r <= 4.5) & ~observed
    gp, nearest = local_map["elevation"] - truth, nearest_fill(binned) - truth
    return {
        name: (gp[unobserved & mask], nearest[unobserved & mask])
        for name, mask in (("disc", r < BLIND_DISC_M), ("beyond", r >= BLIND_DISC_M))
    }


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--terrain-seeds", type=int, nargs="+", default=[0, 1, 2, 5])
    parser.add_argument("--scan-seeds", type=int, nargs="+", default=[11, 3])
    parser.add_argument("--scans", type=int, default=3)
    parser.add_argument("--config", default="", help="YAML or TOML configuration")
    args, record = common.start(__file__, __doc__, parser)
    base = load_config(args.config) if args.config else GpnavConfig()
    cfg = merge(base, {"robot": {"sensor_height_m": 0.8}})  # as the held-out scans
    ratios, covers, table = [], [], []
    for kind, make in (("ridged", ridged_terrain), ("dem-like", dem_like_terrain)):
        for terrain_seed in args.terrain_seeds:
            terrain = make(seed=terrain_seed)
            for scan_seed in args.scan_seeds:
                model = SGPElevationMap(cfg.sgp)
                rows, regions = [], {"disc": [], "beyond": []}
                for scan in scan_set(terrain, args.scans, seed=scan_seed, sensor_height_m=0.8):
                    local_map = map_scan(scan, cfg, model)
                    points = preprocess(scan, cfg.preprocess, cfg.grid)
                    rows.append(frame_accuracy(local_map, points, terrain))
                    for name, errors in region_errors(local_map, points, terrain).items():
                        regions[name].append(errors)
                gp = np.mean([r.gp_unobserved_m for r in rows])
                nearest = np.mean([r.nearest_unobserved_m for r in rows])
                ratios.append(gp / nearest)
                split = []
                for name in ("disc", "beyond"):
                    e_gp = np.concatenate([e for e, _ in regions[name]])
                    e_nn = np.concatenate([n for _, n in regions[name]])
                    rmse_gp, rmse_nn = np.sqrt(np.mean(e_gp**2)), np.sqrt(np.mean(e_nn**2))
                    split += [round(rmse_gp / rmse_nn, 2), f"{np.mean(e_gp):+.2f}"]
                bias = np.mean(np.concatenate([e for e, _ in regions["disc"] + regions["beyond"]]))
                cover = np.mean([r.coverage_unobserved for r in rows])
                covers.append(cover)
                name = f"{kind}-{terrain_seed} scans {scan_seed}"
                table.append(
                    [
                        name,
                        round(float(gp), 3),
                        round(float(nearest), 3),
                        round(float(gp / nearest), 3),
                        f"{bias:+.2f}",
                        round(float(cover), 3),
                        *split,
                    ]
                )
                print(*table[-1], flush=True)
    record.table(
        "unobserved cells within 4.5 m: RMSE of the map and of the nearest fill, their ratio, the "
        "map's bias and 2-sigma coverage; the ratio and bias in the blind disc and beyond",
        ["set", "GP m", "nearest m", "ratio", "bias m", "coverage"]
        + ["disc ratio", "disc bias m", "beyond ratio", "beyond bias m"],
        table,
    )
    ratios, covers = np.array(ratios), np.array(covers)
    record.note(
        f"ratio: median {np.median(ratios):.2f}, worst {np.max(ratios):.2f}, at most 0.7 on"
        f" {np.sum(ratios <= 0.7)} of {len(ratios)}; 2-sigma coverage: {covers.min():.3f}-"
        f"{covers.max():.3f}, 0.9-0.98 on {np.sum((covers >= 0.9) & (covers <= 0.98))}"
    )
    record.write()


if __name__ == "__main__":
    main()
