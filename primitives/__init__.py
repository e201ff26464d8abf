"""Task objects and action primitives. Their compiled kernels call the controller's, so they are
cached in a folder named after both layers' kernel sources (``controller.kernel_cache``)."""

from pathlib import Path

import wbosc.controller
from wbosc.controller.kernel_cache import register_layer

register_layer(__name__, [Path(wbosc.controller.__file__).parent, Path(__file__).parent])
