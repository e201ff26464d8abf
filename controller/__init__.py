"""The torque engine and the plant, the lowest layer. Its compiled kernels are cached in a folder
named after their sources (``kernel_cache``), chosen here before any of them is defined."""

from pathlib import Path

from wbosc.controller.kernel_cache import use_kernel_cache

use_kernel_cache([Path(__file__).parent])
