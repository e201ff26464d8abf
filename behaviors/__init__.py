"""The skill format, its loader and the behaviour runtime. The few compiled kernels here call those
of the layers below, so they are cached in a folder named after the three layers' kernel sources
(``controller.kernel_cache``)."""

from pathlib import Path

import wbosc.controller
import wbosc.primitives
from wbosc.controller.kernel_cache import register_layer

register_layer(__name__, [Path(wbosc.controller.__file__).parent, Path(wbosc.primitives.__file__).parent,
                          Path(__file__).parent])
