"""gpnav: Gaussian-process traversability analysis and mapless navigation.

The library knows nothing of the command line. Its folders follow the pipeline:
ingest -> mapping -> traversability -> planning -> control -> simulation -> evaluation -> reporting.
"""

__version__ = "0.1.0"
