"""The application layer: the drivers over whole inputs (map runs, per-frame plans, mosaics,
trials and sweeps) and the run folders they own (``gpnav.runs.folder``)."""
