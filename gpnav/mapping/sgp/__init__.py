"""Sparse GP elevation model: Titsias' SGPR bound for the hyperparameters, a closed form for
prediction.

The surface z = f(x, y) + eps over levelled points is modelled as

    f ~ GP(m, k),  eps ~ N(0, sigma_n^2),

with k one of SE (the paper's k_se), Matern 3/2, Matern 5/2 or rational quadratic, each scaled by
an output scale s, and m(p) = c + g . p a learned plane (``mean = "linear"``, the default: a
constant mean pulls the slope towards 0 at the rim of the data) or a constant c. The sparse
approximation is Titsias' SGPR (``gpytorch.kernels.InducingPointKernel``) with m inducing
inputs U taken from the data by farthest-point sampling.
Hyperparameters (length-scale l, output scale s, noise sigma_n^2, mean c and g; RQ's alpha)
are those of GPyTorch's kernel, mean and likelihood modules (their constraints bound the
search; ``SGPElevationMap.gpytorch_model`` builds a fit's model) and maximise Titsias'
collapsed bound, the mean profiled out exactly, by BFGS with box bounds; prediction uses the
same SGPR posterior in closed form (NumPy, float64).

One idea a module, each docstring with its formulas and shapes:

- ``hyperparameters``: ``Hyperparameters`` and the box the search keeps them in;
- ``kernel``: the kernels' unit profiles g(d2) and their derivatives;
- ``linalg``: Cholesky factors and triangular solves (LAPACK, BLAS);
- ``bound``: the collapsed bound and its closed-form gradient over the kernel values;
- ``optimiser``: BFGS with box bounds and a line search, warm-started with the last curvature;
- ``posterior``: the posterior from the bound's factors, the prediction (``Prediction``);
- ``inducing``: farthest-point sampling of the inducing inputs;
- ``threads``: torch's and BLAS's thread counts for a block;
- ``elevation_map``: ``SGPElevationMap``, which fits frame after frame and predicts;
- ``reference``: GPyTorch's SGPR model (``SGPRModel``), built only on demand, which the tests
  check the closed form against.
"""

from gpnav.mapping.sgp.elevation_map import SGPElevationMap
from gpnav.mapping.sgp.hyperparameters import Hyperparameters
from gpnav.mapping.sgp.inducing import farthest_point_indices
from gpnav.mapping.sgp.kernel import KERNELS
from gpnav.mapping.sgp.posterior import Prediction
from gpnav.mapping.sgp.threads import torch_threads

__all__ = [
    "KERNELS",
    "Hyperparameters",
    "Prediction",
    "SGPElevationMap",
    "farthest_point_indices",
    "torch_threads",
]
