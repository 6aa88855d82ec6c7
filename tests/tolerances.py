"""Named physical tolerances, so assertions read as physical statements."""

import numpy as np

ARCSEC = np.radians(1.0 / 3600.0)
DEG = np.radians(1.0)
MICRORAD = 1e-6
NS = 1
SECOND_NS = 1_000_000_000
METRE = 1.0
