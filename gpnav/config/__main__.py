"""``python -m gpnav.config > docs/configuration.md``: print the configuration reference."""

import sys

from gpnav.config.reference import reference_markdown

sys.stdout.write(reference_markdown())
