"""putn-like global plan: time of ``plan_global`` on a global map whose goal lies beyond what
was observed (the case that needs a sub-goal at the edge of the observed map).

With ``--against FILE``: another version of ``gpnav/planning/global_plan.py`` (e.g.
``git show 1e7c26a:gpnav/planning/global_plan.py > /tmp/global_plan_old.py``) timed against this
tree's in the same run, interleaved on the same maps; both must return the same path.

Run: ``python benchmarks/bench_global_plan.py [--size 200] [--against FILE]``.
"""

from __future__ import annotations

import importlib.util
import sys

import common
import numpy as np
from scipy.ndimage import gaussian_filter

from gpnav.grid import GridGeometry  # noqa: E402
from gpnav.planning import global_plan  # noqa: E402


def global_map(size: int, seed: int) -> tuple[np.ndarray, GridGeometry]:
    """Smooth random tau over a size x size map at 0.2 m; the half beyond x > 0 is unknown."""
    rng = np.random.default_rng(seed)
    tau = gaussian_filter(rng.random((size, size)), 3.0)
    tau = (tau - tau.min()) / (tau.max() - tau.min())
    geometry = GridGeometry.centred(0.2 * size, 0.2 * size, 0.2)
    xs, _ = geometry.cell_centres()
    return np.where(xs > 0.0, np.nan, tau), geometry


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--size", type=int, default=200)
    parser.add_argument("--maps", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--against", metavar="FILE", help="another global_plan.py to time")
    args, record = common.start(__file__, __doc__, parser)
    versions = {"this tree": global_plan}
    if args.against:
        spec = importlib.util.spec_from_file_location("global_plan_other", args.against)
        other = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = other
        spec.loader.exec_module(other)
        versions[args.against] = other
    half = 0.1 * args.size
    times: dict[str, list[float]] = {name: [] for name in versions}
    for seed in range(args.maps):
        tau, geometry = global_map(args.size, seed)
        ends = ((-0.8 * half, -0.5 * half), (0.8 * half, 0.5 * half))
        paths = {}
        for _ in range(args.repeats):
            for name, module in versions.items():
                with common.Stopwatch() as watch:
                    plan = module.plan_global(tau, geometry, *ends, tau_crit=0.6, footprint_cells=5)
                times[name].append(watch.s)
                paths[name] = None if plan is None else plan.path_xy
        first = next(iter(paths.values()))
        for name, path in paths.items():
            same = (first is None and path is None) or np.array_equal(first, path)
            assert same, f"{name}: another path on map {seed}"
    timings = {name: common.Timing(tuple(values)) for name, values in times.items()}
    base = timings["this tree"].median_s
    record.table(
        f"plan_global, {args.size} x {args.size} cells, goal beyond the observed half "
        f"({args.maps} maps x {args.repeats} runs)",
        ["code", "median ms", "min ms", "max ms", "x this tree"],
        [
            [
                name,
                *(round(x * 1e3, 1) for x in (t.median_s, t.min_s, t.max_s)),
                round(t.median_s / base, 2),
            ]
            for name, t in timings.items()
        ],
    )
    record.write()


if __name__ == "__main__":
    main()
