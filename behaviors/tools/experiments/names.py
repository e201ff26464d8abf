"""The experiments' keys (``wbosc experiments --only NAME``), in report order, without importing
them: the command line lists them on every start (`wbosc --help` would otherwise load every
experiment and, through them, the runner and the physics: 1.4 s)."""

EXPERIMENT_NAMES = ("fig4", "fig8", "fig10", "fig12", "fig13", "fig14")
