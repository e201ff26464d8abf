"""Goal kinds, one module each: adding a goal kind is adding a module here.

Each module defines a :class:`~wbosc.behaviors.format.goal_kind.GoalKind` subclass with its own
``KEY``; :mod:`wbosc.behaviors.format.registry` finds it. Helpers without a ``KEY`` (such as the
base of the object and frame references in :mod:`.reference`) are not goal kinds themselves.
"""
