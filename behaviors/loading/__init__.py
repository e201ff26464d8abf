"""The skill loader's stages, one module each; :mod:`behaviors.loader` runs them in order."""
