"""The skill loader's stages, one module each; :mod:`wbosc.behaviors.format.loader` runs them in order."""
