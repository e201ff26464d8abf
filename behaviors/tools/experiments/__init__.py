"""The seed's experiments (Fig. 4, 8, 10, 12, 13, 14) as runs a user can repeat and check:
``wbosc experiments`` (:mod:`wbosc.behaviors.tools.experiments.command`)."""
