"""Keep Python's cyclic garbage collector from pausing a real-time loop.

A full (generation-2) collection traverses every tracked object. After start-up a wbosc process
holds ~200k of them (models, modules, compiled kernels), and one full collection then stopped every
thread for 0.15-0.24 s on a loaded 2-core machine (measured in the live engine under a fuzzing
flood: the collection was triggered by a parser thread, and the servo thread waited for the GIL).
:func:`freeze_setup_objects` moves everything alive at that point out of the generations, so later
collections traverse only what was made since. Ticks make no reference cycles: their arrays are
freed by reference counting. Objects frozen here are never collected as cycles, which costs
nothing for objects that live as long as the process.
"""

from __future__ import annotations

import gc


def freeze_setup_objects() -> None:
    """Collect once, then exempt every surviving object from later collections (``gc.freeze``)."""
    gc.collect()
    gc.freeze()
