"""The torque engine and the plant, the lowest layer. Its compiled kernels are cached in a folder
named after their sources (``kernel_cache``)."""

from pathlib import Path

from wbosc.controller.kernel_cache import register_layer

register_layer(__name__, [Path(__file__).parent])
