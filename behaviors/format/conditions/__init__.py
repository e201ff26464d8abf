"""Transition conditions, one module each: adding a condition is adding a module here.

Each module defines a :class:`~wbosc.behaviors.format.condition.Condition` subclass with its own
``KEY``; :mod:`wbosc.behaviors.format.registry` finds it. Helpers without a ``KEY`` (such as the
``all`` / ``any`` base in :mod:`.combination`) are not conditions themselves.
"""
