"""Recordings of runs: one MCAP file per run, written as it goes, read back for replay and forks.

:mod:`.blocks` (the tick-block message), :mod:`.sampler` (what a recorded tick holds),
:mod:`.mcap_writer` (the file and its writer thread), :mod:`.recorder` (what a run calls after
each tick), :mod:`.reader` (opening a recording, finished or cut short).
"""
