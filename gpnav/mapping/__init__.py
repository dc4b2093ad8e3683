"""The sparse-GP local elevation map (GPyTorch) and the per-frame map pipeline."""
