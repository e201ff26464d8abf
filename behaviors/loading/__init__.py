"""The skill loader's stages, one module each; :mod:`wbosc.behaviors.loader` runs them in order."""
